"""Rule: the task-level reward (M2) is what the task's binds say, each term once, all bound.

- ``overlapping-bind`` (warning): a task-level bind whose every term an earlier bind of the same
  component already gives (``bind dist(gripper, can)`` then ``bind dist(gripper, can_1)``). A
  term counts once, so the later bind adds nothing; it is usually a slip.
- ``unbound-task-component`` (warning): the task's ``mask`` selects a component that no
  task-level bind covers. M2 then falls back to each failure's binding for it, so the
  task-level reward is no longer the same whatever failed, and M2 differs from M3 only by the
  mask. Bind it over the task's entities (a class argument gives one term per instance).
"""

from __future__ import annotations

from recospec.lang import ir
from recospec.lang.diagnostics import Diagnostic
from recospec.lang.lint.report import warning
from recospec.lang.lint.sites import all_tasks

# the codes this rule emits, with their level (docs/diagnostics.md)
CODES = {"overlapping-bind": "warning", "unbound-task-component": "warning"}


def diagnose(spec: ir.Spec) -> list[Diagnostic]:
    out: list[Diagnostic] = []
    for task in all_tasks(spec):
        out += _overlaps(task)
        out += _unbound(task)
    return out


def _overlaps(task: ir.TaskDecl) -> list[Diagnostic]:
    out = []
    given: dict[str, set[tuple[str, ...]]] = {}
    written: set[tuple[str, ...]] = set()
    for bind in task.binds:
        terms = set(task.bind_entities(bind))
        earlier = given.setdefault(bind.component.name, set())
        text = (bind.component.name, *(a.name for a in bind.args))
        if text in written:
            continue  # the same bind twice is a duplicate-name error already
        written.add(text)
        if terms and terms <= earlier:
            args = ", ".join(a.name for a in bind.args)
            out.append(warning(
                "overlapping-bind",
                f"expected task-level bind {bind.component.name}({args}) to add a term, found "
                f"every one of its terms given by an earlier bind of {bind.component.name}",
                bind,
                "remove it: a term counts once however many binds give it",
            ))
        earlier |= terms
    return out


def _unbound(task: ir.TaskDecl) -> list[Diagnostic]:
    if task.mask is None:
        return []
    bound = {b.component.name for b in task.binds}
    out = []
    for entry in task.mask.entries:
        if entry.value == 1 and entry.component not in bound:
            name = entry.component
            out.append(warning(
                "unbound-task-component",
                f"expected a task-level bind for '{name}', which the mask of task "
                f"'{task.name}' selects, found none: M2 falls back to each failure's binding",
                entry,
                f"add 'bind {name}(...)' over the task's entities (a class gives one term per "
                "instance), or set its task mask entry to 0",
            ))
    return out
