"""Failure initializers: one function per failure of the three specs, each a seeded :class:`Plan`.

``FAILURES[task][name](task_def, rng)`` describes a state that reproduces the failure, with the
failed object, where it lies and the rest of the scene drawn from ``rng``. The rest of the
scene shows plausible progress: each other object is, with probability one half, already in
its goal receptacle, else where the task starts it. The gripper is where it would be right
after the failure (just above a dropped or misplaced object, fingers open; or holding an object
with closed fingers), and the failed object is the one nearest to it, which is how the specs'
``choose lowest norm(pos(obj) - pos(gripper))`` picks it.

``plan.info`` records the ground truth (``object``, ``receptacle``, ``surface`` ...), for tests
and for a detector's evaluation; nothing downstream needs to trust it.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from recospec.errors import UsageError
from recospec.fetch import layout as L
from recospec.fetch.objects import BROCCOLI, CORN, PUMPKIN
from recospec.fetch.placement import PlacementError, Pose
from recospec.fetch.plan import Plan
from recospec.fetch.tasks import TASKS, TaskDef, open_lid_angle, place_progress

Initializer = Callable[[TaskDef, np.random.Generator], Plan]
FAILURES: dict[str, dict[str, Initializer]] = {name: {} for name in TASKS}

#: A lying can may turn this far from the x axis and still be pinched across (radians).
LYING_CAN_YAW = np.radians(35.0)
#: A held can sits this far below the grip site, clear of the palm (palm at +0.052 m).
CAN_HOLD_DROP = 0.015
#: Right after a failure the gripper hovers this far above the failed object (m), jittered
#: sideways by up to ``JITTER``; no other object's centre comes within ``CLEARANCE`` of it
#: (plus that object's own footprint), so the failed object is the one nearest the gripper.
HOVER = (0.06, 0.10)
JITTER = 0.015
CLEARANCE = 0.10


class UnknownFailureError(UsageError, ValueError):
    """``reset(options={"failure": ...})`` named a failure the task does not declare."""


def failure(task: str, name: str) -> Callable[[Initializer], Initializer]:
    def register(fn: Initializer) -> Initializer:
        FAILURES[task][name] = fn
        return fn

    return register


def failure_plan(task: TaskDef, name: str, rng: np.random.Generator) -> Plan:
    """The plan for failure ``name`` of ``task``, or :class:`UnknownFailureError` listing names."""
    table = FAILURES[task.name]
    if not isinstance(name, str) or name not in table:
        raise UnknownFailureError(
            f"expected one of the failures of {task.name} ({', '.join(sorted(table))}), "
            f"found {name!r}"
        )
    plan = table[name](task, rng)
    plan.info = {"failure": name, **plan.info}
    return plan


def _pick(rng: np.random.Generator, names):
    names = list(names)
    return names[int(rng.integers(len(names)))]


def _jittered(pos, rng: np.random.Generator, z: float) -> np.ndarray:
    return np.array([pos[0] + rng.uniform(-JITTER, JITTER), pos[1] + rng.uniform(-JITTER, JITTER),
                     z])


def _hover(plan: Plan, obj: str, placer, rng: np.random.Generator) -> None:
    """Gripper just above the failed object; keep every object placed later clear of it."""
    p = plan.poses[obj].pos
    plan.grip = _jittered(p, rng, p[2] + rng.uniform(*HOVER))
    placer.obstacle(p[:2], CLEARANCE, tag=None)


def _above_ground(pos, rng):
    """Where the gripper is right after dropping ``pos``'s object beside the table."""
    return _jittered(pos, rng, rng.uniform(0.25, 0.40))


def _inside(task: TaskDef, receptacle: str, placer, kind) -> Pose:
    pose = task.receptacles[receptacle].place(placer, kind)
    if pose is None:
        raise PlacementError(f"no room for a {kind.name} in {receptacle}")
    return pose


def _on_table(task: TaskDef, rng: np.random.Generator, obj: str, region, **pose) -> Plan:
    """``obj`` left on the table in ``region``, the rest showing progress, the gripper hovering."""
    placer, plan = task.placer(rng), Plan()
    plan.poses[obj] = placer.in_region(task.objects[obj], region, L.TABLE_TOP, **pose)
    _hover(plan, obj, placer, rng)
    place_progress(task, placer, plan, _others(task, obj), rng)
    plan.info = {"object": obj, "surface": "table"}
    return plan


def _on_ground(task: TaskDef, rng: np.random.Generator, obj: str, region, **pose) -> Plan:
    """``obj`` dropped on the floor in ``region``, the rest showing progress, the gripper above."""
    placer, plan = task.placer(rng), Plan()
    plan.poses[obj] = placer.in_region(task.objects[obj], region, L.FLOOR_Z, **pose)
    place_progress(task, placer, plan, _others(task, obj), rng)
    plan.grip = _above_ground(plan.poses[obj].pos, rng)
    plan.info = {"object": obj, "surface": "floor"}
    return plan


def _others(task: TaskDef, *failed: str) -> list[str]:
    return [n for n in task.objects if n not in failed]


# ---- sorting_vegetables -------------------------------------------------------------------------

def _wrong_receptacle(kind) -> Initializer:
    def initializer(task: TaskDef, rng: np.random.Generator) -> Plan:
        obj = _pick(rng, task.instances(kind))
        wrong = _pick(rng, [r for r in task.receptacles if r != task.goals[obj]])
        placer, plan = task.placer(rng), Plan()
        plan.poses[obj] = _inside(task, wrong, placer, kind)
        _hover(plan, obj, placer, rng)
        place_progress(task, placer, plan, _others(task, obj), rng)
        plan.info = {"object": obj, "receptacle": wrong}
        return plan

    initializer.__doc__ = f"A {kind.name} in a receptacle other than its goal; gripper just above."
    return initializer


for _kind in (BROCCOLI, CORN, PUMPKIN):
    failure("sorting_vegetables", f"wrong_{_kind.name}_receptacle")(_wrong_receptacle(_kind))


@failure("sorting_vegetables", "dropped_vegetable_on_table")
def dropped_vegetable_on_table(task: TaskDef, rng: np.random.Generator) -> Plan:
    """A vegetable lies on the table outside every receptacle, where it slipped from the gripper."""
    return _on_table(task, rng, _pick(rng, task.objects), L.TABLE_AREA)


@failure("sorting_vegetables", "dropped_vegetable_on_ground")
def dropped_vegetable_on_ground(task: TaskDef, rng: np.random.Generator) -> Plan:
    """A vegetable fell off the table onto the floor beside it (the robot's left or right)."""
    side = _pick(rng, L.GROUNDS)
    plan = _on_ground(task, rng, _pick(rng, task.objects), L.GROUNDS[side])
    plan.info["side"] = side
    return plan


# ---- soda_can_disposal ---------------------------------------------------------------------------

@failure("soda_can_disposal", "fallen_can_on_table")
def fallen_can_on_table(task: TaskDef, rng: np.random.Generator) -> Plan:
    """A can lies on its side on the table, the gripper open just above it."""
    plan = _on_table(task, rng, _pick(rng, task.objects), L.CAN_AREA, lying=True,
                     max_yaw=LYING_CAN_YAW)
    plan.info["lying"] = True
    return plan


@failure("soda_can_disposal", "dropped_can_on_ground")
def dropped_can_on_ground(task: TaskDef, rng: np.random.Generator) -> Plan:
    """A can lies (or stands) on the floor near the trash can, beside the table."""
    obj = _pick(rng, task.objects)
    lying = bool(rng.uniform() < 0.7)
    plan = _on_ground(task, rng, obj, L.GROUND_LEFT, lying=lying,
                      max_yaw=LYING_CAN_YAW if lying else None)
    plan.info["lying"] = lying
    return plan


@failure("soda_can_disposal", "can_held_not_released")
def can_held_not_released(task: TaskDef, rng: np.random.Generator) -> Plan:
    """The gripper holds a can upright above or just beside the trash can's opening."""
    obj = _pick(rng, task.objects)
    placer, plan = task.placer(rng), Plan()
    place_progress(task, placer, plan, _others(task, obj), rng)
    bx, by = L.BIN_CENTRE
    plan.grip = np.array([bx + rng.uniform(-0.12, 0.06), by + rng.uniform(-0.10, 0.05),
                          rng.uniform(0.45, 0.60)])
    plan.held, plan.held_drop = obj, CAN_HOLD_DROP
    plan.info = {"object": obj, "receptacle": "trash_can"}
    return plan


# ---- toolbox_organization ---------------------------------------------------------------------

def _dropped(obj: str) -> Initializer:
    def initializer(task: TaskDef, rng: np.random.Generator) -> Plan:
        plan = _on_ground(task, rng, obj, task.start_area)
        plan.hinges["toolbox_lid"] = open_lid_angle(rng)
        return plan

    initializer.__doc__ = f"The {obj} lies on the ground beside the table; the lid is open."
    return initializer


failure("toolbox_organization", "dropped_box")(_dropped("camera_box"))
failure("toolbox_organization", "dropped_cable")(_dropped("cable"))


@failure("toolbox_organization", "object_grasped_not_inserted")
def object_grasped_not_inserted(task: TaskDef, rng: np.random.Generator) -> Plan:
    """The gripper holds the cable or the box beside the toolbox, not yet over its opening."""
    obj = _pick(rng, task.objects)
    placer, plan = task.placer(rng), Plan()
    place_progress(task, placer, plan, _others(task, obj), rng)  # in the toolbox or on the ground
    plan.hinges["toolbox_lid"] = open_lid_angle(rng)
    plan.grip = np.array([rng.uniform(0.95, 1.25), rng.uniform(0.28, 0.40),
                          rng.uniform(0.50, 0.62)])
    plan.held = obj
    plan.info = {"object": obj}
    return plan


@failure("toolbox_organization", "unclosed_lid")
def unclosed_lid(task: TaskDef, rng: np.random.Generator) -> Plan:
    """Both objects are in the toolbox, its lid is open at some angle, the gripper is clear of it."""
    placer, plan = task.placer(rng), Plan()
    for name in ("camera_box", "cable"):  # the bulkier first: the cable fits along a wall
        plan.poses[name] = _inside(task, "toolbox", placer, task.objects[name])
    plan.hinges["toolbox_lid"] = open_lid_angle(rng, low=0.5)
    plan.grip = np.array([rng.uniform(1.12, 1.25), rng.uniform(0.84, 0.95),
                          rng.uniform(0.55, 0.65)])
    plan.info = {"object": "toolbox_lid"}
    return plan
