"""Failure injection for the scripted base (M1): rates, draws and the failing job's phases.

At configurable per-failure rates (``rates``, default :data:`DEFAULT_RATES`) the first pick and
place of each object fails in one of the catalog's ways; the draws come from the policy's own
generator, seeded by ``reset(seed=...)``:

=============================== ==========================================================
failure                          what the policy does
=============================== ==========================================================
``dropped_vegetable_on_table``   opens mid-carry over the table
``fallen_can_on_table``          same with a can (it falls over or stands on the table)
``dropped_vegetable_on_ground``  carries the vegetable beside the table and lets it fall
``dropped_can_on_ground``        lets go beside the trash can, over the floor
``wrong_<class>_receptacle``     places the vegetable in another receptacle
``can_held_not_released``        goes to the bin and never opens: holds the can to the end
``dropped_box/_cable``           opens while lifting the object off the floor
``object_grasped_not_inserted``  stops beside the toolbox holding the object, to the end
``unclosed_lid``                 skips the lid (and believes it closed)
=============================== ==========================================================

The base is closed-loop: after a drop or a wrong placement its next job starts from what it
sees, so it goes for the object again, and meets the weakness of that situation
(recospec/fetch/weakness.py). A held object it freezes with stays held to the end.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from recospec.errors import UsageError
from recospec.fetch import layout as L
from recospec.fetch import skills as S
from recospec.fetch.controllers import CLOSE, Phase, fixed
from recospec.fetch.failures import FAILURES
from recospec.fetch.tasks import TASKS, TaskDef

#: Per-failure probability that one object's pick and place fails that way (the lid: that it
#: is left open). Chosen for the open-loop base that never went back for a failed object, so
#: that with its own misses (nominal success 0.90, 1.00, 0.95 over 20 seeds) the no-recovery
#: success came near the paper's simulated M1 (sorting 0.30, soda 0.55, toolbox 0.25).
#: Measured numbers: docs/results/m1_baseline.md.
DEFAULT_RATES: dict[str, dict[str, float]] = {
    "sorting_vegetables": {
        "wrong_broccoli_receptacle": 0.06, "wrong_corn_receptacle": 0.06,
        "wrong_pumpkin_receptacle": 0.06, "dropped_vegetable_on_table": 0.05,
        "dropped_vegetable_on_ground": 0.035,
    },
    "soda_can_disposal": {
        "fallen_can_on_table": 0.09, "dropped_can_on_ground": 0.08,
        "can_held_not_released": 0.03,
    },
    "toolbox_organization": {
        "dropped_box": 0.25, "dropped_cable": 0.25, "object_grasped_not_inserted": 0.07,
        "unclosed_lid": 0.30,
    },
}

#: Injected failures the policy freezes in: it keeps holding the object to the end.
STUCK = ("can_held_not_released", "object_grasped_not_inserted")


@dataclass
class Injection:
    failure: str
    obj: str | None
    step: int | None = None  # the env step at which it happened (None: not reached yet)


def applicable(task: TaskDef, obj: str) -> list[str]:
    """The object-level failures of ``task`` that can happen to ``obj``'s pick and place."""
    kind = task.objects[obj].name
    if task.name == "sorting_vegetables":
        return [f"wrong_{kind}_receptacle", "dropped_vegetable_on_table",
                "dropped_vegetable_on_ground"]
    if task.name == "soda_can_disposal":
        return ["fallen_can_on_table", "dropped_can_on_ground", "can_held_not_released"]
    return ["dropped_box" if obj == "camera_box" else "dropped_cable",
            "object_grasped_not_inserted"]


def check_rates(task: str, rates: Mapping[str, float] | None) -> dict[str, float]:
    """Validated rates for ``task`` (None: the defaults); UsageError names every problem."""
    if task not in TASKS:
        raise UsageError(f"expected a task among {sorted(TASKS)}, found {task!r}")
    if rates is None:
        return dict(DEFAULT_RATES[task])
    known = set(FAILURES[task])
    problems = [f"unknown failure {k!r}" for k in rates if k not in known]
    problems += [f"{k} = {v!r} is not a probability" for k, v in rates.items()
                 if k in known and not (isinstance(v, (int, float)) and 0.0 <= v <= 1.0)]
    if not problems:
        for obj in TASKS[task].objects:
            total = sum(rates.get(f, 0.0) for f in applicable(TASKS[task], obj))
            if total > 1.0:
                problems.append(f"the rates for {obj} sum to {total:g} > 1")
    if problems:
        raise UsageError(
            f"expected failure rates in [0, 1] for failures of {task} "
            f"({', '.join(sorted(known))}), found " + "; ".join(problems)
        )
    return {k: float(v) for k, v in rates.items()}


def draw(task: TaskDef, rates: Mapping[str, float], obj: str,
         rng: np.random.Generator) -> str | None:
    """The failure this pick and place of ``obj`` meets, or None."""
    u, acc = rng.uniform(), 0.0
    for failure in applicable(task, obj):
        acc += rates.get(failure, 0.0)
        if u < acc:
            return failure
    return None


def failing_phases(task: TaskDef, view, obj: str, spot: np.ndarray, failure: str,
                   safe_z: float, rng: np.random.Generator) -> tuple[list[Phase], int]:
    """What replaces ``place(spot)`` after the pick when ``failure`` is injected, and the index
    (in that list) of the phase at which the failure happens. ``dropped_box/_cable`` replace
    the pick's last phase (its lift): the list then starts with the shorter lift."""
    if failure in ("dropped_vegetable_on_table", "fallen_can_on_table"):
        start = view.pos(obj)
        mid = start + rng.uniform(0.25, 0.6) * (spot - start)
        mid[:2] = np.clip(mid[:2], [L.TABLE_AREA.x0, L.TABLE_AREA.y0],
                          [L.TABLE_AREA.x1, L.TABLE_AREA.y1])
        return [S.carry(mid, safe_z, obj), S.release_here(obj)], 1
    if failure in ("dropped_vegetable_on_ground", "dropped_can_on_ground"):
        region = L.GROUND_LEFT if (failure == "dropped_can_on_ground"
                                   or view.pos(obj)[1] > 0.75) else L.GROUND_RIGHT
        beside = np.r_[region.sample(rng), rng.uniform(0.30, 0.42)]
        phases = S.place(beside, safe_z, obj)[:-1]
        return phases, len(phases) - 1
    if failure.startswith("wrong_"):
        others = [r for r in task.receptacles if r != task.goals[obj]]
        wrong = task.receptacles[others[int(rng.integers(len(others)))]]
        phases = S.place(S.drop_point(wrong, int(rng.integers(3)), 3), safe_z, obj)
        return phases, 2  # the release
    if failure == "can_held_not_released":
        phases = S.place(spot, safe_z, obj)[:2]
        return [*phases, S.hold_forever(spot, CLOSE, obj=obj)], 2
    if failure in ("dropped_box", "dropped_cable"):
        height = rng.uniform(0.10, 0.30)
        return [S.straight_up(height, CLOSE, obj=obj), S.release_here(obj)], 1
    if failure == "object_grasped_not_inserted":
        beside = np.array([rng.uniform(0.95, 1.20), rng.uniform(0.28, 0.40),
                           rng.uniform(0.55, 0.62)])
        return [S.carry(beside, safe_z, obj),
                Phase("lower", fixed(beside), CLOSE, tol=0.02, max_steps=20, obj=obj),
                S.hold_forever(beside, CLOSE, obj=obj)], 2
    raise ValueError(f"no injected phases for {failure!r}")
