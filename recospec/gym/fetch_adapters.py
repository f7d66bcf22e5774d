"""Ready-made adapters for gymnasium-robotics' Fetch tasks (FetchPickAndPlace-v4, FetchPush-v4).

They bind the entities of ``specs/fetch_pick_and_place.reco`` and ``specs/fetch_push.reco``:
``gripper`` (the grip site between the fingers), ``block`` (``object0``), ``goal`` (the env's
desired goal) and ``table`` (``table0``). The goal is not read from the ``target0`` site: the
env moves that site only when it renders, so the live goal is ``env.unwrapped.goal`` (or the
observation's ``desired_goal``).

The observation layout of ``obs["observation"]`` (gymnasium_robotics/envs/fetch/fetch_env.py,
``_get_obs``) is grip_pos(0:3), object_pos(3:6), object_rel_pos(6:9), gripper_state(9:11),
object_rot(11:14), object_velp(14:17), object_velr(17:20), grip_velp(20:23), gripper_vel(23:25).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from recospec.engine.torch_backend import TORCH, is_tensor
from recospec.gym.dict_adapter import DictObsAdapter
from recospec.gym.mujoco_adapter import MujocoAdapter

FETCH_FINGERS = ("robot0:l_gripper_finger_link", "robot0:r_gripper_finger_link")
GRIP_POS, OBJECT_POS, OBJECT_REL_POS, GRIPPER_STATE = (0, 3), (3, 6), (6, 9), (9, 11)

# Observation-only grasp test, measured on FetchPickAndPlace-v4 under mujoco 3.11: each finger
# joint reads 0.05 open, ~0.024 closed on the 5 cm block, ~0 closed on nothing.
_FINGER_ON_BLOCK = (0.01, 0.04)
_CENTRED = 0.03  # metres between the grip site and the block centre while held


def fetch_goal(fetch_env: Any) -> np.ndarray:
    """The live goal of an (unwrapped) Fetch env: ``target0`` moves only when the env renders."""
    return fetch_env.goal


def fetch_mujoco_adapter() -> MujocoAdapter:
    """A MuJoCo adapter for the Fetch specs: grasp quality from the two finger links' contacts."""
    return MujocoAdapter(
        {
            "gripper": ("site", "robot0:grip"),
            "block": ("body", "object0"),
            "goal": fetch_goal,
            "table": ("body", "table0"),
        },
        fingers=FETCH_FINGERS,
        gripper="gripper",
    )


def fetch_grasp_from_obs(obs: Mapping[str, Any]) -> float | np.ndarray:
    """Grasp quality from observations alone: 1 when both fingers are closed on something the
    block's width and the block sits between them, else 0. A stand-in where contacts are not
    observable; prefer :func:`fetch_mujoco_adapter` (finger contacts) when the sim is at hand.
    """
    o = obs["observation"]
    lo, hi = _FINGER_ON_BLOCK
    if getattr(o, "ndim", None) == 1:  # one observation (a single env's step): plain floats
        left, right = o[slice(*GRIPPER_STATE)].tolist()
        x, y, z = o[slice(*OBJECT_REL_POS)].tolist()
        held = lo < left < hi and lo < right < hi and math.sqrt(x * x + y * y + z * z) < _CENTRED
        return 1.0 if held else 0.0
    tensor = is_tensor(o)
    o = TORCH.to_float(o) if tensor else np.asarray(o, dtype=np.float64)
    fingers = o[..., slice(*GRIPPER_STATE)]
    closed_on_block = ((fingers > lo) & (fingers < hi)).all(-1)
    rel = o[..., slice(*OBJECT_REL_POS)]
    x, y, z = rel[..., 0], rel[..., 1], rel[..., 2]
    squared = x * x + y * y + z * z  # summed as the single path sums
    centred = (squared.sqrt() if tensor else np.sqrt(squared)) < _CENTRED
    held = closed_on_block & centred
    return TORCH.to_float(held) if tensor else held.astype(np.float64)


def fetch_obs_adapter() -> DictObsAdapter:
    """An observation adapter for the Fetch specs (works over vector envs of any kind)."""
    return DictObsAdapter(
        pos={
            "gripper": ("observation", GRIP_POS),
            "block": ("observation", OBJECT_POS),
            "goal": ("desired_goal", (0, 3)),
        },
        grasp={("gripper", "block"): fetch_grasp_from_obs},
    )
