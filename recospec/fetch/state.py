"""The docs/state.md state of a Fetch task, read through the generic MuJoCo adapter.

A task environment's full state (every entity's position, the lid's angle, the gripper's grasp
quality on every object, contact between every pair of entities, ``touched`` for every entity)
comes from :class:`recospec.gym.mujoco_adapter.MujocoAdapter` bound with the task's entity map
and requirements that list everything, so the Fetch backend and any compiled reward share one
definition of contact, grasp quality and ``touched``.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

from recospec.fetch.entities import ENTITY_MAPS, FINGER_BODIES
from recospec.fetch.tasks import TaskDef
from recospec.gym.mujoco_adapter import MujocoAdapter


@dataclass(frozen=True)
class FullRequirements:
    """Requirements (recospec.gym.adapter.Requirements) naming every channel of every entity."""

    pos: tuple[str, ...]
    angle: tuple[str, ...]
    grasp: tuple[tuple[str, str], ...]
    contact: tuple[tuple[str, str], ...]
    touched: tuple[str, ...]
    entities: tuple[str, ...]


def full_requirements(task: TaskDef) -> FullRequirements:
    entities = tuple(ENTITY_MAPS[task.name])
    others = tuple(e for e in entities if e != "gripper")
    return FullRequirements(
        pos=entities,
        angle=task.hinges,
        grasp=tuple(("gripper", o) for o in task.objects),
        contact=tuple(combinations(entities, 2)),
        touched=others,
        entities=entities,
    )


def task_adapter(task: TaskDef) -> MujocoAdapter:
    """An unbound MuJoCo adapter for the task: its entity map and the Fetch fingers."""
    return MujocoAdapter(ENTITY_MAPS[task.name], fingers=FINGER_BODIES, gripper="gripper")
