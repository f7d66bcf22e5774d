"""Driving the Fetch gripper exactly as gymnasium-robotics' Fetch environments do.

The action is ``[dx, dy, dz, gripper]`` in [-1, 1]: the mocap body that the gripper is welded
to moves to the gripper's current position plus ``0.05 * [dx, dy, dz]`` with the fixed
downward-pointing orientation, each finger's position servo targets its current opening plus
``gripper`` (clipped by the servo to [0, 0.2], so > ~+0.05 opens fully and < 0 closes), and the
simulation advances 20 substeps of 2 ms. This module also holds the small helpers resets use:
placing free bodies, holding the gripper still while objects settle, and moving the gripper
along a safe path to a failure's pose.
"""

from __future__ import annotations

import mujoco
import numpy as np

from recospec.fetch import layout as L

N_SUBSTEPS = 20
MAX_STEP = 0.05  # metres per unit action, per step (Fetch's pos_ctrl scale)
GRIPPER_QUAT = np.array([1.0, 0.0, 1.0, 0.0]) / np.sqrt(2.0)
FINGER_JOINTS = ("robot0:l_gripper_finger_joint", "robot0:r_gripper_finger_joint")
#: Initial joint values of FetchPickAndPlace (the base slides place the robot by the table).
INITIAL_QPOS = {"robot0:slide0": 0.405, "robot0:slide1": 0.48, "robot0:slide2": 0.0}
OPEN, CLOSED = 1.0, -1.0
#: The whole state MuJoCo integrates from (what a saved reset restores).
INTEGRATION = mujoco.mjtState.mjSTATE_INTEGRATION


class FetchDriver:
    """Resolved ids and the Fetch control law for one compiled model and its data."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData):
        self.model, self.data = model, data
        self.gripper_body = model.body("robot0:gripper_link").id
        self.grip_site = model.site("robot0:grip").id
        self.mocap = int(model.body("robot0:mocap").mocapid[0])
        self.finger_qpos = np.array([model.joint(n).qposadr[0] for n in FINGER_JOINTS])
        self.finger_dof = np.array([model.joint(n).dofadr[0] for n in FINGER_JOINTS])
        self.finger_ctrl = np.array([model.actuator(n).id for n in FINGER_JOINTS])

    # -- the Fetch action ------------------------------------------------------------------
    def apply(self, action: np.ndarray) -> None:
        """Set mocap and finger servo targets for one Fetch action (no stepping)."""
        d = self.data
        d.mocap_pos[self.mocap] = d.xpos[self.gripper_body] + MAX_STEP * action[:3]
        d.mocap_quat[self.mocap] = GRIPPER_QUAT
        d.ctrl[self.finger_ctrl] = d.qpos[self.finger_qpos] + action[3]

    def step(self, action: np.ndarray) -> None:
        self.apply(np.clip(np.asarray(action, dtype=float), -1.0, 1.0))
        mujoco.mj_step(self.model, self.data, nstep=N_SUBSTEPS)

    # -- poses ------------------------------------------------------------------------------
    @property
    def grip_pos(self) -> np.ndarray:
        return self.data.site_xpos[self.grip_site].copy()

    def grip_offset(self) -> np.ndarray:
        """Grip site minus gripper body origin, in world coordinates, for the fixed orientation."""
        mat = np.zeros(9)
        mujoco.mju_quat2Mat(mat, GRIPPER_QUAT)
        return mat.reshape(3, 3) @ self.model.site_pos[self.grip_site]

    def hold(self, grip_target, fingers: float, steps: int,
             snapshot: np.ndarray | None = None) -> None:
        """Keep the mocap still at ``grip_target`` while the fingers get ``fingers`` each step.

        ``snapshot`` (an array of ``mj_stateSize(model, mjSTATE_INTEGRATION)``) receives the
        integration state before the very last substep: setting it and taking that one substep
        reproduces the data exactly as this call leaves it, derived quantities included (they lag
        the state by one substep after ``mj_step``, which a restored state alone would not).
        """
        self.data.mocap_pos[self.mocap] = np.asarray(grip_target) - self.grip_offset()
        self.data.mocap_quat[self.mocap] = GRIPPER_QUAT
        for i in range(steps):
            self.data.ctrl[self.finger_ctrl] = self.data.qpos[self.finger_qpos] + fingers
            if snapshot is not None and i == steps - 1:
                mujoco.mj_step(self.model, self.data, nstep=N_SUBSTEPS - 1)
                mujoco.mj_getState(self.model, self.data, snapshot, INTEGRATION)
                mujoco.mj_step(self.model, self.data)
            else:
                mujoco.mj_step(self.model, self.data, nstep=N_SUBSTEPS)

    def move_to(self, target, fingers: float, gain: float = 10.0, max_steps: int = 80,
                tol: float = 0.004) -> bool:
        """Proportional Fetch actions towards ``target``; True when within ``tol`` metres."""
        target = np.asarray(target, dtype=float)
        for _ in range(max_steps):
            error = target - self.grip_pos
            if np.linalg.norm(error) < tol:
                return True
            self.step(np.r_[np.clip(gain * error, -1.0, 1.0), fingers])
        return bool(np.linalg.norm(target - self.grip_pos) < tol)

    def travel(self, target, fingers: float) -> bool:
        """Up to transit height, across, then down to ``target`` (keeps clear of rims and lids)."""
        target = np.asarray(target, dtype=float)
        here = self.grip_pos
        high = max(L.TRANSIT_Z, target[2])
        if np.linalg.norm(here[:2] - target[:2]) > 0.03:
            self.move_to([here[0], here[1], high], fingers, tol=0.02)
            self.move_to([target[0], target[1], high], fingers, tol=0.02)
        return self.move_to(target, fingers, tol=0.008)

    # -- free bodies ------------------------------------------------------------------------
    def set_free_pose(self, joint: str, pos, quat) -> None:
        j = self.model.joint(joint)
        a, v = j.qposadr[0], j.dofadr[0]
        self.data.qpos[a:a + 3] = pos
        self.data.qpos[a + 3:a + 7] = np.asarray(quat) / np.linalg.norm(quat)
        self.data.qvel[v:v + 6] = 0.0

    def set_hinge(self, joint: str, angle: float) -> None:
        j = self.model.joint(joint)
        self.data.qpos[j.qposadr[0]] = angle
        self.data.qvel[j.dofadr[0]] = 0.0


def reset_to_home(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """Fetch's ``_env_setup``: base slides, mocap weld reset, gripper driven to ``HOME_GRIP``."""
    mujoco.mj_resetData(model, data)
    for name, value in INITIAL_QPOS.items():
        data.qpos[model.joint(name).qposadr[0]] = value
    for i in range(model.neq):
        if model.eq_type[i] == mujoco.mjtEq.mjEQ_WELD:
            model.eq_data[i, :7] = [0, 0, 0, 0, 0, 0, 1]
    mujoco.mj_forward(model, data)
    driver = FetchDriver(model, data)
    driver.hold(L.HOME_GRIP, OPEN, steps=10)
    driver.move_to(L.HOME_GRIP, OPEN, tol=0.002)
    driver.hold(L.HOME_GRIP, OPEN, steps=5)
