"""Every declaration of a loaded spec, and every name written in it with what it refers to.

Built from the IR and the sources of a :class:`~recospec.lang.loader.LoadResult` (the root
file and all it imports), so hover and go-to-definition work across imports. Names inside
expressions are resolved with the linter's own scope rules (``lint/scopes.py``): a ``g`` in a
gate body is that gate's parameter, the same ``g`` in a role filter the failure's role.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from recospec.lang import ir
from recospec.lang.builtins import BUILTINS
from recospec.lang.diagnostics import SourceSpan
from recospec.lang.lint import scopes
from recospec.lang.lint.sites import all_binds, all_tasks, expression_sites
from recospec.lang.typesys import ANY_ENTITY, VECTOR_MEMBERS


@dataclass(frozen=True)
class Symbol:
    """A declaration: what it is, its name, where (the whole declaration and the name)."""

    kind: str  # kind component gate def task entity class stage failure role param attribute
    # variable builtin import
    name: str
    detail: str  # one line, as it would be written: "gate holding(o: object) -> bool"
    doc: str | None = None  # markdown
    span: SourceSpan | None = None  # the declaration
    name_span: SourceSpan | None = None  # its name
    task: str | None = None  # the task it belongs to, for entities, stages, failures, roles


@dataclass(frozen=True)
class Reference:
    span: SourceSpan  # the written name
    target: Symbol


@dataclass
class Index:
    symbols: list[Symbol] = field(default_factory=list)
    references: list[Reference] = field(default_factory=list)

    def at(self, file: str, line: int, column: int) -> Reference | None:
        """The reference whose name covers the 1-based ``line``, ``column`` (its end counts)."""
        best = None
        for ref in self.references:
            s = ref.span
            inside = s.file == file and s.line == line and s.column <= column <= (s.end_column or 0)
            if inside and (best is None or s.column > best.span.column):
                best = ref
        return best

    def named(self, name: str, kinds: tuple[str, ...] = ()) -> list[Symbol]:
        return [s for s in self.symbols if s.name == name and (not kinds or s.kind in kinds)]


def build(spec: ir.Spec | None, sources: dict[str, str]) -> Index:
    index = Index()
    if spec is None:
        return index
    _Builder(spec, sources, index).run()
    return index


def _kinds_text(idents) -> str:
    return " | ".join(i.name for i in idents)


class _Builder:
    def __init__(self, spec: ir.Spec, sources: dict[str, str], index: Index):
        self.spec, self.sources, self.index = spec, sources, index
        self.by_span: dict[tuple[str, SourceSpan | None], Symbol] = {}
        self.globals: dict[tuple[str, str], Symbol] = {}

    # ---- declarations -------------------------------------------------------------------

    def declare(self, kind: str, name: str, node, detail: str, doc=None, task=None,
                alias: str | None = None) -> Symbol:
        span = node.span if node is not None else None
        sym = Symbol(kind, name, detail, doc, span, self.name_span(name, span), task)
        self.index.symbols.append(sym)
        self.by_span[(alias or kind, span)] = sym
        if sym.name_span is not None:
            self.index.references.append(Reference(sym.name_span, sym))
        return sym

    def name_span(self, name: str, span: SourceSpan | None) -> SourceSpan | None:
        """Where ``name`` is first written inside ``span`` (after its keyword)."""
        if span is None:
            return None
        lines = self.sources.get(span.file, "").split("\n")
        for ln in range(span.line, min(span.end_line or span.line, len(lines)) + 1):
            start = span.column - 1 if ln == span.line else 0
            m = re.compile(rf"\b{re.escape(name)}\b").search(lines[ln - 1], start)
            if m:
                return SourceSpan(file=span.file, line=ln, column=m.start() + 1, end_line=ln,
                                  end_column=m.end() + 1)
        return None

    def run(self) -> None:
        for module in self.spec.modules:
            for kind in module.kinds:
                self.kind(kind)
            for fn in module.functions:
                self.function(fn)
        for task in all_tasks(self.spec):
            self.task(task)
        for b in BUILTINS.values():
            args = ", ".join(b.slots) + (", ..." if b.variadic else "")
            result = b.result.shape if b.result is not None else "the type of its value"
            self.globals[("builtin", b.name)] = Symbol(
                "builtin", b.name, f"builtin {b.name}({args}) -> {result}", b.doc or None)
        for module in self.spec.modules:
            for fn in module.functions:
                self.expression_refs_fn(fn)
        self.expressions()
        for task in all_tasks(self.spec):
            self.task_refs(task)

    def kind(self, kind: ir.KindDecl) -> None:
        attrs = ", ".join(f"{a.name}: {a.type}" + (f" = {a.default:g}" if a.default is not None
                                                   else "") for a in kind.attrs)
        sym = self.declare("kind", kind.name, kind, f"kind {kind.name}" + (
            f" {{ {attrs} }}" if attrs else ""))
        self.globals[("kind", kind.name)] = sym
        for a in kind.attrs:
            default = f" = {a.default:g}" if a.default is not None else ""
            self.declare("attribute", a.name, a, f"{a.name}: {a.type}{default}",
                         f"an attribute of kind `{kind.name}`", alias=f"attribute:{kind.name}")

    def function(self, fn: ir.FunctionDecl) -> None:
        params = ", ".join(f"{p.name}: {_kinds_text(p.kinds)}" for p in fn.params)
        sym = self.declare(fn.category, fn.name, fn,
                           f"{fn.category} {fn.name}({params}) -> {fn.returns}", fn.doc)
        self.globals[("function", fn.name)] = sym
        for p in fn.params:
            self.declare("param", p.name, p, f"{p.name}: {_kinds_text(p.kinds)}",
                         f"a parameter of {fn.category} `{fn.name}`")

    def task(self, task: ir.TaskDecl) -> None:
        self.declare("task", task.name, task, f"task {task.name}", task.instruction)
        t = task.name
        for e in task.entities:
            attrs = ", ".join(f"{a.name} = {a.value:g}" for a in e.attrs)
            doc = _lines(("aliases", ", ".join(f'"{a}"' for a in e.aliases)), ("attributes", attrs))
            self.declare("entity", e.name, e, f"entity {e.name}: {e.kind.name}", doc, t)
        for c in task.classes:
            doc = _lines(("instances", ", ".join(c.instances)),
                         ("aliases", ", ".join(f'"{a}"' for a in c.aliases)))
            self.declare("class", c.name, c, f"class {c.name}[{c.count}]: {c.kind.name}", doc, t)
        for s in task.stages:
            self.declare("stage", s.name, s, f"stage {s.name}",
                         _lines(("aliases", ", ".join(f'"{a}"' for a in s.aliases))), t)
        for f in task.failures:
            doc = _lines(("", f.description or ""),
                         ("stages", ", ".join(s.name for s in f.stages)),
                         ("aliases", ", ".join(f'"{a}"' for a in f.aliases)))
            self.declare("failure", f.name, f, f"failure {f.name}", doc, t)
            for r in f.roles:
                detail = f"role {r.name}: {_kinds_text(r.kinds)}" + (
                    f" from {r.source.name}" if r.source else "")
                self.declare("role", r.name, r, detail, f"a role of failure `{f.name}`\n\n"
                             + _code(self.source_of(r)), t)

    def source_of(self, node: ir.Node, max_lines: int = 6) -> str:
        s = node.span
        if s is None:
            return ""
        lines = self.sources.get(s.file, "").split("\n")[s.line - 1:(s.end_line or s.line)]
        if lines:
            lines[0] = lines[0][s.column - 1:]
        return "\n".join(lines[:max_lines]).strip()

    # ---- references ---------------------------------------------------------------------

    def refer(self, span: SourceSpan | None, target: Symbol | None) -> None:
        if span is not None and target is not None:
            self.index.references.append(Reference(span, target))

    def sym(self, kind: str, node) -> Symbol | None:
        return self.by_span.get((kind, node.span if node is not None else None))

    def task_sym(self, task: ir.TaskDecl, kinds: tuple[str, ...], name: str) -> Symbol | None:
        return next((s for s in self.index.symbols
                     if s.task == task.name and s.kind in kinds and s.name == name), None)

    def task_refs(self, task: ir.TaskDecl) -> None:
        fn = self.globals.get
        for ident in task.components:
            self.refer(ident.span, fn(("function", ident.name)))
        for failure, bind in all_binds(task):
            self.refer(bind.component.span, fn(("function", bind.component.name)))
            for arg in bind.args:
                target = (self.sym("role", failure.role(arg.name)) if failure is not None
                          else self.task_sym(task, ("entity", "class"), arg.name))
                self.refer(arg.span, target)
            stage_idents = [*bind.off, *(i for g in bind.gates for i in (g.stages or ()))]
            for ident in stage_idents:
                self.refer(ident.span, self.task_sym(task, ("stage",), ident.name))
        for entity in (*task.entities, *task.classes):
            self.refer(entity.kind.span, fn(("kind", entity.kind.name)))
        for goal in task.goals:
            for ident in (goal.source, goal.target):
                self.refer(ident.span, self.task_sym(task, ("entity", "class"), ident.name))
        if task.rubric is not None:
            for credit in task.rubric.credits:
                if credit.per is not None:
                    self.refer(credit.per.span, self.task_sym(task, ("class",), credit.per.name))
        masks = [task.mask, *(f.mask for f in task.failures)]
        for mask in masks:
            for entry in (mask.entries if mask is not None else ()):
                self.refer(_prefix(entry.span, entry.component), fn(("function", entry.component)))
        for failure in task.failures:
            for ident in (*failure.stages, *(c.stage for c in failure.completions)):
                self.refer(ident.span, self.task_sym(task, ("stage",), ident.name))
            for role in failure.roles:
                for k in role.kinds:
                    self.refer(k.span, fn(("kind", k.name)))
                if role.source is not None:
                    names = scopes.resolve_label(task, role.source.name)
                    target = self.task_sym(task, ("entity", "class"), role.source.name) or (
                        self.task_sym(task, ("entity",), names[0]) if names else None)
                    self.refer(role.source.span, target)

    def expression_refs_fn(self, fn: ir.FunctionDecl) -> None:
        for p in fn.params:
            for k in p.kinds:
                self.refer(k.span, self.globals.get(("kind", k.name)))

    def expressions(self) -> None:
        for site in expression_sites(self.spec):
            stack: list[tuple[ir.Expr, scopes.Scope]] = [(site.expr, site.scope)]
            while stack:
                node, scope = stack.pop()
                self.expression_node(node, scope)
                if isinstance(node, ir.Quantifier):
                    var = scopes.Symbol(node.var, ANY_ENTITY, "variable", node.span)
                    scope = scope.with_symbol(var)
                stack.extend((c, scope) for c in ir.children(node))

    def expression_node(self, node: ir.Expr, scope: scopes.Scope) -> None:
        if isinstance(node, ir.Ref):
            found = scope.lookup(node.name)
            self.refer(node.span, self.scoped(found, node.name, scope))
        elif isinstance(node, ir.Call):
            target = self.globals.get(("function", node.func)) or self.globals.get(
                ("builtin", node.func))
            self.refer(_prefix(node.span, node.func), target)
        elif isinstance(node, ir.Member) and node.name not in VECTOR_MEMBERS:
            target = next((s for s in self.index.symbols
                           if s.kind == "attribute" and s.name == node.name), None)
            self.refer(_suffix(node.span, node.name), target)
        elif isinstance(node, ir.Quantifier):
            klass = scope.classes.get(node.domain)
            self.refer(self.name_after(node, node.domain), self.sym("class", klass))

    def scoped(self, found: scopes.Symbol | None, name: str, scope: scopes.Scope):
        if found is None:
            return None
        if found.origin == "variable":
            return Symbol("variable", name, f"{name}: {found.type.describe()}",
                          "a quantifier variable", found.span, found.span)
        kind = {"param": "param", "role": "role", "entity": "entity", "instance": "class",
                "class": "class"}[found.origin]
        return self.by_span.get((kind, found.span))

    def name_after(self, node: ir.Quantifier, domain: str) -> SourceSpan | None:
        """The domain's name in ``all(x in domain: ...)``."""
        s = node.span
        if s is None:
            return None
        line = self.sources.get(s.file, "").split("\n")[s.line - 1]
        m = re.compile(rf"\bin\s+({re.escape(domain)})\b").search(line, s.column - 1)
        if m is None:
            return None
        return SourceSpan(file=s.file, line=s.line, column=m.start(1) + 1, end_line=s.line,
                          end_column=m.end(1) + 1)


def _prefix(span: SourceSpan | None, name: str) -> SourceSpan | None:
    if span is None:
        return None
    return SourceSpan(file=span.file, line=span.line, column=span.column, end_line=span.line,
                      end_column=span.column + len(name))


def _suffix(span: SourceSpan | None, name: str) -> SourceSpan | None:
    if span is None or span.end_line is None or span.end_column is None:
        return None
    return SourceSpan(file=span.file, line=span.end_line, column=span.end_column - len(name),
                      end_line=span.end_line, end_column=span.end_column)


def _lines(*pairs: tuple[str, str]) -> str | None:
    out = [f"{k}: {v}" if k else v for k, v in pairs if v]
    return "\n\n".join(out) or None


def _code(text: str) -> str:
    return f"```reco\n{text}\n```" if text else ""
