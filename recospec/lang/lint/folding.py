"""One diagnostic per cause: follow-on problems are folded into the diagnostic of their cause.

Not a rule (it emits no code of its own): :func:`recospec.lang.lint.lint` runs it over what
every rule found. Two kinds of follow-on are folded, each becoming a note (with its span) of
the diagnostic that stays (docs/diagnostics.md, "One diagnostic per cause"):

- **the same missing declaration, used again.** An undefined kind, function, component, stage,
  class or name reported with the very same message at several places is one cause (the
  declaration is missing or misspelled where it is declared): the first place keeps the
  diagnostic, every other place becomes a note "found again here".
- **a misspelled components list.** ``components dist, grsp, place`` makes every mask that lists
  ``grasp`` a ``mask-mismatch`` and every ``bind grasp(...)`` a ``component-not-in-task``. When
  the masks agree on the name (or one declared component is close to it), those are notes of
  the ``undefined-component`` of the list entry, whose hint names the correction.

A missing ``import`` is folded by the loader, which can see the files that would have declared
the names (``recospec/lang/imports.py``).
"""

from __future__ import annotations

import difflib

from recospec.lang import ir
from recospec.lang.builtins import BUILTINS
from recospec.lang.diagnostics import Diagnostic, Note, SourceSpan
from recospec.lang.lint.sites import all_binds, all_tasks, expression_sites, kind_refs
from recospec.lang.lint.walk import calls

# codes whose message names the missing thing and its namespace: equal messages, one cause
SAME_CAUSE_CODES = frozenset({
    "undefined-component", "undefined-function", "undefined-kind", "undefined-stage",
    "undefined-class", "undefined-name",
})
AGAIN = "found again here"


def fold(spec: ir.Spec, diagnostics: list[Diagnostic]) -> list[Diagnostic]:
    """``diagnostics`` with follow-ons folded into their cause; order otherwise kept."""
    return _unused_by_typo(spec, _components_typos(spec, _same_cause(diagnostics)))


def _same_cause(diagnostics: list[Diagnostic]) -> list[Diagnostic]:
    leaders: dict[tuple[str, str], int] = {}
    out: list[Diagnostic] = []
    for d in diagnostics:
        key = (d.code, d.message)
        if d.code not in SAME_CAUSE_CODES or d.span is None:
            out.append(d)
            continue
        if key not in leaders:
            leaders[key] = len(out)
            out.append(d)
            continue
        i = leaders[key]
        out[i] = with_notes(out[i], Note(message=AGAIN, span=d.span), *d.notes)
    return out


def with_notes(d: Diagnostic, *notes: Note, hint: str | None = None) -> Diagnostic:
    update: dict = {"notes": (*d.notes, *notes)}
    if hint is not None:
        update["hint"] = hint
    return d.model_copy(update=update)


def _components_typos(spec: ir.Spec, diagnostics: list[Diagnostic]) -> list[Diagnostic]:
    by_span: dict[tuple[str, SourceSpan], int] = {
        (d.code, d.span): i for i, d in enumerate(diagnostics) if d.span is not None
    }
    components = sorted(f.name for f in spec.functions.values() if f.category == "component")
    dropped: set[int] = set()
    updated: dict[int, Diagnostic] = {}
    for task in all_tasks(spec):
        fixes = _corrections(task, components, by_span)
        if not fixes:
            continue
        fixed = list(task.component_names)
        for position, (_, correction) in fixes.items():
            fixed[position] = correction
        leader = min(index for index, _ in fixes.values())
        notes: list[Note] = []
        for owner, mask in _masks(task):
            i = by_span.get(("mask-mismatch", mask.span))
            if i is not None and [e.component for e in mask.entries] == fixed:
                dropped.add(i)
                named = " and ".join(f"'{c}'" for _, c in fixes.values())
                notes.append(Note(message=f"the mask of {owner} lists {named}", span=mask.span))
        corrections = {c for _, c in fixes.values()}
        for owner, bind in _binds(task):
            i = by_span.get(("component-not-in-task", bind.component.span))
            if i is not None and bind.component.name in corrections:
                dropped.add(i)
                notes.append(Note(message=f"{owner} binds '{bind.component.name}'",
                                  span=bind.component.span))
        notes.sort(key=lambda n: (n.span.line, n.span.column) if n.span else (0, 0))
        for index, correction in fixes.values():
            d = updated.get(index, diagnostics[index])
            hint = f"did you mean '{correction}'?"
            if notes:
                hint += " the masks and binds noted below name it"
            updated[index] = with_notes(d, *(notes if index == leader else ()), hint=hint)
    return [updated.get(i, d) for i, d in enumerate(diagnostics) if i not in dropped]


def _corrections(task: ir.TaskDecl, components: list[str], by_span) -> dict[int, tuple[int, str]]:
    """List position -> (index of its undefined-component diagnostic, the likely name)."""
    fixes: dict[int, tuple[int, str]] = {}
    listed = set(task.component_names)
    masks = [m for _, m in _masks(task) if len(m.entries) == len(task.components)]
    for position, ident in enumerate(task.components):
        index = by_span.get(("undefined-component", ident.span))
        if index is None:
            continue
        in_masks = {m.entries[position].component for m in masks}
        if len(in_masks) == 1 and (name := in_masks.pop()) in components and name not in listed:
            fixes[position] = (index, name)
            continue
        close = difflib.get_close_matches(
            ident.name, [c for c in components if c not in listed], n=1, cutoff=0.6)
        if close:
            fixes[position] = (index, close[0])
    return fixes


def references(spec: ir.Spec) -> dict[SourceSpan, tuple[str, str]]:
    """Span of each use of a kind, a component or a function -> (category, name)."""
    out: dict[SourceSpan, tuple[str, str]] = {}
    for ident in kind_refs(spec):
        if ident.span is not None:
            out[ident.span] = ("kind", ident.name)
    for task in all_tasks(spec):
        for ident in task.components:
            if ident.span is not None:
                out[ident.span] = ("component", ident.name)
        for _, bind in all_binds(task):
            if bind.component.span is not None:
                out[bind.component.span] = ("component", bind.component.name)
    for site in expression_sites(spec):
        for call in calls(site.expr):
            if call.span is not None:
                out.setdefault(call.span, ("function", call.func))
    return out


_CATEGORY = {"undefined-kind": "kind", "undefined-function": "function",
             "undefined-component": "component"}


def _unused_by_typo(spec: ir.Spec, diagnostics: list[Diagnostic]) -> list[Diagnostic]:
    """``holdng(cube)`` everywhere leaves gate ``holding`` unused: the unused-declaration
    warning is a note of the misspelled use."""
    unused = {d.span: i for i, d in enumerate(diagnostics) if d.code == "unused-declaration"}
    if not unused:
        return diagnostics
    refs = references(spec)
    decls: dict[str, dict[str, ir.Node]] = {
        "kind": dict(spec.kinds),
        "function": {**dict.fromkeys(BUILTINS), **spec.functions},
        "component": {n: f for n, f in spec.functions.items() if f.category == "component"},
    }
    dropped: set[int] = set()
    out = list(diagnostics)
    for i, d in enumerate(diagnostics):
        category, name = refs.get(d.span, (None, None)) if d.code in _CATEGORY else (None, None)
        if category is None:
            continue
        close = difflib.get_close_matches(name, sorted(decls[category]), n=1, cutoff=0.6)
        decl = decls[category].get(close[0]) if close else None
        j = unused.get(decl.span) if decl is not None else None
        if j is None or j in dropped:
            continue
        dropped.add(j)
        what = getattr(decl, "category", "kind")
        out[i] = with_notes(out[i], Note(
            message=f"{what} '{close[0]}' is declared here and nothing else uses it",
            span=decl.span))
    return [d for i, d in enumerate(out) if i not in dropped]


def _masks(task: ir.TaskDecl):
    if task.mask is not None:
        yield f"task '{task.name}'", task.mask
    for failure in task.failures:
        if failure.mask is not None:
            yield f"failure '{failure.name}'", failure.mask


def _binds(task: ir.TaskDecl):
    for bind in task.binds:
        yield f"task '{task.name}'", bind
    for failure in task.failures:
        for bind in failure.binds:
            yield f"failure '{failure.name}'", bind
