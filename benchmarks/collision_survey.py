"""Which robot contacts happen, and what switching groups of them off saves: the filter's basis.

Run: ``python benchmarks/collision_survey.py [--part contacts|timing|all] [--seeds 1]``

``contacts``: every body pair in contact, counted per substep (resets included), over each
task's nominal episode under the scripted base and, for every failure, 200 steps of the base
alone, the base with a random residual (Eq. 1 scales) and the scripted recovery; printed: the
pairs with a robot link other than the gripper and fingers, with the phases they occurred in.

``timing``: the soda scene (``fallen_can_on_table``, the base alone, 100 steps) in five
variants, episodes interleaved, resets not cached: no filter; only the robot pairs that never
touched in the survey (exact: nothing that touches changes); the body against the arm only; the
filter (that plus the base on the floor); every robot geom but the gripper and fingers off
(facts.md's variant, which also drops the arm's contacts with the table, lid and bin). Printed:
median step time and its ratio to no filter, and how far the final observation moved.
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import itertools
import statistics
import time

import gymnasium as gym
import mujoco
import numpy as np

import recospec.fetch
from recospec.fetch import collisions as C
from recospec.fetch import env as fetch_env
from recospec.fetch.base_policy import ScriptedBasePolicy
from recospec.fetch.failures import FAILURES
from recospec.fetch.recovery import ScriptedRecovery
from recospec.fetch.scenes import SCENES
from recospec.fetch.spec import task_spec
from recospec.fetch.state import task_adapter
from recospec.train.descriptors import compile_reward

NOMINAL_STEPS = {"sorting_vegetables": 600, "soda_can_disposal": 300, "toolbox_organization": 400}
TOUCHING = {("robot0:elbow_flex_link", "robot0:head_pan_link"),
            ("robot0:forearm_roll_link", "robot0:head_pan_link"),
            ("robot0:upperarm_roll_link", "robot0:head_pan_link"),
            ("robot0:upperarm_roll_link", "robot0:head_tilt_link"),
            ("robot0:shoulder_lift_link", "robot0:torso_lift_link")}


@contextlib.contextmanager
def counting_contacts(seen: collections.Counter, phase: list[str]):
    """mujoco.mj_step counts contacts after every substep while inside (resets included)."""
    step = mujoco.mj_step

    def counted(m, d, nstep=1):
        for _ in range(nstep):
            step(m, d)
            for i in range(d.ncon):
                c = d.contact[i]
                pair = sorted(m.body(m.geom_bodyid[g]).name for g in (c.geom1, c.geom2))
                seen[phase[0], tuple(pair)] += 1

    mujoco.mj_step = counted
    try:
        yield
    finally:
        mujoco.mj_step = step


def recovery(task, failure, env):
    reward = compile_reward(task_spec(task), task, failure, "M4")
    adapter = task_adapter(env.task)
    adapter.bind(env, reward.requirements)
    reward.reset(adapter.state(env))
    return ScriptedRecovery(task, failure, reward.bindings[0])


def contacts(seeds: int) -> None:
    seen: collections.Counter = collections.Counter()
    phase = ["build"]
    rng = np.random.default_rng(0)
    noise = np.array([0.25, 0.25, 0.25, 0.5])
    with counting_contacts(seen, phase):
        for task, env_id in recospec.fetch.ENV_IDS.items():
            env = gym.make(env_id, reset_cache=None, collision_filter=False).unwrapped
            for seed in range(seeds):
                phase[0] = "reset"
                obs, info = env.reset(seed=seed)
                base = ScriptedBasePolicy(task, seed=seed)
                base.reset(seed=seed, info=info)
                phase[0] = "nominal"
                for _ in range(NOMINAL_STEPS[task]):
                    obs, *_ = env.step(base.act(obs)[0])
                for failure, mode in itertools.product(FAILURES[task],
                                                       ("base", "noise", "recovery")):
                    phase[0] = "reset"
                    obs, info = env.reset(seed=seed, options={"failure": failure})
                    policy = (recovery(task, failure, env) if mode == "recovery"
                              else ScriptedBasePolicy(task, rates={}))
                    policy.reset(seed=seed, info=info)
                    phase[0] = mode
                    for _ in range(200):
                        action = np.asarray(policy.act(obs)[0], dtype=np.float64)
                        if mode == "noise":
                            action = np.clip(action + noise * rng.uniform(-1, 1, 4), -1, 1)
                        obs, *_ = env.step(action)
            env.close()
    pairs: dict = collections.defaultdict(dict)
    for (where, pair), n in seen.items():
        pairs[pair][where] = n
    untouched = set(C.UNTOUCHED)
    print(f"contacts of robot links other than the gripper and fingers (seeds 0-{seeds - 1}; "
          f"substeps in contact per phase):")
    for pair, where in sorted(pairs.items()):
        robot = [b for b in pair if b.startswith("robot0:") and b not in untouched]
        if robot:
            print(f"  {' - '.join(pair):60s} {dict(sorted(where.items()))}")


def variants() -> dict:
    def exclude(spec, pairs):
        names = {b.name for b in spec.bodies}
        for a, b in pairs:
            if a in names and b in names:
                spec.add_exclude(bodyname1=a, bodyname2=b)

    def never_touching(spec):
        exclude(spec, [(b, a) for b in C.BODY for a in C.ARM if (a, b) not in TOUCHING])
        exclude(spec, itertools.combinations(C.BODY, 2))

    def body_arm(spec):
        saved = C.EXCLUDED
        C.EXCLUDED = ()
        try:
            C.filter_robot_collisions(spec)
        finally:
            C.EXCLUDED = saved

    def all_but_gripper(spec):
        for name in C.BODY + C.ARM:
            for geom in spec.body(name).geoms:
                geom.contype = geom.conaffinity = 0

    return {"no filter": None, "never-touching pairs only": never_touching,
            "body against arm": body_arm, "the filter (+ base on floor)": C.filter_robot_collisions,
            "every robot geom but gripper": all_but_gripper}


def timing(seeds: int, task="soda_can_disposal", failure="fallen_can_on_table") -> None:
    original = SCENES[task]
    envs = {}
    for name, change in variants().items():
        def scene(change=change):
            spec = original()
            if change is not None:
                change(spec)
            return spec

        fetch_env.SCENES[task] = scene
        envs[name] = gym.make(recospec.fetch.ENV_IDS[task], reset_cache=None,
                              collision_filter=False).unwrapped
    fetch_env.SCENES[task] = original
    times = {name: [] for name in envs}
    final = {name: [] for name in envs}
    for seed in range(max(seeds, 4)):
        for name, env in envs.items():
            obs, info = env.reset(seed=seed, options={"failure": failure})
            base = ScriptedBasePolicy(task, rates={})
            base.reset(seed=seed, info=info)
            start = time.perf_counter()
            for _ in range(100):
                obs, *_ = env.step(base.act(obs)[0])
            times[name].append((time.perf_counter() - start) / 100)
            final[name].append(obs)
    ref = statistics.median(times["no filter"])
    print(f"\n{task} / {failure}, base alone, 100 steps, seeds 0-{max(seeds, 4) - 1}, "
          f"interleaved:")
    for name in envs:
        med = statistics.median(times[name])
        moved = max(np.abs(a - b).max() for a, b in zip(final[name], final["no filter"]))
        print(f"  {name:32s} {med * 1e3:7.3f} ms/step {ref / med:6.2f}x   final obs moved "
              f"{moved:.1e}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--part", choices=("all", "contacts", "timing"), default="all")
    parser.add_argument("--seeds", type=int, default=1)
    args = parser.parse_args()
    if args.part != "timing":
        contacts(args.seeds)
    if args.part != "contacts":
        timing(args.seeds)


if __name__ == "__main__":
    main()
