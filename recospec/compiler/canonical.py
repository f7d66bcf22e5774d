"""The canonical descriptor of a failure: what a perfect detector would report, from the spec alone.

Its category, its first declared stage (the stage recovery starts in), every entity of the task
as the pool (the pool is a candidate set; role filters and ``choose`` pick the failed object on
each trigger state), confidence 1 and the failure's declared mask (the task's mask when the
failure declares none). Training (one fixed reward per task and failure) and ``recospec rank``
use it when no detector's descriptor is given.
"""

from __future__ import annotations

from typing import Any

from recospec.errors import UsageError
from recospec.lang import ir


def task_decl(spec: ir.Spec, task: str) -> ir.TaskDecl:
    decl = spec.tasks.get(task)
    if decl is None:
        known = ", ".join(sorted(spec.tasks)) or "none"
        raise UsageError(f"expected a task of the spec ({known}), found {task!r}")
    return decl


def failure_decl(decl: ir.TaskDecl, failure: str) -> ir.FailureDecl:
    found = decl.failure(failure)
    if found is None:
        known = ", ".join(f.name for f in decl.failures) or "none"
        raise UsageError(f"expected a failure of task {decl.name} ({known}), found {failure!r}")
    return found


def canonical_descriptor(spec: ir.Spec, task: str, failure: str,
                         stage: str | None = None) -> dict[str, Any]:
    """The descriptor a perfect detector would give for ``failure`` (see the module docstring)."""
    decl = task_decl(spec, task)
    fail = failure_decl(decl, failure)
    if stage is None:
        if not fail.stages:
            raise UsageError(f"expected failure {failure} to declare its stages, found none")
        stage = fail.stages[0].name
    mask = fail.mask if fail.mask is not None else decl.mask
    if mask is None:
        raise UsageError(f"expected a mask on failure {failure} or task {task}, found none")
    entities = [e.name for e in decl.entities] + [c.name for c in decl.classes]
    return {
        "task": decl.name,
        "failure": fail.name,
        "stage": stage,
        "entities": entities,
        "confidence": 1.0,
        "reward_mask": list(mask.vector),
    }
