"""Rule: every entity passed to a signature has a kind the parameter's kind union admits.

An argument is accepted when each kind it may have is in the union (docs/decisions.md). The
type walk checks calls; this rule adds binds (a role's kinds, or a task entity's kind, against
the component's parameter) and ``from`` labels whose entities a role's kinds can never match.
Kinds that are not declared at all are left to ``undefined-kind``.
"""

from __future__ import annotations

from recospec.lang import ir
from recospec.lang.diagnostics import Diagnostic, SourceSpan
from recospec.lang.lint.infer import expression_diagnostics
from recospec.lang.lint.report import error
from recospec.lang.lint.scopes import kind_names, resolve_label, task_symbols
from recospec.lang.lint.sites import all_binds, all_tasks
from recospec.lang.typesys import Type, entity

# the codes this rule emits, with their level (docs/diagnostics.md)
CODES = {"wrong-kind": "error"}


def diagnose(spec: ir.Spec) -> list[Diagnostic]:
    out = [d for d in expression_diagnostics(spec) if d.code == "wrong-kind"]
    for task in all_tasks(spec):
        out += _binds(spec, task)
        out += _sources(spec, task)
    return out


def _binds(spec: ir.Spec, task: ir.TaskDecl) -> list[Diagnostic]:
    symbols = task_symbols(task)
    out = []
    for failure, bind in all_binds(task):
        fn = spec.functions.get(bind.component.name)
        if fn is None or len(fn.params) != len(bind.args):
            continue
        found: list[Type | None] = []
        for arg in bind.args:
            if failure is not None:
                role = failure.role(arg.name)
                found.append(entity(kind_names(role.kinds)) if role else None)
            else:
                sym = symbols.get(arg.name)
                found.append(sym.type if sym else None)
        bad = [i for i, (t, p) in enumerate(zip(found, fn.params))
               if t is not None and _rejects(spec, kind_names(p.kinds), t)]
        if _swap_fits(spec, bad, found, fn):
            out.append(_swapped(bind, fn, *bad))
            continue
        for i in bad:
            out.append(_wrong_kind(bind.args[i], fn.params[i], found[i], fn, failure))
    return out


def _swap_fits(spec: ir.Spec, bad: list[int], found: list, fn: ir.FunctionDecl) -> bool:
    if len(bad) != 2:
        return False
    i, j = bad
    return not (_rejects(spec, kind_names(fn.params[j].kinds), found[i])
                or _rejects(spec, kind_names(fn.params[i].kinds), found[j]))


def _swapped(bind: ir.BindDecl, fn: ir.FunctionDecl, i: int, j: int) -> Diagnostic:
    names = [a.name for a in bind.args]
    fixed = list(names)
    fixed[i], fixed[j] = names[j], names[i]
    order = ", ".join(f"{p.name}: {' | '.join(k.name for k in p.kinds)}" for p in fn.params)
    return error(
        "wrong-kind",
        f"expected the arguments of {fn.name} in the order of its parameters ({order}), found "
        f"{names[i]} and {names[j]} in each other's place",
        _between(bind.args[i], bind.args[j]) or bind,
        f"swap them: bind {fn.name}({', '.join(fixed)})",
    )


def _between(first: ir.Ident, last: ir.Ident) -> SourceSpan | None:
    """From the start of one name to the end of another, when both are known."""
    a, b = first.span, last.span
    if a is None or b is None:
        return None
    return a.model_copy(update={"end_line": b.end_line, "end_column": b.end_column})


def _wrong_kind(arg: ir.Ident, param: ir.Param, found: Type, fn: ir.FunctionDecl,
                failure: ir.FailureDecl | None) -> Diagnostic:
    union = " | ".join(k.name for k in param.kinds)
    role = failure.role(arg.name) if failure is not None else None
    if role is not None:
        kinds = " | ".join(k.name for k in role.kinds)
        line = f" (line {role.span.line})" if role.span else ""
        what = f"role '{arg.name}'"
        hint = (f"role '{arg.name}' is declared with kind {kinds}{line}: bind a role of kind "
                f"{union}, or change the role's kinds")
    else:
        what = f"entity '{arg.name}'"
        hint = f"bind an entity of kind {union}"
    return error(
        "wrong-kind",
        f"expected an entity of kind {union} for parameter '{param.name}' of {fn.name}, found "
        f"{what}, {found.describe()}",
        arg,
        hint,
    )


def _rejects(spec: ir.Spec, allowed: frozenset[str], found: Type) -> bool:
    """Whether some declared kind ``found`` may have is outside ``allowed`` (all declared)."""
    if found.kinds is None or not all(k in spec.kinds for k in allowed):
        return False
    return any(k in spec.kinds and k not in allowed for k in found.kinds)


def _sources(spec: ir.Spec, task: ir.TaskDecl) -> list[Diagnostic]:
    symbols = task_symbols(task)
    out = []
    for failure in task.failures:
        for role in failure.roles:
            if role.source is None:
                continue
            names = resolve_label(task, role.source.name)
            kinds = {k for n in names if n in symbols for k in symbols[n].type.kinds or ()}
            wanted = kind_names(role.kinds)
            if not names or not all(k in spec.kinds for k in (*kinds, *wanted)):
                continue
            if not kinds & wanted:
                union = " | ".join(k.name for k in role.kinds)
                out.append(
                    error(
                        "wrong-kind",
                        f"expected a label with entities of kind {union} for role "
                        f"'{role.name}', found '{role.source.name}', "
                        f"{entity(kinds).describe()}",
                        role.source,
                        "the role could never be filled; fix its kinds or its 'from' label",
                    )
                )
    return out
