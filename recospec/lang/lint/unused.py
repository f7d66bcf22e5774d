"""Rule (warnings): declarations nothing uses.

- ``unused-param``: a function parameter its body never reads.
- ``unused-role``: a failure role that no bind passes and no later role's filter reads; the
  compiler would fill it from the pool for nothing (and an empty one could never reject).
- ``unused-declaration``: a kind, component, gate or def declared in a file that declares a
  task, which no task of the loaded spec uses (directly or through calls). A file without
  tasks is a library (``stdlib.reco``): its declarations are there to be imported, so they
  never warn. Entities, classes and stages are never reported: they are the VLM's vocabulary.
"""

from __future__ import annotations

from recospec.lang import ir
from recospec.lang.diagnostics import Diagnostic
from recospec.lang.lint.callgraph import call_graph, reachable
from recospec.lang.lint.report import warning
from recospec.lang.lint.sites import all_functions, all_tasks, kind_refs, task_roots
from recospec.lang.lint.walk import free_names

# the codes this rule emits, with their level (docs/diagnostics.md)
CODES = {"unused-declaration": "warning", "unused-param": "warning", "unused-role": "warning"}


def diagnose(spec: ir.Spec) -> list[Diagnostic]:
    out = [d for fn in all_functions(spec) for d in _params(fn)]
    for task in all_tasks(spec):
        for failure in task.failures:
            out += _roles(failure)
    out += _declarations(spec)
    return out


def _params(fn: ir.FunctionDecl) -> list[Diagnostic]:
    used = free_names(fn.body)
    return [
        warning(
            "unused-param",
            f"expected a use of parameter '{p.name}' in the body of {fn.category} "
            f"'{fn.name}', found none",
            p,
            "remove the parameter, or use it",
        )
        for p in fn.params
        if p.name not in used
    ]


def _roles(failure: ir.FailureDecl) -> list[Diagnostic]:
    used = {a.name for b in failure.binds for a in b.args}
    for i, role in enumerate(failure.roles):
        earlier = {r.name for r in failure.roles[:i]}
        used |= (free_names(role.where) | free_names(role.choose_by)) & earlier
    return [
        warning(
            "unused-role",
            f"expected a use of role '{r.name}' in a bind or a later role's filter of failure "
            f"'{failure.name}', found none",
            r,
            "remove the role, or bind it",
        )
        for r in failure.roles
        if r.name not in used
    ]


def _declarations(spec: ir.Spec) -> list[Diagnostic]:
    roots = set().union(*(task_roots(t) for t in all_tasks(spec)))
    used = reachable(call_graph(spec), roots)
    used_kinds = {ref.name for ref in kind_refs(spec)}
    out = []
    for module in spec.modules:
        if not module.tasks:
            continue
        for kind in module.kinds:
            if kind.name not in used_kinds:
                out.append(_unused(f"kind '{kind.name}'", kind))
        for fn in module.functions:
            if fn.name not in used:
                out.append(_unused(f"{fn.category} '{fn.name}'", fn))
    return out


def _unused(what: str, node: ir.Node) -> Diagnostic:
    return warning(
        "unused-declaration",
        f"expected a use of {what} by a task, found none",
        node,
        "remove it, or move it to a library file without tasks (such as stdlib.reco)",
    )
