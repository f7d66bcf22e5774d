"""Rule: every entity passed to a signature has a kind the parameter's kind union admits.

An argument is accepted when each kind it may have is in the union (docs/decisions.md). The
type walk checks calls; this rule adds binds (a role's kinds, or a task entity's kind, against
the component's parameter) and ``from`` labels whose entities a role's kinds can never match.
Kinds that are not declared at all are left to ``undefined-kind``.
"""

from __future__ import annotations

from recospec.lang import ir
from recospec.lang.diagnostics import Diagnostic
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
        for arg, param in zip(bind.args, fn.params):
            if failure is not None:
                role = failure.role(arg.name)
                found = entity(kind_names(role.kinds)) if role else None
            else:
                sym = symbols.get(arg.name)
                found = sym.type if sym else None
            if found is not None and _rejects(spec, kind_names(param.kinds), found):
                union = " | ".join(k.name for k in param.kinds)
                out.append(
                    error(
                        "wrong-kind",
                        f"expected an entity of kind {union} for parameter '{param.name}' of "
                        f"{fn.name}, found '{arg.name}', {found.describe()}",
                        arg,
                        f"bind a role or entity of kind {union}",
                    )
                )
    return out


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
