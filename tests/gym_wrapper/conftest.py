"""Shared pieces of the gym tests: a stand-in for ``CompiledReward.requirements`` and a tiny
MuJoCo scene (a two-finger hand, a cube, a plate, a hinged lid) that builds in milliseconds."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pytest

mujoco = pytest.importorskip("mujoco")


@dataclass(frozen=True)
class Requirements:
    """The attribute shape of ``CompiledReward.requirements``; drives adapters in tests."""

    pos: tuple[str, ...] = ()
    angle: tuple[str, ...] = ()
    grasp: tuple[tuple[str, str], ...] = ()
    contact: tuple[tuple[str, str], ...] = ()
    touched: tuple[str, ...] = ()

    @property
    def entities(self) -> tuple[str, ...]:
        names = [*self.pos, *self.angle, *self.touched]
        names += [e for pair in (*self.grasp, *self.contact) for e in pair]
        return tuple(dict.fromkeys(names))


SCENE = """
<mujoco>
  <worldbody>
    <geom name="floor" type="plane" size="1 1 0.1"/>
    <body name="hand" pos="0 0 0.5">
      <joint name="hand_z" type="slide" axis="0 0 1"/>
      <geom name="palm" type="box" size="0.05 0.05 0.01" pos="0 0 0.1"/>
      <site name="grip" pos="0 0 0"/>
      <body name="left_finger" pos="0 0.03 0">
        <joint name="left_j" type="slide" axis="0 1 0"/>
        <geom name="left_pad" type="box" size="0.01 0.006 0.02"/>
      </body>
      <body name="right_finger" pos="0 -0.03 0">
        <joint name="right_j" type="slide" axis="0 -1 0"/>
        <geom name="right_pad" type="box" size="0.01 0.006 0.02"/>
      </body>
    </body>
    <body name="cube" pos="0 0 0.5">
      <freejoint name="cube_free"/>
      <geom name="cube_geom" type="box" size="0.025 0.025 0.025"/>
    </body>
    <body name="plate" pos="1 0 0.5">
      <freejoint name="plate_free"/>
      <geom name="plate_geom" type="box" size="0.05 0.1 0.005"/>
    </body>
    <body name="toolbox" pos="-0.5 0 0.1">
      <geom name="toolbox_geom" type="box" size="0.1 0.1 0.1"/>
      <body name="lid" pos="0 0 0.1">
        <joint name="lid_hinge" type="hinge" axis="0 1 0"/>
        <geom name="lid_geom" type="box" size="0.1 0.1 0.005" pos="0 0 0.01"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""

class Scene:
    """The tiny scene, forwarded: the pads squeeze the cube from both sides (y = +-0.025)."""

    fingers = ("left_finger", "right_finger")

    def __init__(self):
        self.model = mujoco.MjModel.from_xml_string(SCENE)
        self.data = mujoco.MjData(self.model)
        mujoco.mj_forward(self.model, self.data)

    def _adr(self, joint: str) -> int:
        return int(self.model.jnt_qposadr[mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, joint)])

    def move_free(self, joint: str, xyz) -> None:
        """Put the body of free joint ``joint`` at ``xyz`` and recompute contacts."""
        adr = self._adr(joint)
        self.data.qpos[adr:adr + 3] = xyz
        mujoco.mj_forward(self.model, self.data)

    def set_joint(self, joint: str, value: float) -> None:
        self.data.qpos[self._adr(joint)] = value
        mujoco.mj_forward(self.model, self.data)


@pytest.fixture
def scene() -> Scene:
    return Scene()


@pytest.fixture(scope="session")
def req():
    """The Requirements stand-in class (tests build the requirements they need)."""
    return Requirements


# ---- compiled Fetch rewards -------------------------------------------------------------------

SPECS = Path(__file__).resolve().parents[2] / "specs"
DESCRIPTORS = {
    "FetchPickAndPlace-v4": (
        "fetch_pick_and_place.reco",
        {"task": "fetch_pick_and_place", "failure": "dropped block", "stage": "grasp",
         "entities": ["gripper", "block", "goal"], "confidence": 0.9, "reward_mask": [1, 1, 1]},
    ),
    "FetchPush-v4": (
        "fetch_push.reco",
        {"task": "fetch_push", "failure": "lost contact", "stage": "push",
         "entities": ["gripper", "block", "goal"], "confidence": 0.9, "reward_mask": [1, 1]},
    ),
}


@pytest.fixture(scope="session")
def fetch_descriptor():
    """``fetch_descriptor(env_id)``: (spec path, descriptor dict) used for that Fetch env."""
    return lambda env_id: (SPECS / DESCRIPTORS[env_id][0], DESCRIPTORS[env_id][1])


@pytest.fixture(scope="session")
def compile_fetch():
    """``compile_fetch(env_id)``: a fresh CompiledReward for that Fetch env's spec."""
    from recospec.lang.loader import load_spec
    from recospec.reward.settle import compile_descriptor

    specs = {env_id: load_spec(SPECS / name) for env_id, (name, _) in DESCRIPTORS.items()}

    def build(env_id: str):
        return compile_descriptor(specs[env_id], DESCRIPTORS[env_id][1])

    return build


@pytest.fixture(scope="session")
def fetch_make():
    """``fetch_make(env_id, **kwargs)``: gym.make with gymnasium-robotics registered."""
    gym = pytest.importorskip("gymnasium")
    robotics = pytest.importorskip("gymnasium_robotics")
    gym.register_envs(robotics)
    return gym.make
