"""Outcomes with and without the robot collision filter, beside the simulator's own chaos.

Run: ``python benchmarks/check_collision_filter.py [--seeds 10] [--steps 150] [--task T ...]``

For every failure of the three tasks and each seed, the same rollout runs in three envs: the
collision filter off (the physics before the filter), on (the default), and off with every
object moved by 5 micrometres along x right after the reset (the filter moves the settled reset
state by 2e-6 to 4e-3 m, median about 3e-5): the third says how often two runs of the same
physics end differently after starts that differ by that little, which is the yardstick for
the filter's own differences. Two controllers: the scripted base alone (``rates={}``) and the
hand-written recovery. Printed per failure and overall: rollouts whose outcome (success, Q-score
at the end) differs from the unfiltered run, the largest distance of any object from where it
is in the unfiltered run (at the reset and at the end), and the grip site's. Resets are not
cached here. See docs/fetch.md, "Speed".
"""

from __future__ import annotations

import argparse
import collections

import gymnasium as gym
import mujoco
import numpy as np

import recospec.fetch
from recospec.fetch.base_policy import ScriptedBasePolicy
from recospec.fetch.failures import FAILURES
from recospec.fetch.recovery import ScriptedRecovery
from recospec.fetch.spec import task_spec
from recospec.fetch.state import task_adapter
from recospec.train.descriptors import compile_reward

VARIANTS = ("off", "on", "nudged")


def positions(env) -> np.ndarray:
    d, u = env.data, env
    return np.array([d.qpos[a:a + 3] for a in u._object_qpos] + [d.site_xpos[u.driver.grip_site]])


def controller(kind: str, task: str, failure: str, env):
    if kind == "base":
        return ScriptedBasePolicy(task, rates={})
    reward = compile_reward(task_spec(task), task, failure, "M4")
    adapter = task_adapter(env.task)
    adapter.bind(env, reward.requirements)
    reward.reset(adapter.state(env))
    return ScriptedRecovery(task, failure, reward.bindings[0])


def rollout(env, task, failure, seed, kind, steps, nudge: float):
    obs, info = env.reset(seed=seed, options={"failure": failure})
    if nudge:
        for a in env._object_qpos:
            env.data.qpos[a] += nudge
        mujoco.mj_forward(env.model, env.data)
        obs = env._get_obs()
    start = positions(env)
    policy = controller(kind, task, failure, env)
    policy.reset(seed=seed, info=info)
    for _ in range(steps):
        obs, _, _, _, step_info = env.step(np.asarray(policy.act(obs)[0], dtype=np.float64))
    return info, start, positions(env), (step_info["success"], round(step_info["qscore"], 9))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--steps", type=int, default=150)
    parser.add_argument("--task", action="append", choices=sorted(recospec.fetch.ENV_IDS),
                        help="only these tasks (default: all three)")
    args = parser.parse_args()
    nudge = 5e-6
    totals = collections.Counter()
    print(f"{'':39s} {'outcome differs':^17s}  {'largest drift (m)':^30s}")
    print(f"{'failure':30s} {'ctrl':8s} {'filter':>8s} {'nudge':>8s}  {'filter, reset':>14s} "
          f"{'filter, end':>11s} {'nudge, end':>11s}")
    for task, env_id in recospec.fetch.ENV_IDS.items():
        if args.task and task not in args.task:
            continue
        envs = {v: gym.make(env_id, max_episode_steps=args.steps + 1, reset_cache=None,
                            collision_filter=(v == "on")).unwrapped for v in VARIANTS}
        for failure in FAILURES[task]:
            for kind in ("base", "recovery"):
                differs = collections.Counter()
                drift = collections.defaultdict(float)
                for seed in range(args.seeds):
                    runs = {v: rollout(envs[v], task, failure, seed, kind, args.steps,
                                       nudge if v == "nudged" else 0.0) for v in VARIANTS}
                    ref = runs["off"]
                    for v in ("on", "nudged"):
                        info, start, end, outcome = runs[v]
                        differs[v] += outcome != ref[3] or info != ref[0]
                        drift[v, "start"] = max(drift[v, "start"], np.abs(start - ref[1]).max())
                        drift[v, "end"] = max(drift[v, "end"], np.abs(end - ref[2]).max())
                totals["rollouts"] += args.seeds
                totals["filter"] += differs["on"]
                totals["nudge"] += differs["nudged"]
                print(f"{failure:30s} {kind:8s} {differs['on']:5d}/{args.seeds:<2d} "
                      f"{differs['nudged']:5d}/{args.seeds:<2d}  {drift['on', 'start']:14.1e} "
                      f"{drift['on', 'end']:11.1e} {drift['nudged', 'end']:11.1e}")
        for env in envs.values():
            env.close()
    print(f"\noutcome differs from the unfiltered run: filter {totals['filter']}, "
          f"nudge {totals['nudge']}, of {totals['rollouts']} rollouts each "
          f"(drift: the largest distance of an object or the grip site from the unfiltered run)")


if __name__ == "__main__":
    main()
