"""The three tasks as data: objects, goals, receptacles, cameras, and their nominal start.

``goals`` mirrors the spec's ``goal`` lines (tests/fetch check that it matches the shipped
spec); initializers use it to put objects where they belong or, for a failure, elsewhere.
Nominal starts follow the paper's appendix: vegetables and cans randomized on the table with
the bowl, dishes and trash can fixed; the cable and camera box randomized on the ground.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from recospec.fetch import layout as L
from recospec.fetch.objects import BROCCOLI, CABLE, CAMERA_BOX, CAN, CORN, PUMPKIN, ObjectKind
from recospec.fetch.placement import Placer, Pose
from recospec.fetch.plan import Plan


@dataclass(frozen=True)
class Receptacle:
    """Where objects go in: a disc (bowl, dish, bin) or a rectangle (toolbox), and its floor."""

    centre: tuple[float, float]
    floor_z: float  # top of the receptacle's floor plate
    rim: float  # height of the rim (top of the walls) above the table or floor it stands on
    radius: float = 0.0  # inner radius of a round receptacle
    half: tuple[float, float] | None = None  # inner half sizes of a rectangular one
    outer: float = 0.0  # radius of a disc that covers it, for keeping other objects away
    max_yaw: float | None = None  # objects inside lie within this yaw of the x axis

    def place(self, placer: Placer, kind: ObjectKind, **kw) -> Pose | None:
        """A free pose inside, or None when the receptacle has no room left for ``kind``."""
        if self.max_yaw is not None:
            kw.setdefault("max_yaw", self.max_yaw)
        if self.half is not None:
            return placer.in_rectangle(kind, self.centre, self.half, self.floor_z,
                                       inside=self.centre, **kw)
        return placer.in_disc(kind, self.centre, self.radius, self.floor_z, inside=self.centre,
                              **kw)


def _disc(centre, base_z, radius, rim) -> Receptacle:
    return Receptacle(centre, base_z + L.RECEPTACLE_BASE, rim, radius=radius,
                      outer=radius + L.RECEPTACLE_WALL)


@dataclass(frozen=True)
class TaskDef:
    name: str
    objects: dict[str, ObjectKind]
    goals: dict[str, str]
    receptacles: dict[str, Receptacle]
    start_area: L.Region
    start_z: float
    hinges: tuple[str, ...] = ()
    camera: dict = field(default_factory=dict)
    nominal: Callable[[TaskDef, np.random.Generator], Plan] | None = None

    def placer(self, rng: np.random.Generator) -> Placer:
        """A placer that already keeps clear of every receptacle."""
        placer = Placer(rng)
        for r in self.receptacles.values():
            placer.obstacle(r.centre, r.outer, tag=r.centre)
        return placer

    def instances(self, kind: ObjectKind) -> list[str]:
        return [n for n, k in self.objects.items() if k is kind]


def place_at_start(task: TaskDef, placer: Placer, plan: Plan, names) -> None:
    """Put ``names`` where the task starts them (table for vegetables and cans, ground else)."""
    for name in names:
        plan.poses[name] = placer.in_region(task.objects[name], task.start_area, task.start_z)


def place_progress(task: TaskDef, placer: Placer, plan: Plan, names, rng,
                   p_done: float = 0.5) -> list[str]:
    """Each of ``names`` is, with probability ``p_done``, already in its goal receptacle
    (if it fits there), else where the task starts it. Returns the names placed in a goal."""
    done, rest = [], []
    for name in names:
        pose = None
        if rng.uniform() < p_done:
            pose = task.receptacles[task.goals[name]].place(placer, task.objects[name])
        if pose is None:
            rest.append(name)
        else:
            plan.poses[name] = pose
            done.append(name)
    place_at_start(task, placer, plan, rest)
    return done


def _nominal(task: TaskDef, rng: np.random.Generator) -> Plan:
    plan = Plan()
    place_at_start(task, task.placer(rng), plan, task.objects)
    for hinge in task.hinges:
        plan.hinges[hinge] = open_lid_angle(rng)
    return plan


def open_lid_angle(rng: np.random.Generator, low: float = 1.5) -> float:
    """A lid opened past vertical (leaning towards the robot), as the nominal start has it."""
    return float(rng.uniform(low, L.LID_MAX_ANGLE - 0.05))


#: Free-camera views (MuJoCo degrees) from beyond the table, looking back at the robot, tilted
#: towards the side where the task's ground objects or trash can are.
_CAMERA = {"distance": 2.1, "elevation": -40.0}

SORTING = TaskDef(
    name="sorting_vegetables",
    objects={
        **{f"broccoli_{i}": BROCCOLI for i in (1, 2, 3)},
        **{f"corn_{i}": CORN for i in (1, 2)},
        **{f"pumpkin_{i}": PUMPKIN for i in (1, 2)},
    },
    goals={
        **{f"broccoli_{i}": "middle_red_dish" for i in (1, 2, 3)},
        **{f"corn_{i}": "right_red_dish" for i in (1, 2)},
        **{f"pumpkin_{i}": "yellow_bowl" for i in (1, 2)},
    },
    receptacles={
        name: _disc(xy, L.TABLE_TOP, L.BOWL_INNER_RADIUS, L.BOWL_WALL_HEIGHT)
        if name == "yellow_bowl"
        else _disc(xy, L.TABLE_TOP, L.DISH_INNER_RADIUS, L.DISH_WALL_HEIGHT)
        for name, xy in L.SORTING_RECEPTACLES.items()
    },
    start_area=L.VEGETABLE_AREA,
    start_z=L.TABLE_TOP,
    camera={**_CAMERA, "azimuth": 180.0, "lookat": np.array([1.15, 0.75, 0.3])},
    nominal=_nominal,
)

SODA = TaskDef(
    name="soda_can_disposal",
    objects={f"can_{i}": CAN for i in (1, 2, 3)},
    goals={f"can_{i}": "trash_can" for i in (1, 2, 3)},
    receptacles={"trash_can": _disc(L.BIN_CENTRE, L.FLOOR_Z, L.BIN_INNER_RADIUS, L.BIN_HEIGHT)},
    start_area=L.CAN_AREA,
    start_z=L.TABLE_TOP,
    camera={**_CAMERA, "azimuth": 215.0, "lookat": np.array([1.1, 0.95, 0.25])},
    nominal=_nominal,
)

TOOLBOX = TaskDef(
    name="toolbox_organization",
    objects={"cable": CABLE, "camera_box": CAMERA_BOX},
    goals={"cable": "toolbox", "camera_box": "toolbox"},
    receptacles={
        "toolbox": Receptacle(
            L.TOOLBOX_CENTRE, L.TABLE_TOP + L.RECEPTACLE_BASE, L.TOOLBOX_WALL_HEIGHT,
            half=L.TOOLBOX_INNER_HALF,
            outer=float(np.hypot(*L.TOOLBOX_INNER_HALF)) + L.RECEPTACLE_WALL,
            max_yaw=0.15,  # packed along the box, so the cable and the camera box both fit
        )
    },
    start_area=L.TOOLBOX_GROUND,
    start_z=L.FLOOR_Z,
    hinges=("toolbox_lid",),
    camera={**_CAMERA, "azimuth": 145.0, "lookat": np.array([1.05, 0.55, 0.25])},
    nominal=_nominal,
)

TASKS: dict[str, TaskDef] = {t.name: t for t in (SORTING, SODA, TOOLBOX)}
