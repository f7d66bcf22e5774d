"""A reset plan: where every object, hinge and the gripper should be, and how to get there.

Nominal resets and failure initializers only *describe* a state (a :class:`Plan`); executing
it is one routine, so every reset follows the same order: park the objects, drive the gripper
to its pose along a safe path, place the objects, close the fingers on a held object, and let
everything settle with the gripper still.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from recospec.fetch.entities import FINGER_BODIES
from recospec.fetch.objects import ObjectKind
from recospec.fetch.placement import Pose
from recospec.fetch.sim import CLOSED, INTEGRATION, OPEN, FetchDriver
from recospec.gym.contact_table import ContactTable, geoms_of_bodies

SETTLE_STEPS = 12  # env steps (0.48 s) with the gripper still
MAX_SETTLED_SPEED = 0.05  # m/s: the fastest a free body may move once settled


@dataclass
class Plan:
    """A scene state to reset into. ``held`` names the object put between closed fingers."""

    poses: dict[str, Pose] = field(default_factory=dict)
    hinges: dict[str, float] = field(default_factory=dict)
    grip: np.ndarray | None = None
    fingers: float = OPEN
    held: str | None = None
    held_quat: np.ndarray | None = None
    #: How far below the grip site the held object's origin sits (keeps it off the palm).
    held_drop: float = 0.0
    info: dict = field(default_factory=dict)


class SettleError(RuntimeError):
    """A planned state did not come to rest (an initializer put objects in collision)."""


def execute(driver: FetchDriver, plan: Plan, objects: dict[str, ObjectKind],
            settle_steps: int = SETTLE_STEPS) -> np.ndarray | None:
    """Bring the simulation (already at the home state) into ``plan``'s state, settled.

    Returns the integration state one substep before the end (see :meth:`FetchDriver.hold`):
    what a reset cache keeps to replay the settled state bit for bit; ``None`` when
    ``settle_steps`` is 0 (no hold to take it from).
    """
    model, data = driver.model, driver.data
    if plan.grip is not None:
        driver.travel(plan.grip, OPEN)
    for joint, angle in plan.hinges.items():
        driver.set_hinge(joint, angle)
    for name, pose in plan.poses.items():
        driver.set_free_pose(f"{name}:joint", pose.pos, pose.quat)
    hold_at = driver.grip_pos
    mujoco.mj_forward(model, data)
    if plan.held is not None:
        quat = plan.held_quat if plan.held_quat is not None else np.array([1.0, 0, 0, 0])
        _close_on(driver, plan.held, hold_at - [0, 0, plan.held_drop], quat)
    fingers = CLOSED if plan.held is not None else plan.fingers
    snapshot = np.empty(mujoco.mj_stateSize(model, INTEGRATION)) if settle_steps > 0 else None
    driver.hold(hold_at, fingers, settle_steps, snapshot=snapshot)
    speed = max_free_speed(model, data, objects)
    if not np.isfinite(data.qpos).all() or speed > MAX_SETTLED_SPEED:
        raise SettleError(f"objects still moving at {speed:.3f} m/s after {settle_steps} steps")
    return snapshot


def _close_on(driver: FetchDriver, name: str, pos, quat, max_substeps: int = 200) -> None:
    """Close the fingers on object ``name`` while pinning it at (pos, quat).

    Fetch's fingers take ~0.1 s to close, in which a released object falls out of reach, and
    they arrive fast enough to knock a pinched object askew; so the object is held
    kinematically until both fingers touch it and have stopped moving.
    """
    model, data = driver.model, driver.data
    table = ContactTable(model.ngeom)
    table.add_group(name, geoms_of_bodies(model, [model.body(name).id]))
    for finger in FINGER_BODIES:
        table.add_group(finger, geoms_of_bodies(model, [model.body(finger).id]))
        table.add_pair(finger, name)
    data.ctrl[driver.finger_ctrl] = 0.0
    for _ in range(max_substeps):
        driver.set_free_pose(f"{name}:joint", pos, quat)
        mujoco.mj_step(model, data)
        touching = all(table.touching(data))
        if touching and np.abs(data.qvel[driver.finger_dof]).max() < 1e-3:
            return
    raise SettleError(f"the fingers did not close on {name}")


def max_free_speed(model: mujoco.MjModel, data: mujoco.MjData, objects) -> float:
    """The largest linear speed among the task's free bodies."""
    speeds = [
        np.linalg.norm(data.qvel[model.joint(f"{n}:joint").dofadr[0]:][:3]) for n in objects
    ]
    return float(max(speeds, default=0.0))
