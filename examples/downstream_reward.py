"""A compiled .reco reward in plain downstream RL code: five lines, then an ordinary loop.

    python examples/downstream_reward.py [--steps 100]

The five lines (marked below) load the spec, compile a VLM's recovery descriptor and wrap an
env the user already has. The loop after them is any RL code: the reward it sees is the
compiled one, and ``info`` explains it term by term. The second half shows the same reward
without the wrapper, on states an adapter reads, for code that owns its own env loop (a
replay buffer relabeler, an offline evaluator).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import gymnasium_robotics
import numpy as np

import recospec
from recospec.gym import RecoRewardWrapper, fetch_mujoco_adapter

SPEC = Path(__file__).resolve().parents[1] / "specs" / "fetch_pick_and_place.reco"
DESCRIPTOR = """{"task": "fetch_pick_and_place", "failure": "block dropped", "stage": "grasp",
  "entities": ["gripper", "block", "goal"], "confidence": 0.86, "reward_mask": [1, 1, 1]}"""


def reach_policy(obs) -> np.ndarray:
    """A stand-in policy: move the open gripper towards the block (the dist term rewards it)."""
    grip, block = obs["observation"][0:3], obs["observation"][3:6]
    return np.append(np.clip(10 * (block - grip), -1, 1), 1.0).astype(np.float32)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100)
    args = parser.parse_args()

    # ---- the five lines ----------------------------------------------------------------
    gym.register_envs(gymnasium_robotics)
    spec = recospec.load_spec(SPEC)
    reward = recospec.compile_descriptor(spec, DESCRIPTOR)
    env = RecoRewardWrapper(gym.make("FetchPickAndPlace-v4"), reward, fetch_mujoco_adapter())
    obs, info = env.reset(seed=0)  # the reset state is the trigger: normalizers measured here
    # ------------------------------------------------------------------------------------

    total = 0.0
    for _ in range(args.steps):
        action = reach_policy(obs)  # your policy here
        obs, r, terminated, truncated, info = env.step(action)
        total += r
        if terminated or truncated:
            env.reset()  # a new episode: a new trigger
    print(f"return over {args.steps} steps of a reaching policy: {total:.3f}")
    print("last step, term by term:")
    for key, value in info.items():
        if key.startswith("reco/"):
            shown = value if isinstance(value, str) else f"{float(value): .5f}"
            print(f"  {key:32} {shown}")

    # ---- the same reward without a wrapper ----------------------------------------------
    plain = gym.make("FetchPickAndPlace-v4")
    adapter = fetch_mujoco_adapter()
    adapter.bind(plain, reward.requirements)  # names -> MuJoCo ids, once
    plain.reset(seed=0)
    state = adapter.state(plain)
    reward.reset(state)
    action = np.zeros(4, dtype=np.float32)
    plain.step(action)
    out = reward(state, action, adapter.state(plain))
    print(f"one step by hand: total {out.total:.5f}, place gate {out.terms['place'].gate}")


if __name__ == "__main__":
    main()
