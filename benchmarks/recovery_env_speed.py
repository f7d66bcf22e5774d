"""``ResidualRecoveryEnv`` before and after the speed work, side by side (bench_fetch_envs.py).

"Before" is the env as the trainer built it until then: collision filter off, no reset cache, a
new scene every episode (``scene_seeds=None``). "After" is today's: the collision filter on, the
reset cache (a fresh one, not the process's), the pool of training scenes. Both are built by
the trainer's own ``env_factory`` (scripted base, the failure's M4 reward, TaskMetrics), two
copies each as the ``cpu`` preset has, seeded as SB3's DummyVecEnv seeds them (``seed + rank``
on the first reset, none after). Episodes of the variants alternate, so a slow moment of a
shared machine hits both alike.

Two phases: *cold* (the after-cache starts empty, as a run does) and *warm* (every pool scene
cached, as late in a long run). The hit rate of a whole training run is simulated from the same
seed scheme (the pool draws, without physics), and the run's expected ratio is computed from
the measured step and reset times at that hit rate.
"""

from __future__ import annotations

import statistics
import time

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding

from recospec.fetch.registration import ENV_IDS
from recospec.fetch.reset_cache import ResetCache
from recospec.lang.specindex import load_task_spec
from recospec.train.config import TrainConfig
from recospec.train.env import TRAINING_SCENE_SEEDS
from recospec.train.trainer import env_factory


def build(task: str, failure: str, episode: int, after: bool, cache: ResetCache | None,
          n_envs: int) -> list:
    config = TrainConfig(task=task, failure=failure, variant="M4", steps=episode,
                         episode_steps=episode, progress=False)
    spec = load_task_spec(task)

    def task_env():
        return gym.make(ENV_IDS[task], max_episode_steps=episode, collision_filter=after,
                        reset_cache=cache if after else None)

    envs = []
    for rank in range(n_envs):
        env = env_factory(config, spec, rank, env_fn=task_env)().env  # the Monitor's env
        if not after:
            env.scene_seeds = None
        envs.append(env)
    return envs


def episode(env, seed: int | None, steps: int, actions: np.ndarray) -> tuple[float, float, bool]:
    """(reset seconds, stepping seconds, whether the reset was a cache hit)."""
    clock = time.perf_counter
    start = clock()
    env.reset(seed=seed)
    reset = clock() - start
    hit = bool(getattr(env.inner.unwrapped, "reset_cached", False))
    start = clock()
    for t in range(steps):
        env.step(actions[t])
    return reset, clock() - start, hit


def run_phase(variants: dict, episodes: int, steps: int, rng, first: bool) -> dict:
    out = {name: {"reset": [], "step": [], "hit": [], "total": []} for name in variants}
    for k in range(episodes):
        rank = k % len(next(iter(variants.values())))
        actions = np.clip(rng.normal(0.0, 0.3, (steps, 4)), -1, 1)
        for name, envs in variants.items():
            seed = rank if first and k < len(envs) else None
            r, s, hit = episode(envs[rank], seed, steps, actions)
            rec = out[name]
            rec["reset"].append(r), rec["step"].append(s / steps), rec["hit"].append(hit)
            rec["total"].append(r + s)
    return out


def simulated_hit_rate(run_episodes: int, n_envs: int, seed: int = 0) -> float:
    """Hit rate of a run's resets under the trainer's seed scheme (pool draws; no refusals)."""
    pool = TRAINING_SCENE_SEEDS
    rngs = [seeding.np_random(seed + rank)[0] for rank in range(n_envs)]
    seen, hits = set(), 0
    for k in range(run_episodes):
        s = int(pool[int(rngs[k % n_envs].integers(len(pool)))])
        hits += s in seen
        seen.add(s)
    return hits / run_episodes


def report(task: str, failure: str, episodes: int, steps: int, run_episodes: int,
           n_envs: int = 2) -> None:
    cache = ResetCache()
    variants = {"before": build(task, failure, steps, False, None, n_envs),
                "after": build(task, failure, steps, True, cache, n_envs)}
    rng = np.random.default_rng(0)
    print(f"\nResidualRecoveryEnv, {task} / {failure}, {n_envs} envs per variant, {steps}-step "
          f"episodes, residual N(0, 0.3) clipped, {episodes} episodes per variant and phase")
    cold = run_phase(variants, episodes, steps, rng, first=True)
    for s in TRAINING_SCENE_SEEDS:  # warm: every training scene cached
        variants["after"][0].inner.unwrapped.reset(seed=s, options={"failure": failure})
    warm = run_phase(variants, episodes, steps, rng, first=False)
    med = statistics.median
    print(f"{'phase':6s} {'variant':7s} {'steps/s':>8s} {'step ms':>8s} {'reset ms':>9s} "
          f"{'hits':>6s} {'ratio (median of episode pairs)':>32s}")
    for phase, data in (("cold", cold), ("warm", warm)):
        b, a = data["before"], data["after"]
        pairs = [tb / ta for tb, ta in zip(b["total"], a["total"])]
        for name, rec in data.items():
            rate = steps * len(rec["total"]) / sum(rec["total"])
            ratio = f"{med(pairs):.2f}x" if name == "after" else ""
            print(f"{phase:6s} {name:7s} {rate:8.0f} {med(rec['step']) * 1e3:8.3f} "
                  f"{med(rec['reset']) * 1e3:9.1f} {np.mean(rec['hit']):6.2f} {ratio:>32s}")
    step_b = med(cold["before"]["step"] + warm["before"]["step"])
    step_a = med(cold["after"]["step"] + warm["after"]["step"])
    reset_b = med(cold["before"]["reset"] + warm["before"]["reset"])
    misses = [r for r, h in zip(cold["after"]["reset"], cold["after"]["hit"]) if not h]
    hits = [r for r, h in zip(warm["after"]["reset"], warm["after"]["hit"]) if h]
    miss_a, hit_a = med(misses), med(hits)
    print(f"steps alone: {1 / step_b:.0f} -> {1 / step_a:.0f} steps/s ({step_b / step_a:.2f}x); "
          f"reset: {reset_b * 1e3:.1f} ms -> miss {miss_a * 1e3:.1f} ms, hit {hit_a * 1e3:.2f} ms")
    for n in sorted({run_episodes, 600, 1638, 3000}):
        h = simulated_hit_rate(n, n_envs)
        before = steps * step_b + reset_b
        after = steps * step_a + h * hit_a + (1 - h) * miss_a
        print(f"a run of {n:5d} episodes ({n * steps:7d} steps): hit rate {h:.2f}, "
              f"expected {steps / before:.0f} -> {steps / after:.0f} steps/s = "
              f"{before / after:.2f}x")
