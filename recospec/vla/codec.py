"""From a policy server's action space to Fetch's ``[dx, dy, dz, gripper]``, declared, not guessed.

The Fetch envs take ``Box(-1, 1, (4,))``: the mocap moves by ``0.05 * [dx, dy, dz]`` metres in the
world frame (x away from the robot, y to its left, z up) and the finger servos target their
current opening plus ``gripper`` (positive opens, negative closes; docs/fetch.md). A VLA trained
elsewhere has its own action space: LIBERO's pi0.5 answers 7 values (end-effector position and
rotation deltas, gripper -1 open / +1 close), DROID's answers joint velocities and a gripper
position. Nothing in the openpi protocol says which, so each server's file declares it
(:class:`ActionCodec`, the ``[action]`` table of docs/vla.md):

- ``space``: only ``"eef_delta"`` (end-effector position deltas) can drive Fetch. Joint-space
  and absolute-pose policies are refused by name: mapping DROID's seven joint velocities onto
  Fetch's arm would drive it wrongly, not approximately.
- ``dims``: how many values per step the server sends; a reply of another width is an error.
- ``position`` / ``position_scale``: which three values are (x, y, z) and the factor to Fetch's
  units (a server in metres per step wants 20: Fetch moves 0.05 m per unit). A negative factor
  flips an axis whose frame points the other way.
- ``gripper`` / ``gripper_scale`` / ``gripper_offset``: ``(value - offset) * scale``. LIBERO's
  -1 open / +1 close wants scale -0.2: the scripted base's own +-0.2 (a residual's gripper
  scale of 0.5 keeps its authority over it, recospec/train/residual.py).
- every other value (rotations: Fetch's 4-D action cannot turn the wrist) is ignored.

Every decoded value is clipped to [-1, 1]; a non-finite value in a reply is an error, never
clipped into a number.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from recospec.vla.errors import VLAConfigError, VLAProtocolError

FETCH_DIMS = 4
MAX_DIMS = 64
SPACES = ("eef_delta",)
#: action spaces a server file may name that recospec refuses, and why
REFUSED = {
    "joint_velocity": "joint velocities (DROID's pi0.5 / pi0-FAST answer these)",
    "joint_position": "joint positions",
    "joint_delta": "joint position deltas",
    "eef_pose": "absolute end-effector poses",
}
MAX_SCALE = 1e4


def _finite(name: str, value, limit: float = MAX_SCALE) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise VLAConfigError(f"expected a number for [action] {name}, found {value!r}")
    v = float(value)
    if not math.isfinite(v) or abs(v) > limit:
        raise VLAConfigError(f"expected a finite [action] {name} within +-{limit:g}, found {value!r}")
    return v


@dataclass(frozen=True)
class ActionCodec:
    """The server's actions (``dims`` values a step) to Fetch's (see the module docstring).

    >>> ActionCodec().decode(np.array([[0.5, 0.0, -2.0, 0.2]])).tolist()
    [[0.5, 0.0, -1.0, 0.2]]
    """

    space: str = "eef_delta"
    dims: int = FETCH_DIMS
    position: tuple[int, int, int] = (0, 1, 2)
    position_scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    gripper: int = 3
    gripper_scale: float = 1.0
    gripper_offset: float = 0.0

    def __post_init__(self):
        if self.space in REFUSED:
            raise VLAConfigError(
                f"expected an end-effector-delta policy ([action] space = \"eef_delta\"), found "
                f"space {self.space!r}: recospec drives Fetch by gripper position deltas and a "
                f"gripper command, and a policy that answers {REFUSED[self.space]} would be "
                "driven wrongly, so it is refused; serve an end-effector-delta checkpoint")
        if self.space not in SPACES:
            raise VLAConfigError(f"expected [action] space among {list(SPACES)}, found "
                                 f"{self.space!r}")
        if type(self.dims) is not int or not 1 <= self.dims <= MAX_DIMS:
            raise VLAConfigError(f"expected [action] dims an integer in 1..{MAX_DIMS}, found "
                                 f"{self.dims!r}")
        indices = [*self.position, self.gripper]
        if (len(self.position) != 3 or not all(type(i) is int for i in indices)
                or not all(0 <= i < self.dims for i in indices) or len(set(indices)) != 4):
            raise VLAConfigError(f"expected [action] position (three) and gripper (one) distinct "
                                 f"indices below dims = {self.dims}, found position "
                                 f"{list(self.position)!r} and gripper {self.gripper!r}")
        if len(self.position_scale) != 3:
            raise VLAConfigError(f"expected three [action] position_scale values, found "
                                 f"{list(self.position_scale)!r}")
        object.__setattr__(self, "position_scale",
                           tuple(_finite("position_scale", s) for s in self.position_scale))
        object.__setattr__(self, "gripper_scale", _finite("gripper_scale", self.gripper_scale))
        object.__setattr__(self, "gripper_offset", _finite("gripper_offset", self.gripper_offset))

    def decode(self, chunk) -> np.ndarray:
        """A ``(steps, dims)`` chunk from the server -> ``(steps, 4)`` Fetch actions in [-1, 1]."""
        a = np.asarray(chunk)
        if a.dtype.kind not in "biuf":
            raise VLAProtocolError(f"expected numeric actions, found dtype {a.dtype}")
        if a.ndim != 2 or a.shape[1] != self.dims or a.shape[0] < 1:
            raise VLAProtocolError(f"expected an action chunk of shape (steps, {self.dims}), "
                                   f"found shape {a.shape}")
        a = a.astype(np.float64)
        if not np.isfinite(a).all():
            raise VLAProtocolError("expected finite actions, found NaN or infinity in the chunk")
        with np.errstate(over="ignore"):  # overflow to inf is clipped to +-1 below
            xyz = a[:, list(self.position)] * np.asarray(self.position_scale)
            grip = (a[:, self.gripper] - self.gripper_offset) * self.gripper_scale
        out = np.concatenate([xyz, grip[:, None]], axis=1)
        # a finite value times a finite scale can still overflow to inf: the clip makes it +-1
        return np.clip(np.nan_to_num(out, nan=0.0, posinf=1.0, neginf=-1.0), -1.0, 1.0)

    def to_json(self) -> dict:
        return {"space": self.space, "dims": self.dims, "position": list(self.position),
                "position_scale": list(self.position_scale), "gripper": self.gripper,
                "gripper_scale": self.gripper_scale, "gripper_offset": self.gripper_offset}
