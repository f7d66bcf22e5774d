"""``ResidualRecoveryEnv``: the environment a residual recovery policy is trained in.

Every episode starts from the failure-state initializer (``env.reset(options={"failure": F})``),
never from the nominal start: a residual trained from the nominal start with a scripted failure
on the way learns the failure's timing instead of the recovery (facts.md). The frozen base
policy acts on every step; the agent's action is the residual a_r, composed as in Eq. 1
(:func:`recospec.train.residual.compose_action`, beta = 1 throughout training). The reward is
the compiled reward of the chosen variant, reset on the trigger state (the reset state) through
:class:`recospec.gym.RecoRewardWrapper`, with the spec's regularization read from a_r.

Episodes start from a finite pool of scenes (:data:`TRAINING_SCENE_SEEDS`, disjoint from the
evaluation's), so that the task env's reset cache restores a scene it has settled before instead
of driving the arm there again.

Observations are a ``Dict``: ``"latent"``, the base policy's h_t (all the actor sees), and
``"state"``, the simulator observation (the critic's extra input: asymmetric actor-critic).
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Sequence
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from recospec.errors import DescriptorError, UsageError
from recospec.ports import BasePolicy
from recospec.train.residual import ResidualScales, compose_action

RESET_TRIES = 4
#: The scenes training episodes start from: a finite pool of env seeds, so that the Fetch envs'
#: reset cache (recospec/fetch/reset_cache.py) hits once a run has seen them, instead of a new
#: scene every episode. 512 scenes per failure; about 70% of the resets of a 1600-episode run hit
#: (docs/training.md, "Training scenes"). Disjoint from evaluation's scenes: ``recospec
#: evaluate`` uses seeds seed0 + i, and seed0 + i + k * 1_000_003 as substitutes (seed0 10_000
#: by default), all far below 2**30.
TRAINING_SCENE_SEEDS = range(2**30, 2**30 + 512)


def flat_state(obs: Any) -> np.ndarray:
    """The simulator observation as one float32 vector (dict observations concatenated)."""
    if isinstance(obs, dict):
        return np.concatenate([np.ravel(np.asarray(obs[k], dtype=np.float32)) for k in sorted(obs)])
    return np.ravel(np.asarray(obs, dtype=np.float32))


def default_adapter(env: gym.Env):
    """The MuJoCo adapter of a recospec Fetch task env (its entity map and fingers)."""
    task = getattr(env.unwrapped, "task", None)
    if task is None or not hasattr(env.unwrapped, "task_state"):
        raise UsageError(
            f"expected adapter= for an env that is not a recospec Fetch task env, found "
            f"{type(env.unwrapped).__name__}"
        )
    from recospec.fetch.state import task_adapter

    return task_adapter(task)


def _checked_seeds(seeds: Sequence[int] | None) -> Sequence[int] | None:
    if seeds is None:
        return None
    if isinstance(seeds, (str, bytes)) or not isinstance(seeds, Sequence) or not seeds:
        raise UsageError(f"expected scene_seeds a non-empty sequence of ints or None, "
                         f"found {seeds!r}")
    if isinstance(seeds, range):  # checked without walking it
        bad = [min(seeds)] if min(seeds) < 0 else []
    else:
        bad = [x for x in seeds
               if isinstance(x, bool) or not isinstance(x, (int, np.integer)) or x < 0]
    if bad:
        raise UsageError(f"expected scene seeds that are ints >= 0, found {bad[:3]!r}")
    return seeds


class ResidualRecoveryEnv(gym.Env):
    """Residual recovery from one failure with one compiled reward (see the module docstring).

    Args:
        env: the task env, with its time limit (``gym.make(..., max_episode_steps=100)``).
        base: the frozen :class:`~recospec.ports.BasePolicy`.
        reward: the ``CompiledReward`` (its variant decides M2/M3/M4/potential).
        failure: the failure initializer's name, passed as ``reset(options={"failure": ...})``;
            ``None`` only for envs without initializers (tests).
        adapter: reads states for the reward (default: the Fetch task env's adapter).
        scales: per-dimension residual scales (default :meth:`ResidualScales.for_space`).
        metrics: an optional ``TaskMetrics``; episode ends then report Q-score and success.
        scene_check: a ``CompiledReward`` whose ``reset`` decides whether a drawn scene shows
            the failure (its role filters), for a reward that does not check that itself: M2's
            task-level terms bind no failure roles, so without it M2 would train on scenes that
            M3 and M4 redraw. The trainer passes the failure's M3 reward for M2.
        scene_seeds: the env seeds episodes start from (default :data:`TRAINING_SCENE_SEEDS`);
            each reset draws one with this env's generator (seeded by ``reset(seed=...)``), and
            a seed whose scene was refused once is not drawn again. ``None``: the old scheme,
            ``reset(seed=s)`` starts scene ``s`` and a reset without a seed continues the task
            env's own generator, a new scene every episode (which a reset cache cannot reuse).
    """

    metadata: ClassVar[dict] = {"render_modes": []}

    def __init__(self, env: gym.Env, base: BasePolicy, reward: Any, *, failure: str | None,
                 adapter: Any = None, scales: ResidualScales | None = None,
                 metrics: Any = None, state_fn: Callable[[Any], np.ndarray] = flat_state,
                 scene_check: Any = None, scene_seeds: Sequence[int] | None = TRAINING_SCENE_SEEDS):
        from recospec.gym.reward_wrapper import RecoRewardWrapper

        if not isinstance(base, BasePolicy):
            raise UsageError(f"expected a BasePolicy (recospec.ports), found {type(base).__name__}")
        if not isinstance(env.action_space, spaces.Box):
            raise UsageError(f"expected a Box action space, found {env.action_space}")
        self.base = base
        self.failure = failure
        self.scene_seeds = _checked_seeds(scene_seeds)
        self._refused: set[int] = set()
        self.metrics = metrics
        self.state_fn = state_fn
        self.scales = scales or ResidualScales.for_space(env.action_space)
        dims = int(np.prod(env.action_space.shape))
        if len(self.scales.values) != dims:
            raise UsageError(f"expected {dims} residual scales, found {len(self.scales.values)}")
        self._scale = self.scales.array()
        self._low = env.action_space.low.astype(np.float64)
        self._high = env.action_space.high.astype(np.float64)
        self._a_r = np.zeros(dims)
        adapter = adapter or default_adapter(env)
        self._check_adapter = copy.deepcopy(adapter) if scene_check is not None else None
        # the Q-score and success read a few positions: an adapter bound to just those costs a
        # fraction of the full task_state() (contacts, grasps), twice an episode
        reads = getattr(metrics, "requirements", None)
        self._metrics_adapter = copy.deepcopy(adapter) if reads is not None else None
        self.inner = RecoRewardWrapper(env, reward, adapter, trigger="reset",
                                       residual=self._residual)
        self.reward = reward
        self.scene_check = scene_check
        if scene_check is not None:
            self._check_adapter.bind(env, scene_check.requirements)
        if reads is not None:
            self._metrics_adapter.bind(env, reads)
        probe = state_fn(env.observation_space.sample())
        self.observation_space = spaces.Dict({
            "latent": spaces.Box(-np.inf, np.inf, (int(base.latent_dim),), np.float32),
            "state": spaces.Box(-np.inf, np.inf, probe.shape, np.float32),
        })
        self.action_space = spaces.Box(-1.0, 1.0, env.action_space.shape, np.float32)
        self._a_b: np.ndarray | None = None
        self._obs: dict | None = None
        self._q0 = 0.0

    def _residual(self, _composed) -> np.ndarray:
        """What the reward's action penalties read: the executed residual, beta * scale * a_r
        with a_r clipped to [-1, 1] (Eq. 1's residual term, in the env's action units), not
        the composed action. The spec's coefficients are thus relative to the action scale."""
        return self._scale * self._a_r

    def _observe(self, raw) -> dict:
        a_b, latent = self.base.act(raw)
        self._a_b = np.asarray(a_b, dtype=np.float64)
        latent = np.asarray(latent, dtype=np.float32).ravel()
        if latent.shape != (self.base.latent_dim,):
            raise UsageError(f"expected a latent of shape ({self.base.latent_dim},), "
                             f"found {latent.shape}")
        self._obs = {"latent": latent, "state": self.state_fn(raw)}
        return self._obs

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        opts = dict(options or {})
        failure = opts.pop("failure", self.failure)
        if failure is not None:
            opts["failure"] = failure
        error: Exception | None = None
        for attempt in range(RESET_TRIES):
            if self.scene_seeds is not None:
                s = self._draw_scene()
            else:
                s = seed if attempt == 0 else int(self.np_random.integers(2**31 - 1))
            try:
                raw, info = self.inner.reset(seed=s, options=opts or None)
                if self.scene_check is not None:
                    self.scene_check.reset(self._check_adapter.state(self.inner.env, raw))
            except (DescriptorError, RuntimeError) as exc:
                # the drawn scene does not show the failure (the reward's role filters reject
                # it), or the initializer found no settled state for this seed: draw another
                error = exc
                if self.scene_seeds is not None:
                    self._refused.add(s)
                continue
            self.base.reset(seed=s, info=info)
            self._a_r = np.zeros_like(self._a_r)
            self._q0 = self._qscore()
            return self._observe(raw), {**info, "residual/reset_seed": s}
        raise RuntimeError(f"no failure state the reward accepts in {RESET_TRIES} tries: {error}")

    def _draw_scene(self) -> int:
        """One seed of the pool, uniformly among those not refused before."""
        pool = self.scene_seeds
        if self._refused:
            pool = [x for x in pool if x not in self._refused]
            if not pool:
                raise RuntimeError(f"every one of the {len(self.scene_seeds)} training scenes "
                                   f"was refused (no failure state the reward accepts)")
        return int(pool[int(self.np_random.integers(len(pool)))])

    def _qscore(self) -> float:
        if self.metrics is None:
            return 0.0
        return self.metrics.qscore(self._metrics_state())

    def _metrics_state(self) -> dict:
        if self._metrics_adapter is None:
            return self.inner.unwrapped.task_state()
        return self._metrics_adapter.state(self.inner.env)

    def step(self, action):
        if self._a_b is None:
            raise UsageError("expected reset() before step(), found none")
        self._a_r = np.clip(np.asarray(action, dtype=np.float64).ravel(), -1.0, 1.0)
        composed = compose_action(self._a_b, self._a_r, 1.0, self._scale, self._low, self._high)
        raw, reward, terminated, truncated, info = self.inner.step(composed.astype(np.float32))
        obs = self._observe(raw)
        if (terminated or truncated) and self.metrics is not None:
            state = self._metrics_state()
            q = self.metrics.qscore(state)
            info["episode/qscore"] = q
            info["episode/qscore_gain"] = q - self._q0
            info["episode/success"] = float(self.metrics.success(state))
        return obs, float(reward), terminated, truncated, info

    def base_timing(self) -> dict | None:
        """The base policy's round-trip report when it has one (a remote base), else None."""
        timing = getattr(self.base, "timing", None)
        return timing() if callable(timing) else None

    def close(self):
        self.inner.close()
        close = getattr(self.base, "close", None)
        if callable(close):
            close()  # a remote base's connection and renderer
