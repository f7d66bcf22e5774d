"""The canonical formatter for `.reco`: IR (and, optionally, its source) -> text.

The layout is a function of the IR, of where the author put comments, single blank lines and
line breaks inside long statements, and of nothing else. ``fmt(fmt(x)) == fmt(x)``, and parsing
the output gives the input's IR, spans aside (:func:`format_text` checks that, and that no
comment was lost, before it returns). The style follows the shipped specs:

- two-space indent, one statement per line, a final newline, no trailing spaces;
- items in a fixed order: imports, kinds, components/gates/defs, tasks; inside a task the
  header (instruction, components, min_confidence), entities and classes (in source order),
  goals, stages, mask and regularize, success, rubric, task binds, failures; inside a failure
  aliases, description, stages, roles, mask, binds, start (its lines: entity, placement,
  pose, progress, hook);
- a blank line between groups and around every function, task and failure; a single blank
  line the author put between two items is kept, never more than one, never after ``{``;
- ``kind`` and failure bodies on their own lines; an entity or stage body with one entry
  inline (``stage reach { aliases "approach" }``) when it fits; ``bind X(...) { gate ...: ... }``
  on separate lines; a function's docstring and ``= body`` on the lines after its header;
- repeated ``aliases`` or ``regularize`` lines, which the language merges, become one line;
- a statement keeps the line breaks its author put before an ``and``/``or`` operand or a
  ``where``/``choose`` clause; a line still longer than 100 columns breaks before its clauses,
  then before each operand of a clause that is still too long; lists (aliases, components,
  mask ...) wrap after a comma; continuation lines are indented two more;
- numbers print in their shortest round-tripping form (``0.40`` -> ``0.4``, ``1.0`` -> ``1``),
  strings with the four escapes the grammar has, expressions with minimal parentheses
  (``fmt_expr``).

Comments are kept: see ``fmt_comments`` for where each one goes. A file whose lowering reports
errors (a duplicated singleton field) is refused, since the IR dropped the duplicate.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import partial

from pydantic import BaseModel

from recospec.errors import RecoError, RecoSyntaxError, SpecError
from recospec.lang import ir
from recospec.lang.diagnostics import Diagnostic, SourceSpan
from recospec.lang.fmt import comments as fmt_comments
from recospec.lang.fmt.expr import integer, number, string
from recospec.lang.fmt.layout import STEP, Atom, Entry, Layout, Origin, prefixed
from recospec.lang.lower import parse_module


class FormatError(RecoError):
    """The formatter could not produce text that means the same (never written to disk)."""

    def __init__(self, diagnostic: Diagnostic):
        self.diagnostic = diagnostic
        super().__init__(diagnostic.render())


def format_text(text: str, filename: str = "<string>") -> str:
    """Parse ``text`` and return it in canonical form, comments kept.

    Raises :class:`RecoSyntaxError` if it does not parse, :class:`SpecError` if lowering found
    errors, and :class:`FormatError` if the output would not parse back to the same IR with
    the same comments (a formatter bug; the caller must then leave the file alone).
    """
    module, diagnostics = parse_module(text, filename)
    errors = [d for d in diagnostics if d.level == "error"]
    if errors:
        raise SpecError(errors, {filename: text})
    out = format_module(module, text)
    _verify(module, text, out, filename)
    return out


def format_module(module: ir.Module, source: str | None = None) -> str:
    """The canonical text of ``module``; pass the ``source`` it was parsed from to keep its
    comments and single blank lines. Raises ValueError for IR no source could produce."""
    printer = _Printer(source)
    try:
        printer.module(module)
    except RecursionError:
        raise FormatError(_too_deep(module.path)) from None
    return printer.render()


def ir_equal(a, b) -> bool:
    """Structural equality of two IR values, spans aside; iterative, so any depth works.

    ``ir.strip_spans`` compares the same way but goes through pydantic's serializer, which
    refuses trees a few hundred levels deep (long ``+`` chains lower to such trees).
    """
    stack = [(a, b)]
    while stack:
        x, y = stack.pop()
        if type(x) is not type(y):
            return False
        if isinstance(x, BaseModel):
            stack.extend((getattr(x, f), getattr(y, f)) for f in type(x).model_fields if f != "span")
        elif isinstance(x, tuple):
            if len(x) != len(y):
                return False
            stack.extend(zip(x, y))
        elif isinstance(x, float):
            same = x == y and math.copysign(1.0, x) == math.copysign(1.0, y)
            if not (same or (math.isnan(x) and math.isnan(y))):
                return False
        elif x != y:
            return False
    return True


def _diag(filename: str, message: str, code: str = "fmt-internal", hint: str | None = None):
    return Diagnostic(
        code=code,
        level="error",
        message=message,
        span=SourceSpan(file=filename, line=1, column=1),
        hint=hint or "this is a recospec bug; the file was left unchanged - please report it",
    )


def _too_deep(filename: str) -> Diagnostic:
    return _diag(
        filename,
        "expected expressions shallow enough to format, found one nested too deeply",
        code="fmt-too-deep",
        hint="move part of the expression into a def; the file was left unchanged",
    )


def _verify(module: ir.Module, source: str, out: str, filename: str) -> None:
    try:
        again, _ = parse_module(out, filename)
    except RecoSyntaxError as exc:
        if exc.diagnostic.code == "syntax-too-deep":  # at the parser's depth limit
            raise FormatError(_too_deep(filename)) from None
        raise FormatError(_diag(filename, "expected formatted text that parses, found: "
                                          + exc.diagnostic.message)) from None
    if not ir_equal(module, again):
        raise FormatError(_diag(filename, "expected formatting to keep the meaning, found a "
                                          "different IR after formatting"))
    before = fmt_comments.pieces(c.text for c in fmt_comments.scan(source))
    after = fmt_comments.pieces(c.text for c in fmt_comments.scan(out))
    if before != after:
        raise FormatError(_diag(filename, "expected every comment kept, found some lost"))


def _bind_head(b: ir.BindDecl) -> str:
    return f"bind {b.component.name}({', '.join(a.name for a in b.args)})"


def _kinds(kinds: Sequence[ir.Ident]) -> str:
    if not kinds:
        raise ValueError("a kind list needs at least one kind")
    return " | ".join(k.name for k in kinds)


class _Printer(Layout):
    """What each declaration prints as, on the layout of layout.py."""

    def module(self, m: ir.Module) -> None:
        entries = (
            [(0, self.import_decl, n) for n in m.imports]
            + [(1, self.kind_decl, n) for n in m.kinds]
            + [(2, self.function_decl, n) for n in m.functions]
            + [(3, self.task_decl, n) for n in m.tasks]
        )
        previous = None
        for category, emitter, node in entries:
            with self.item(node):
                emitter(node, previous is not None and (category != previous or category >= 2))
            previous = category

    def import_decl(self, n: ir.ImportDecl, blank: bool) -> None:
        self.emit(0, f"import {string(n.path)}", self.origin(n), blank=blank, starts=True)

    def kind_decl(self, n: ir.KindDecl, blank: bool) -> None:
        body = [(0, a, partial(self.attr_decl, a)) for a in n.attrs]
        self.block(0, f"kind {n.name}", n, body, blank=blank)

    def attr_decl(self, a: ir.AttrDecl, indent: int, blank: bool) -> None:
        default = "" if a.default is None else f" = {number(a.default)}"
        self.emit(indent, f"{a.name}: {a.type}{default}", self.origin(a), blank=blank, starts=True)

    def function_decl(self, f: ir.FunctionDecl, blank: bool) -> None:
        params = ", ".join(f"{p.name}: {_kinds(p.kinds)}" for p in f.params)
        head = f"{f.category} {f.name}({params})"
        if f.category == "def":
            head += f" -> {f.returns}"
        elif f.returns != {"component": "number", "gate": "bool"}[f.category]:
            raise ValueError(f"a {f.category} cannot return {f.returns}")
        self.emit(0, head, self.origin(f), blank=blank, starts=True)
        if f.doc is not None:
            self.emit(STEP, string(f.doc), self.doc_line(f))
        with self.item(f.body):
            self.stmt(STEP, [prefixed("= ", self.atoms(f.body))], self.origin(f.body),
                      starts=False)

    def doc_line(self, f: ir.FunctionDecl) -> Origin | None:
        if self.src is None or f.span is None or f.body.span is None:
            return None
        for ln in range(f.span.line + 1, min(f.body.span.line, len(self.src)) + 1):
            text = self.src[ln - 1]
            if text.lstrip().startswith('"'):
                return ln, len(text) - len(text.lstrip()) + 1
        return None

    # ---- tasks -------------------------------------------------------------------------

    def task_decl(self, t: ir.TaskDecl, blank: bool) -> None:
        body: list[Entry] = []
        if t.instruction is not None:
            text = f"instruction {string(t.instruction)}"
            body.append((0, None, partial(self.line_entry, text, self.keyword_line(t, "instruction"))))
        if t.components:
            items = [(c.name, self.origin(c)) for c in t.components]
            body.append((0, None, partial(self.listing, head="components", items=items,
                                          origin=self.origin(t.components[0]))))
        if t.min_confidence is not None:
            text = f"min_confidence {number(t.min_confidence)}"
            origin = self.keyword_line(t, "min_confidence")
            body.append((0, None, partial(self.line_entry, text, origin)))
        body += [(1, e, partial(self.member_decl, e)) for e in self.members(t)]
        body += [(2, g, partial(self.goal_decl, g)) for g in t.goals]
        body += [(3, s, partial(self.stage_decl, s)) for s in t.stages]
        if t.mask is not None:
            body.append((4, t.mask, partial(self.mask_decl, t.mask)))
        if t.regularization:
            items = [(r.name if r.value is None else f"{r.name} = {number(r.value)}",
                      self.origin(r)) for r in t.regularization]
            body.append((4, None, partial(self.listing, head="regularize", items=items,
                                          origin=items[0][1])))
        if t.success is not None:
            body.append((5, t.success, partial(self.success_decl, t.success)))
        if t.rubric is not None:
            body.append((6, t.rubric, partial(self.rubric_decl, t.rubric)))
        for b in t.binds:
            if b.gates:
                raise ValueError("a task-level bind cannot have gate rules")
            body.append((7, b, partial(self.line_entry, _bind_head(b), self.origin(b))))
        body += [(("failure", k), f, partial(self.failure_decl, f)) for k, f in enumerate(t.failures)]
        self.block(0, f"task {t.name}", t, body, blank=blank, empty=" {}")

    @staticmethod
    def members(t: ir.TaskDecl) -> list[ir.EntityDecl | ir.ClassDecl]:
        """Entities and classes, interleaved as in the source when spans say so."""
        members = [*t.entities, *t.classes]
        if all(m.span is not None for m in members):
            members.sort(key=lambda m: (m.span.line, m.span.column))
        return members

    def member_decl(self, e, indent: int, blank: bool) -> None:
        if isinstance(e, ir.ClassDecl):
            head = f"class {e.name}[{integer(e.count)}]: {e.kind.name}"
        else:
            head = f"entity {e.name}: {e.kind.name}"
        entries = []
        if e.aliases:
            entries.append(self.aliases_entry(e, e.aliases))
        for a in e.attrs:
            text = f"{a.name} = {number(a.value)}"
            origin = self.origin(a)
            entries.append((text, a, partial(self.line_entry, text, origin), origin))
        if not entries:
            self.block(indent, head, e, [], blank=blank)
        else:
            self.small_block(indent, head, e, entries, blank=blank)

    def aliases_entry(self, owner: ir.Node, aliases: Sequence[str]):
        items = [(string(a), None) for a in aliases]
        origin = self.keyword_line(owner, "aliases")
        text = "aliases " + ", ".join(t for t, _ in items)
        emitter = partial(self.listing, head="aliases", items=items, origin=origin)
        return text, None, emitter, origin

    def line_entry(self, text: str, origin: Origin | None, indent: int, blank: bool) -> None:
        self.emit(indent, text, origin, blank=blank, starts=True)

    def goal_decl(self, g: ir.GoalDecl, indent: int, blank: bool) -> None:
        text = f"goal {g.source.name} -> {g.target.name}"
        self.emit(indent, text, self.origin(g), blank=blank, starts=True)

    def stage_decl(self, s: ir.StageDecl, indent: int, blank: bool) -> None:
        head = f"stage {s.name}"
        if not s.aliases:
            self.block(indent, head, s, [], blank=blank)
        else:
            self.small_block(indent, head, s, [self.aliases_entry(s, s.aliases)], blank=blank)

    def mask_decl(self, mask: ir.Mask, indent: int, blank: bool) -> None:
        items = [(f"{e.component} = {integer(e.value)}", self.origin(e)) for e in mask.entries]
        self.listing(indent, blank, head="mask", items=items, origin=self.origin(mask))

    def success_decl(self, expr: ir.Expr, indent: int, blank: bool) -> None:
        origin = self.origin(expr)
        self.stmt(indent, [prefixed("success ", self.atoms(expr))], origin, blank=blank)

    def rubric_decl(self, r: ir.Rubric, indent: int, blank: bool) -> None:
        body: list[Entry] = [(0, c, partial(self.credit_decl, c)) for c in r.credits]
        if r.complete is not None:
            text = f"complete {number(r.complete)}"
            origin = self.keyword_line(r, "complete")
            body.append((0, None, partial(self.line_entry, text, origin)))
        self.block(indent, "rubric", r, body, blank=blank, empty=" {}")

    def credit_decl(self, c: ir.Credit, indent: int, blank: bool) -> None:
        per = f" per {c.per.name}" if c.per is not None else ""
        head = f"credit {number(c.weight)}{per} when "
        self.stmt(indent, [prefixed(head, self.atoms(c.when))], self.origin(c), blank=blank)

    # ---- failures ----------------------------------------------------------------------

    def failure_decl(self, f: ir.FailureDecl, indent: int, blank: bool) -> None:
        body: list[Entry] = []
        if f.aliases:
            body.append((0, None, self.aliases_entry(f, f.aliases)[2]))
        if f.description is not None:
            text = f"description {string(f.description)}"
            body.append((0, None, partial(self.line_entry, text, self.keyword_line(f, "description"))))
        if f.stages:
            items = [(s.name, self.origin(s)) for s in f.stages]
            body.append((0, None, partial(self.listing, head="stages", items=items, origin=items[0][1])))
        body += [(0, c, partial(self.completion, c)) for c in f.completions]
        body += [(0, r, partial(self.role_decl, r)) for r in f.roles]
        if f.mask is not None:
            body.append((0, f.mask, partial(self.mask_decl, f.mask)))
        body += [(0, b, partial(self.bind_decl, b)) for b in f.binds]
        if f.start is not None:
            body.append((1, f.start, partial(self.start_block, f.start)))
        self.block(indent, f"failure {f.name}", f, body, blank=blank, empty=" {}")

    def start_block(self, s: ir.StartDecl, indent: int, blank: bool) -> None:
        """One line per field, in a fixed order: entity, placement, pose, progress, hook."""
        lines: list[tuple[str, str]] = []
        if s.entity is not None:
            lines.append(("entity", f"entity {s.entity.name}"))
        if s.where is not None:
            place = f" {s.place.name}" if s.place is not None else ""
            lines.append((s.where, f"{s.where}{place}"))
        if s.pose is not None:
            lines.append(("pose", f"pose {s.pose}"))
        if s.progress is not None:
            lines.append(("progress", f"progress {number(s.progress)}"))
        if s.hook is not None:
            lines.append(("hook", f"hook {string(s.hook)}"))
        body: list[Entry] = [(0, None, partial(self.line_entry, text, self.keyword_line(s, word)))
                             for word, text in lines]
        self.block(indent, "start", s, body, blank=blank, empty=" {}")

    def role_decl(self, r: ir.RoleDecl, indent: int, blank: bool) -> None:
        head = f"role {r.name}: {_kinds(r.kinds)}"
        if r.source is not None:
            head += f" from {r.source.name}"
        first: list[Atom] = [(head, self.origin(r))]
        if r.where is not None:
            first += prefixed("where ", self.atoms(r.where))
        second: list[Atom] = []
        if (r.choose is None) != (r.choose_by is None):
            raise ValueError("a role's choose needs both a direction and an expression")
        if r.choose is not None:
            second = prefixed(f"choose {r.choose} ", self.atoms(r.choose_by))
        self.stmt(indent, [first, second], self.origin(r), blank=blank)

    def bind_decl(self, b: ir.BindDecl, indent: int, blank: bool) -> None:
        """A failure's bind; a task-level bind has no body in the grammar (see task_decl)."""
        body: list[Entry] = []
        if b.off:
            items = [(s.name, self.origin(s)) for s in b.off]
            body.append((0, None, partial(self.listing, head="off", items=items, origin=items[0][1])))
        body += [(0, g, partial(self.gate_rule, g)) for g in b.gates]
        self.block(indent, _bind_head(b), b, body, blank=blank)

    def completion(self, c: ir.Completion, indent: int, blank: bool) -> None:
        atoms = prefixed(f"complete {c.stage.name} when ", self.atoms(c.expr))
        if c.pays:
            atoms = [*atoms[:-1], (atoms[-1][0] + f" pays {number(c.pays)}", atoms[-1][1])]
        self.stmt(indent, [atoms], self.origin(c), blank=blank)

    def gate_rule(self, g: ir.GateRule, indent: int, blank: bool) -> None:
        if g.stages is not None and not g.stages:
            raise ValueError("a gate rule needs '*' or at least one stage")
        stages = "*" if g.stages is None else ", ".join(s.name for s in g.stages)
        atoms = prefixed(f"gate {stages}: ", self.atoms(g.expr))
        self.stmt(indent, [atoms], self.origin(g), blank=blank)
