"""Steps per second of the three task envs next to FetchPickAndPlace-v4, in one run.

Run: ``python benchmarks/bench_fetch_envs.py [--steps 1500] [--episode 50] [--part all]``

All seven envs (the four, and the three recospec ones again with the collision filter off; all
under the same ``gym.make`` wrappers) step on the same seeded random actions, interleaved step by step, so a slow moment of a loaded machine hits each alike;
episodes end after ``--episode`` steps and the resets are timed apart (a recospec reset drives the arm and lets objects settle). Printed:
each env's median step time, steps/s and its ratio to FetchPickAndPlace-v4 (and each recospec
env's to itself with its collision filter off); then the reset cost, nominal and into each
failure (no reset cache: real resets). Absolute numbers depend on the machine; the ratios are
the result.

Then (``--part recovery``, or ``all``) the training env, ``ResidualRecoveryEnv``, before and
after the speed work (the collision filter, the reset cache, the pool of training scenes), side
by side: see ``benchmarks/recovery_env_speed.py``. ``--part raw`` runs only the first part.
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym
import gymnasium_robotics
import numpy as np
from bench_wrapper import timed_steps  # the same step-interleaved timing as the wrapper bench
from recovery_env_speed import report as recovery_report

import recospec.fetch
from recospec.fetch.failures import FAILURES

BASELINE = "FetchPickAndPlace-v4"
UNFILTERED = " (collision filter off)"


def reset_seconds(env, failure: str | None, seeds: range) -> float:
    times = []
    for seed in seeds:
        start = time.perf_counter()
        env.reset(seed=seed, options={"failure": failure} if failure else None)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--episode", type=int, default=50)
    parser.add_argument("--resets", type=int, default=5, help="seeds per reset timing")
    parser.add_argument("--part", choices=("all", "raw", "recovery"), default="all")
    parser.add_argument("--recovery-task", default="soda_can_disposal")
    parser.add_argument("--recovery-failure", default="fallen_can_on_table")
    parser.add_argument("--recovery-episodes", type=int, default=30,
                        help="episodes per variant in each phase (cold, warm)")
    parser.add_argument("--recovery-steps", type=int, default=100, help="episode length")
    parser.add_argument("--run-episodes", type=int, default=1638,
                        help="training run length for the simulated hit rate")
    args = parser.parse_args()
    if args.part != "recovery":
        raw_envs(args)
    if args.part != "raw":
        recovery_report(args.recovery_task, args.recovery_failure, args.recovery_episodes,
                        args.recovery_steps, args.run_episodes)


def raw_envs(args) -> None:
    gym.register_envs(gymnasium_robotics)
    ids = [BASELINE, *recospec.fetch.ENV_IDS.values()]
    # the same wrappers for all; no reset cache, so that the reset costs below are real resets;
    # each recospec env also without its collision filter (UNFILTERED), to show what it saves
    envs = {i: gym.make(i, max_episode_steps=args.episode,
                        **({} if i == BASELINE else {"reset_cache": None})) for i in ids}
    for i in ids[1:]:
        envs[i + UNFILTERED] = gym.make(i, max_episode_steps=args.episode, reset_cache=None,
                                        collision_filter=False)
    actions = np.random.default_rng(0).uniform(-1, 1, (args.steps, 4)).astype(np.float32)
    seconds = timed_steps(envs, actions)

    base = statistics.median(seconds[BASELINE])
    print(f"{args.steps} steps each, interleaved, random actions, episodes of {args.episode}")
    w = max(map(len, seconds))
    print(f"{'env':{w}s} {'median step':>12s} {'steps/s':>9s} {'vs ' + BASELINE:>24s} "
          f"{'vs filter off':>14s}")
    for name, s in seconds.items():
        med = statistics.median(s)
        off = seconds.get(name + UNFILTERED)
        vs_off = f"{statistics.median(off) / med:13.2f}x" if off is not None else ""
        print(f"{name:{w}s} {med * 1e3:9.2f} ms {1 / med:9.0f} {base / med:23.2f}x {vs_off:>14s}")

    print(f"\nreset cost (median of {args.resets} seeds), in baseline steps; the same with the "
          f"collision filter off:")
    for task, env_id in recospec.fetch.ENV_IDS.items():
        for failure in (None, *FAILURES[task]):
            r = reset_seconds(envs[env_id], failure, range(args.resets))
            off = reset_seconds(envs[env_id + UNFILTERED], failure, range(args.resets))
            label = failure or "nominal"
            print(f"  {env_id:34s} {label:30s} {r * 1e3:7.1f} ms = {r / base:6.1f} steps   "
                  f"filter off {off * 1e3:7.1f} ms ({off / r:.2f}x)")
    for env in envs.values():
        env.close()


if __name__ == "__main__":
    main()
