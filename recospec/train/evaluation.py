"""``recospec evaluate``: M1-M4 trials with the detector and the dispatcher in the loop.

A trial resets the task env into a failure state (trial ``i`` uses failure ``i mod F`` and env
seed ``seed0 + i``, so every method sees the same scenes; a detector with ``reseed`` is reseeded
from the same number, so every method meets the same detector noise in them), lets the frozen base policy act, and
every ``interval`` steps asks the detector what it sees. The dispatcher
(:mod:`recospec.train.dispatcher`) switches on the library policy of the detected category
(beta = 1) or leaves the base alone (beta = 0); M1 never has a residual. The trial ends when the
task's success predicate holds or at the horizon; success and Q-score come from the spec
(:class:`recospec.reward.metrics.TaskMetrics`). M2, M3 and M4 each load the library entries of one
seed (one entry per failure); several seeds give several sets of trials, pooled in the table.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from multiprocessing import get_context
from typing import Any

import numpy as np

from recospec.errors import UsageError
from recospec.ports import DetectorInput
from recospec.train.actor import load_actor
from recospec.train.config import EntryKey
from recospec.train.library import LibraryError, PolicyLibrary
from recospec.train.report import TrialResult
from recospec.train.residual import compose_action

DEFAULT_DETECTOR = "recospec.train.evaluation:sim_detector"
DECLARED_DETECTOR = "recospec.train.evaluation:declared_detector"


def sim_detector(*, spec, task: str, env=None, confusion: bool = True, seed: int = 0):
    """The simulator-state detector (recospec/fetch/detector.py), confusion model on or off.

    The factory signature ``recospec evaluate --detector`` calls; the VLM detector's
    ``recospec.vlm.detector:make_detector`` takes the same arguments, and since it looks at
    images the evaluation renders the env and hands it the last five frames.
    """
    from recospec.fetch.detector import make_detector

    return make_detector(spec, task, env, confusion=confusion, seed=seed)


class DeclaredDetector:
    """A perfect detector from the reset's ground truth: the canonical descriptor (the one
    ``recospec train`` compiles) of the failure the env was reset into (``info["failure"]``).

    The simulator-state detector knows only the shipped failures' evidence, so a failure
    written only in a spec (a start block) is evaluated with this one: it tests the trained
    residual and the dispatcher, not failure detection (docs/tutorial.md).
    """

    def __init__(self, spec, task: str):
        self.spec, self.task = spec, task

    def detect(self, observation):
        from recospec.compiler.canonical import canonical_descriptor

        failure = (observation.info or {}).get("failure")
        if not isinstance(failure, str) or self.spec.tasks[self.task].failure(failure) is None:
            return None
        return canonical_descriptor(self.spec, self.task, failure)


def declared_detector(*, spec, task: str, env=None, confusion: bool = True, seed: int = 0):
    """``recospec evaluate --detector recospec.train.evaluation:declared_detector``."""
    return DeclaredDetector(spec, task)


@dataclass(frozen=True)
class EvalJob:
    """One method (and library seed) over all trials; plain data, so it crosses processes."""

    task: str
    method: str
    seed: int | None
    failures: tuple[str, ...]
    trials: int
    library: str
    horizon: int
    interval: int
    threshold: float
    confusion: bool
    seed0: int = 10_000
    specs: tuple[str, ...] = ()
    base: str = ""
    detector: str = DEFAULT_DETECTOR


def load_policies(library: PolicyLibrary, spec, task: str, method: str, seed: int,
                  failures: Sequence[str], base: str = "") -> dict[str, Any]:
    """The trained set C_train of one method and seed: every failure with an entry.

    ``base`` (the evaluated base policy's factory) must be the one each entry was trained
    behind: a residual learned on one base's latent and actions means nothing behind another.
    """
    decl = spec.tasks[task]
    policies = {}
    for f in decl.failures:
        key = EntryKey(task, f.name, method, seed)
        if library.exists(key):
            entry = library.get(key)
            trained_behind = entry.meta.get("base_policy")
            if base and trained_behind and trained_behind != base:
                raise LibraryError(f"expected library entry {key.label()} to have been trained "
                                   f"behind the base policy evaluated ({base}), found "
                                   f"{trained_behind}")
            policies[f.name] = load_actor(library, key, spec)
    missing = [f for f in failures if f not in policies]
    if missing:
        raise LibraryError(f"expected library entries for {method} seed {seed} of failures "
                           f"{missing} in {library.root}, found none: train them first")
    return policies


RESEED = 1_000_003  # a seed whose failure state does not settle is replaced by seed + k * RESEED


def failure_reset(env, failure: str, env_seed: int, tries: int = 4):
    """Reset into ``failure``; a seed without a settled state is replaced deterministically, so
    every method gets the same substitute scene. Returns (obs, info, seed used)."""
    error: Exception | None = None
    for k in range(tries):
        seed = env_seed + k * RESEED
        try:
            obs, info = env.reset(seed=seed, options={"failure": failure})
        except RuntimeError as exc:
            error = exc
            continue
        return obs, info, seed
    raise RuntimeError(f"no settled {failure} state from seed {env_seed} in {tries} tries: {error}")


def run_trial(env, base, metrics, dispatcher, detector, decl, failure: str, env_seed: int,
              horizon: int, frames=None) -> tuple[bool, float, int, int, list[str], int]:
    """One trial: (success, Q-score, steps, steps with beta = 1, categories detected, seed).

    ``frames`` is a :class:`recospec.vlm.frames.FrameHistory` for detectors that look at
    images (the VLM detector): it is stepped with the env and its frames go to the detector.
    """
    obs, info, env_seed = failure_reset(env, failure, env_seed)
    if frames is not None:
        frames.reset(env)
    base.reset(seed=env_seed, info=info)
    space = env.action_space
    low, high = space.low.astype(np.float64), space.high.astype(np.float64)
    if dispatcher is not None:
        dispatcher.reset()
    unwrapped = env.unwrapped
    active = 0
    seen: list[str] = []
    steps = 0

    def ask():
        answer = detector.detect(DetectorInput(
            task=decl.name, instruction=decl.instruction or "", state=unwrapped.task_state(),
            info=info, frames=frames.frames if frames is not None else ()))
        return answer

    for t in range(horizon):
        a_b, latent = base.act(obs)
        beta, a_r, scales = 0, None, None
        if dispatcher is not None:
            decision = dispatcher.step(t, ask)
            if decision.queried and decision.category and (not seen or seen[-1] != decision.category):
                seen.append(decision.category)
            if decision.beta:
                beta, a_r, scales = 1, decision.policy.act(latent), decision.policy.scales.array()
        action = compose_action(a_b, a_r, beta, scales if scales is not None else 0.0, low, high)
        obs, _, terminated, _, _ = env.step(action.astype(np.float32))
        if frames is not None:
            frames.step(env)
        active += beta
        steps = t + 1
        if metrics.success(unwrapped.task_state()) or terminated:
            break
    state = unwrapped.task_state()
    return metrics.success(state), metrics.qscore(state), steps, active, seen, env_seed


def run_job(job: EvalJob, *, env_fn: Callable | None = None) -> list[TrialResult]:
    import torch

    from recospec.lang.specindex import load_task_spec
    from recospec.ports import resolve_factory as resolve
    from recospec.reward.metrics import TaskMetrics
    from recospec.train.dispatcher import Dispatcher
    from recospec.train.trainer import DEFAULT_BASE, base_factory, make_task_env

    torch.set_num_threads(1)
    spec = load_task_spec(job.task, job.specs)
    decl = spec.tasks[job.task]
    metrics = TaskMetrics(spec, job.task)
    detector = None
    if job.method != "M1":
        # built before the env: whether it looks at frames decides how the env renders
        detector = resolve(job.detector)(spec=spec, task=job.task, env=None,
                                         confusion=job.confusion, seed=job.seed0 + (job.seed or 0))
    wants_frames = bool(getattr(detector, "needs_frames", False))
    env = env_fn() if env_fn is not None else make_task_env(
        job.task, job.horizon, render_mode="rgb_array" if wants_frames else None, spec=spec)
    base = base_factory(job.base or DEFAULT_BASE)(env.unwrapped)
    dispatcher, learner = None, "none"
    if job.method != "M1":
        library = PolicyLibrary(job.library)
        policies = load_policies(library, spec, job.task, job.method, job.seed, job.failures,
                                 job.base or DEFAULT_BASE)
        learner = "+".join(sorted({p.learner for p in policies.values()}))
        dispatcher = Dispatcher(decl, policies, job.threshold, job.interval)
    frames = None
    if wants_frames:
        from recospec.vlm.frames import FrameHistory

        # the last five frames, one per monitoring interval: what the VLM sees when asked
        frames = FrameHistory(size=5, interval=max(1, job.interval))
    results = []
    for i in range(job.trials):
        failure = job.failures[i % len(job.failures)]
        if hasattr(detector, "reseed"):
            # common random numbers: the same detector noise in scene i for every method/seed
            detector.reseed(job.seed0 + i)
        ok, q, steps, active, seen, env_seed = run_trial(
            env, base, metrics, dispatcher, detector, decl, failure, job.seed0 + i, job.horizon,
            frames)
        results.append(TrialResult(job.task, job.method, job.seed, failure, i, env_seed, bool(ok),
                                   float(q), steps, active, "|".join(seen), learner))
    env.close()
    if callable(getattr(base, "close", None)):
        base.close()  # a remote base: its connection, and its round-trip summary on stderr
    return results


def run_jobs(jobs: Sequence[EvalJob], workers: int = 1) -> list[TrialResult]:
    if not jobs:
        raise UsageError("expected at least one method to evaluate, found none")
    if workers <= 1:
        return [r for job in jobs for r in run_job(job)]
    with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as pool:
        return [r for rows in pool.map(run_job, jobs) for r in rows]


def record_in_library(results: Sequence[TrialResult], library: PolicyLibrary, name: str) -> None:
    """Each entry's own trials (its method, seed and failure) into its ``meta.json``."""
    groups: dict[EntryKey, list[TrialResult]] = {}
    for r in results:
        if r.seed is not None:
            groups.setdefault(EntryKey(r.task, r.failure, r.method, r.seed), []).append(r)
    for key, rows in groups.items():
        if not library.exists(key):
            continue
        n = len(rows)
        library.record_evaluation(key, name, {
            "trials": n,
            "success_rate": sum(r.success for r in rows) / n,
            "qscore": sum(r.qscore for r in rows) / n,
            "active_fraction": sum(r.active_steps for r in rows) / max(1, sum(r.steps for r in rows)),
        })
