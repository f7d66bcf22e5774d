"""What the compiled reward costs inside an env: wrapped vs unwrapped steps per second.

Run: ``python benchmarks/bench_wrapper.py [--steps 2000] [--repeats 3] [--num-envs 8]``

1. FetchPickAndPlace-v4, one env: plain vs ``RecoRewardWrapper`` (MuJoCo adapter and
   observation adapter, each with the full ``info`` and with ``info="total"``), on the same seeded actions, the variants interleaved step by step so
   that drift in machine load hits every variant alike. The goal is a wrapper overhead under
   2%. Printed with a per-step breakdown (adapter state, reward call).
2. Batched reward evaluation on a ``SyncVectorEnv`` of N copies: one batched call per step vs N
   single calls, and the vector env's steps per second wrapped vs plain.

Numbers are ratios measured in this one run; absolute times depend on the machine.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import gymnasium as gym
import gymnasium_robotics
import numpy as np

from recospec.gym import (
    RecoRewardVectorWrapper,
    RecoRewardWrapper,
    fetch_mujoco_adapter,
    fetch_obs_adapter,
    stack_states,
)
from recospec.lang.loader import load_spec
from recospec.reward.settle import compile_descriptor

ENV = "FetchPickAndPlace-v4"
SPEC = Path(__file__).resolve().parents[1] / "specs" / "fetch_pick_and_place.reco"
DESCRIPTOR = {"task": "fetch_pick_and_place", "failure": "dropped block", "stage": "grasp",
              "entities": ["gripper", "block", "goal"], "confidence": 0.9, "reward_mask": [1, 1, 1]}


def reward():
    return compile_descriptor(load_spec(SPEC), DESCRIPTOR)


def timed_steps(envs: dict, steps: np.ndarray) -> dict[str, np.ndarray]:
    """Per-step seconds of each env, stepping them in turn on the same action.

    Interleaving at the step keeps the comparison fair on a loaded machine: a slow moment
    hits every variant alike. Episode-end resets are done but not timed.
    """
    for env in envs.values():
        env.reset(seed=0)
    out = {name: np.zeros(len(steps)) for name in envs}
    clock = time.perf_counter
    for t, a in enumerate(steps):
        for name, env in envs.items():
            start = clock()
            _, _, terminated, truncated, _ = env.step(a)
            out[name][t] = clock() - start
            if terminated or truncated:
                env.reset()
    return out


class _Clock(gym.Wrapper):
    """Accumulates the time spent in the wrapped env's own step (under the reward wrapper)."""

    def __init__(self, env):
        super().__init__(env)
        self.seconds = 0.0

    def step(self, action):
        start = time.perf_counter()
        out = self.env.step(action)
        self.seconds += time.perf_counter() - start
        return out


def inside(args, steps: np.ndarray) -> None:
    """The wrapper's own time per step, measured around the inner step in the same calls.

    Only steps are timed, as in the interleaved table. (Until 24 Dec 2026 the episode-end
    resets were inside the timed loop, so the resets (11-17 us per step on 24 Dec, spread
    over the 50-step episodes) counted as the wrapper's own time.)"""
    print("\nthe wrapper's own share of each wrapped step (same calls, no cross-env noise):")
    for name, make_adapter, info in (("MuJoCo adapter", fetch_mujoco_adapter, "terms"),
                                     ("obs adapter", fetch_obs_adapter, "terms"),
                                     ("MuJoCo, total", fetch_mujoco_adapter, "total"),
                                     ("obs, total", fetch_obs_adapter, "total")):
        clock = _Clock(gym.make(ENV))
        env = RecoRewardWrapper(clock, reward(), make_adapter(), info=info)
        env.reset(seed=0)
        total, now = 0.0, time.perf_counter
        for a in steps:  # steps only: an episode-end reset (the inner env's too) is not timed
            start = now()
            _, _, terminated, truncated, _ = env.step(a)
            total += now() - start
            if terminated or truncated:
                env.reset()
        own = total - clock.seconds
        print(f"  {name:15} env step {clock.seconds / len(steps) * 1e6:7.1f} us, wrapper "
              f"{own / len(steps) * 1e6:5.1f} us per step: {100 * own / clock.seconds:.2f}% on top")


def alternating(steps: np.ndarray) -> None:
    """One env, stepped wrapped and unwrapped in turn: both kinds of step meet the same caches
    (the interleaved table above steps five envs in turn, so every step there starts cold)."""
    print("\none env, wrapped and inner steps alternated on it (median and mean of the differences):")
    for name, make_adapter, info in (("MuJoCo adapter", fetch_mujoco_adapter, "terms"),
                                     ("obs adapter", fetch_obs_adapter, "terms"),
                                     ("MuJoCo, total", fetch_mujoco_adapter, "total"),
                                     ("obs, total", fetch_obs_adapter, "total")):
        env = RecoRewardWrapper(gym.make(ENV), reward(), make_adapter(), info=info)
        inner, clock = env.env, time.perf_counter
        wrapped_t, inner_t = np.zeros(len(steps)), np.zeros(len(steps))
        env.reset(seed=0)
        for t, a in enumerate(steps):
            start = clock()
            _, _, terminated, truncated, _ = env.step(a)
            middle = clock()
            inner.step(a)  # the wrapper's view is stale now: the next wrapped step reads anew
            wrapped_t[t], inner_t[t] = middle - start, clock() - middle
            if terminated or truncated:
                env.reset()
        base = np.median(inner_t)
        diff = np.median(wrapped_t) - base
        print(f"  {name:15} inner step {base * 1e6:7.1f} us, wrapped +{diff * 1e6:5.1f} us "
              f"(median, {100 * diff / base:.2f}%), +{(wrapped_t.mean() - inner_t.mean()) * 1e6:5.1f} us "
              f"(mean, {100 * (wrapped_t.mean() / inner_t.mean() - 1):.2f}%)")


def single_env(args) -> None:
    variants = {
        "plain": gym.make(ENV),
        "wrapped (MuJoCo adapter)": RecoRewardWrapper(gym.make(ENV), reward(), fetch_mujoco_adapter()),
        "wrapped (obs adapter)": RecoRewardWrapper(gym.make(ENV), reward(), fetch_obs_adapter()),
        "wrapped (MuJoCo, info=total)": RecoRewardWrapper(gym.make(ENV), reward(),
                                                          fetch_mujoco_adapter(), info="total"),
        "wrapped (obs, info=total)": RecoRewardWrapper(gym.make(ENV), reward(), fetch_obs_adapter(),
                                                       info="total"),
    }
    steps = np.random.default_rng(0).uniform(-1, 1, (args.steps, 4)).astype(np.float32)
    timed_steps(variants, steps[:200])  # warm-up
    per_step = {name: [] for name in variants}
    for _ in range(args.repeats):
        for name, ts in timed_steps(variants, steps).items():
            per_step[name].append(ts)
    times = {name: np.concatenate(ts) for name, ts in per_step.items()}
    base_sum, base_med = times["plain"].sum(), np.median(times["plain"])
    print(f"\n{ENV}, one env, {args.steps} steps x {args.repeats} rounds, variants interleaved "
          f"step by step")
    print(f"{'variant':28} {'steps/s':>10} {'us/step':>9} {'overhead':>9} {'median':>9}")
    for name, ts in times.items():
        mean = ts.sum() / len(ts)
        print(f"{name:28} {1 / mean:10.0f} {mean * 1e6:9.1f} {100 * (ts.sum() / base_sum - 1):8.2f}% "
              f"{100 * (np.median(ts) / base_med - 1):8.2f}%")
    print("(overhead: total time vs plain; median: median step time vs plain's)")
    breakdown(variants["wrapped (MuJoCo adapter)"], variants["wrapped (obs adapter)"], steps)
    inside(args, steps)
    alternating(np.concatenate([steps] * args.repeats))


def per_call(fn, n: int = 5000) -> float:
    start = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - start) / n * 1e6


def breakdown(sim_env, obs_env, steps) -> None:
    obs, _ = sim_env.reset(seed=1)
    for a in steps[:20]:
        obs, *_ = sim_env.step(a)
    obs_env.reset(seed=1)
    for a in steps[:20]:
        obs, *_ = obs_env.step(a)
    s, a = sim_env.state, steps[20]
    rew = sim_env.compiled
    print("per-step parts (us): "
          f"MuJoCo adapter state {per_call(lambda: sim_env.adapter.state(sim_env)):.1f}, "
          f"obs adapter state {per_call(lambda: obs_env.adapter.state(obs_env, obs)):.1f}, "
          f"reward call {per_call(lambda: rew(s, a, s)):.1f}, "
          f"as_info {per_call(lambda: rew(s, a, s).as_info()) - per_call(lambda: rew(s, a, s)):.1f}")


def vector_env(args) -> None:
    n = args.num_envs
    steps = np.random.default_rng(0).uniform(-1, 1, (args.steps // n, n, 4)).astype(np.float32)

    def make_vec():
        return gym.make_vec(ENV, num_envs=n, vectorization_mode="sync")

    variants = {
        "plain": make_vec(),
        "wrapped (MuJoCo adapter)": RecoRewardVectorWrapper(make_vec(), reward(), fetch_mujoco_adapter()),
        "wrapped (obs adapter)": RecoRewardVectorWrapper(make_vec(), reward(), fetch_obs_adapter()),
        "wrapped (MuJoCo, info=total)": RecoRewardVectorWrapper(
            make_vec(), reward(), fetch_mujoco_adapter(), info="total"),
        "wrapped (obs, info=total)": RecoRewardVectorWrapper(
            make_vec(), reward(), fetch_obs_adapter(), info="total"),
    }
    times: dict[str, list[float]] = {name: [] for name in variants}
    for _ in range(args.repeats):
        for name, venv in variants.items():
            venv.reset(seed=list(range(n)))
            start = time.perf_counter()
            for a in steps:
                venv.step(a)
            times[name].append(time.perf_counter() - start)
    base = statistics.median(times["plain"])
    total = steps.shape[0] * n
    print(f"\nSyncVectorEnv of {n} x {ENV}, {total} env steps x {args.repeats} rounds (median)")
    print(f"{'variant':28} {'env steps/s':>12} {'overhead':>9}")
    for name, ts in times.items():
        t = statistics.median(ts)
        print(f"{name:28} {total / t:12.0f} {100 * (t / base - 1):8.2f}%")

    venv = variants["wrapped (obs adapter)"]
    obs, _ = venv.reset(seed=list(range(n)))
    batch = venv.adapter.state(None, obs)
    rows = [venv.adapter.state(None, {k: v[i] for k, v in obs.items()}) for i in range(n)]
    batched, singles = reward(), [reward() for _ in range(n)]
    batched.reset(batch)
    for r, s in zip(singles, rows):
        r.reset(s)
    a = steps[0]
    t_batch = per_call(lambda: batched(batch, a, batch), 2000)
    t_loop = per_call(lambda: [r(s, x, s) for r, s, x in zip(singles, rows, a)], 2000)
    t_stack = per_call(lambda: stack_states(rows), 2000)
    print(f"reward over {n} rows: one batched call {t_batch:.1f} us, {n} single calls {t_loop:.1f} us "
          f"({t_loop / t_batch:.1f}x); stacking {n} simulator states {t_stack:.1f} us")
    for big in (256, 4096):
        tiled = {ch: {k: (np.repeat(np.asarray(v)[:1], big, axis=0) if not isinstance(v, dict)
                          else {kk: np.repeat(np.asarray(vv)[:1], big, axis=0) for kk, vv in v.items()})
                      for k, v in table.items()} for ch, table in batch.items()}
        wide = reward()
        wide.reset(tiled)
        acts = np.repeat(a[:1], big, axis=0)
        t = per_call(lambda w=wide, s=tiled, x=acts: w(s, x, s), 200)
        print(f"batched reward, {big} rows: {t:.0f} us per call, {big / t * 1e6:,.0f} transitions/s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--num-envs", type=int, default=8)
    args = parser.parse_args()
    gym.register_envs(gymnasium_robotics)
    single_env(args)
    vector_env(args)


if __name__ == "__main__":
    main()
