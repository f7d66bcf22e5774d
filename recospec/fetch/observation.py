"""The layout of a task environment's flat observation, and a named view of one observation.

The layout depends only on the task (its objects and hinges), so the environment, the scripted
base policies and the recoveries share it without a simulator: ``obs_layout(TASKS[name])`` is
what ``env.unwrapped.obs_slices`` holds (docs/fetch.md, "Observation").
"""

from __future__ import annotations

import numpy as np

from recospec.fetch.tasks import TaskDef


def obs_layout(task: TaskDef) -> dict[str, slice]:
    """Part name -> slice of the flat observation vector, in the order the env writes them."""
    parts = [("grip_pos", 3), ("grip_vel", 3), ("fingers", 2), ("fingers_vel", 2)]
    for name in task.objects:
        parts += [(f"{name}:pos", 3), (f"{name}:quat", 4), (f"{name}:vel", 3),
                  (f"{name}:angvel", 3)]
    for hinge in task.hinges:
        parts += [(f"{hinge}:angle", 1), (f"{hinge}:angvel", 1)]
    slices, start = {}, 0
    for name, size in parts:
        slices[name] = slice(start, start + size)
        start += size
    return slices


class ObsView:
    """Named reads of one observation (copies, so callers may keep them)."""

    def __init__(self, layout: dict[str, slice], obs: np.ndarray):
        self._layout, self._obs = layout, np.asarray(obs, dtype=np.float64)

    @property
    def grip(self) -> np.ndarray:
        return self._obs[self._layout["grip_pos"]].copy()

    @property
    def grip_vel(self) -> np.ndarray:
        return self._obs[self._layout["grip_vel"]].copy()

    @property
    def fingers(self) -> np.ndarray:
        return self._obs[self._layout["fingers"]].copy()

    def pos(self, name: str) -> np.ndarray:
        return self._obs[self._layout[f"{name}:pos"]].copy()

    def vel(self, name: str) -> np.ndarray:
        return self._obs[self._layout[f"{name}:vel"]].copy()

    def quat(self, name: str) -> np.ndarray:
        return self._obs[self._layout[f"{name}:quat"]].copy()

    def angle(self, hinge: str) -> float:
        return float(self._obs[self._layout[f"{hinge}:angle"]][0])

    def axis_up(self, name: str) -> float:
        """z component of the object's own z axis: 1 upright, 0 lying on its side."""
        _, x, y, _ = self.quat(name)
        return float(1.0 - 2.0 * (x * x + y * y))
