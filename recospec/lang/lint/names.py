"""Rule: every name refers to something declared (kinds, entities, roles, classes, functions).

Names inside expressions are resolved by the type walk (``infer.py``) under the scope rules of
``scopes.py``; this rule keeps those findings and adds the names written outside expressions:
kinds in signatures and declarations, goals, ``from`` labels, ``per`` classes and bind
arguments. Stages and components have their own rules (``stages.py``, ``components.py``).
"""

from __future__ import annotations

from recospec.lang import ir
from recospec.lang.diagnostics import Diagnostic
from recospec.lang.lint.infer import expression_diagnostics
from recospec.lang.lint.report import did_you_mean, error
from recospec.lang.lint.scopes import resolve_label, task_symbols
from recospec.lang.lint.sites import all_binds, all_tasks, kind_refs

# the codes this rule emits, with their level (docs/diagnostics.md)
CODES = {
    "undefined-name": "error",
    "undefined-function": "error",
    "undefined-class": "error",
    "class-as-value": "error",
    "undefined-kind": "error",
}


def diagnose(spec: ir.Spec) -> list[Diagnostic]:
    out = [d for d in expression_diagnostics(spec) if d.code in CODES]
    out += _kinds(spec)
    for task in all_tasks(spec):
        out += _goals(task)
        out += _roles(task)
        out += _credits(task)
        out += _bind_args(task)
    return out


def _kinds(spec: ir.Spec) -> list[Diagnostic]:
    known = spec.kinds
    return [
        error(
            "undefined-kind",
            f"expected a declared kind, found '{ref.name}'",
            ref,
            did_you_mean(ref.name, known) or f"declare 'kind {ref.name}', or import stdlib.reco",
        )
        for ref in kind_refs(spec)
        if ref.name not in known
    ]


def _goals(task: ir.TaskDecl) -> list[Diagnostic]:
    symbols = task_symbols(task)
    out = []
    for goal in task.goals:
        for ident, what in ((goal.source, "an entity or class"), (goal.target, "an entity")):
            if ident.name not in symbols:
                out.append(
                    error(
                        "undefined-name",
                        f"expected {what} of task '{task.name}', found '{ident.name}'",
                        ident,
                        did_you_mean(ident.name, symbols)
                        or _entities_hint(task, ident.name),
                    )
                )
    return out


def _entities_hint(task: ir.TaskDecl, name: str) -> str:
    names = sorted(task_symbols(task))
    shown = ", ".join(names[:8]) + (", ..." if len(names) > 8 else "")
    return (f"declare 'entity {name}: KIND' in task '{task.name}'"
            + (f", or name one of its entities: {shown}" if names else ""))


def _roles(task: ir.TaskDecl) -> list[Diagnostic]:
    out = []
    for failure in task.failures:
        for role in failure.roles:
            if role.source is not None and not resolve_label(task, role.source.name):
                out.append(
                    error(
                        "undefined-name",
                        f"expected an entity, class or alias of task '{task.name}' after "
                        f"'from', found '{role.source.name}'",
                        role.source,
                        did_you_mean(role.source.name, task_symbols(task))
                        or "'from' takes an entity's or class's name, or one of their aliases",
                    )
                )
    return out


def _credits(task: ir.TaskDecl) -> list[Diagnostic]:
    if task.rubric is None:
        return []
    classes = [c.name for c in task.classes]
    return [
        error(
            "undefined-class",
            f"expected a class ({', '.join(classes) or 'none declared'}) after 'per', found "
            f"'{credit.per.name}'",
            credit.per,
            did_you_mean(credit.per.name, classes)
            or "'per' takes a class; for one entity write 'credit W when ...'",
        )
        for credit in task.rubric.credits
        if credit.per is not None and credit.per.name not in classes
    ]


def _bind_args(task: ir.TaskDecl) -> list[Diagnostic]:
    symbols = task_symbols(task)
    out = []
    for failure, bind in all_binds(task):
        classes_seen: list[str] = []
        for arg in bind.args:
            if failure is not None:
                if failure.role(arg.name) is None:
                    out.append(_not_a_role(failure, arg, arg.name in symbols))
                continue
            sym = symbols.get(arg.name)
            if sym is None:
                out.append(
                    error(
                        "undefined-name",
                        f"expected an entity of task '{task.name}', found '{arg.name}'",
                        arg,
                        did_you_mean(arg.name, symbols) or _entities_hint(task, arg.name),
                    )
                )
            elif sym.origin == "class":
                # one class per task-level bind: one term per instance (M2's entities E_l)
                if classes_seen:
                    out.append(
                        error(
                            "class-as-value",
                            f"expected at most one class in a task-level bind, found "
                            f"'{classes_seen[0]}' and '{arg.name}'",
                            arg,
                            f"a bind makes one term per instance of one class; name instances "
                            f"of the other, such as {arg.name}_1",
                        )
                    )
                classes_seen.append(arg.name)
    return out


def _not_a_role(failure: ir.FailureDecl, arg: ir.Ident, is_entity: bool) -> Diagnostic:
    roles = [r.name for r in failure.roles]
    hint = did_you_mean(arg.name, roles) or (
        f"a failure's bind passes its roles: declare 'role {arg.name}: KIND', or bind one of "
        f"{', '.join(roles)}" if roles else f"declare 'role {arg.name}: KIND' in the failure")
    if is_entity:
        hint = f"a failure binds its roles; declare 'role {arg.name}: ... from {arg.name}'"
    return error(
        "undefined-name",
        f"expected a role of failure '{failure.name}' ({', '.join(roles) or 'none declared'}), "
        f"found '{arg.name}'",
        arg,
        hint,
    )
