"""Rule: a task that uses ``held`` or ``touched`` declares exactly one gripper entity.

``held(o)`` and ``touched(e)`` read the grasp and contact of "the" gripper, so that a gate need
not bind it (docs/decisions.md, "Gates that need the gripper"): the task's single entity of kind
``gripper``. A task that reaches either builtin (in its own expressions, or through a component,
gate or def it uses) with no gripper entity, or with several, could never be bound.
"""

from __future__ import annotations

from recospec.lang import ir
from recospec.lang.builtins import IMPLICIT_GRIPPER
from recospec.lang.diagnostics import Diagnostic
from recospec.lang.lint.callgraph import builtin_users, call_graph, reachable
from recospec.lang.lint.report import error, names_text
from recospec.lang.lint.sites import all_tasks, task_roots, task_sites
from recospec.lang.lint.walk import calls

# the codes this rule emits, with their level (docs/diagnostics.md)
CODES = {"implicit-gripper": "error"}


def diagnose(spec: ir.Spec) -> list[Diagnostic]:
    users = builtin_users(spec, IMPLICIT_GRIPPER)
    graph = call_graph(spec)
    out = []
    for task in all_tasks(spec):
        direct = any(c.func in IMPLICIT_GRIPPER for s in task_sites(task) for c in calls(s.expr))
        if not direct and not reachable(graph, task_roots(task)) & users:
            continue
        grippers = [e.name for e in task.entities if e.kind.name == "gripper"]
        grippers += [i for c in task.classes if c.kind.name == "gripper" for i in c.instances]
        if len(grippers) != 1:
            out.append(
                error(
                    "implicit-gripper",
                    f"expected exactly one entity of kind gripper in task '{task.name}', which "
                    f"uses held/touched, found {len(grippers)} ({names_text(grippers)})",
                    task,
                    "held(o) and touched(e) read the task's single gripper; declare "
                    "'entity gripper: gripper'" if not grippers else
                    "keep one gripper entity, or use q_grasp(g, o) / contact(g, e) with a role",
                )
            )
    return out
