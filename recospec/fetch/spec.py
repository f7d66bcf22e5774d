"""The shipped spec of each Fetch task, loaded once per process: the one source of truth.

Success, the Q-score, the failure catalog (names, aliases, stages, masks) and the entity
aliases all come from ``specs/<task>.reco``; the environments, the detector and the baseline
ask these helpers instead of restating any of it.
"""

from __future__ import annotations

from functools import cache

from recospec.lang import ir
from recospec.lang.loader import load_spec
from recospec.lang.shipped import shipped_specs_dir
from recospec.reward.metrics import TaskMetrics


@cache
def task_spec(task: str) -> ir.Spec:
    """The checked spec ``specs/<task>.reco`` shipped with recospec."""
    return load_spec(shipped_specs_dir() / f"{task}.reco")


def task_decl(task: str) -> ir.TaskDecl:
    return task_spec(task).tasks[task]


@cache
def task_metrics(task: str) -> TaskMetrics:
    """Success and Q-score of ``task``, computed by the interpreter from its spec."""
    return TaskMetrics(task_spec(task), task)


def failure_mask(task: str, failure: str) -> list[int]:
    """The failure's declared reward mask, in the order of the task's ``components``."""
    decl = task_decl(task)
    entries = {e.component: e.value for e in decl.failure(failure).mask.entries}
    return [int(entries.get(c, 0)) for c in decl.component_names]
