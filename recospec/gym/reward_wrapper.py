"""``RecoRewardWrapper``: a compiled ``.reco`` reward in place of any Gymnasium env's reward.

It subclasses :class:`gymnasium.Wrapper` rather than ``RewardWrapper`` because the compiled
reward needs the states on both sides of a step and the action, not the env's scalar. Spaces,
seeding, rendering and ``close`` are the wrapped env's, untouched.

>>> from recospec import compile_descriptor, load_spec                      # doctest: +SKIP
>>> from recospec.gym import RecoRewardWrapper, fetch_mujoco_adapter
>>> reward = compile_descriptor(load_spec("specs/fetch_pick_and_place.reco"), descriptor)
>>> env = RecoRewardWrapper(gym.make("FetchPickAndPlace-v4"), reward, fetch_mujoco_adapter())
>>> obs, info = env.reset(seed=0)      # measures the at_trigger normalizers
>>> obs, r, terminated, truncated, info = env.step(env.action_space.sample())
>>> info["reco/total"] == r
True
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

from recospec.engine.state import state_of_view
from recospec.errors import UsageError
from recospec.gym.adapter import Adapter

TRIGGERS = ("reset", "manual")
INFO = ("terms", "total")  # what each step puts into info (docs/gym.md, "info")


def action_as_residual(action: Any) -> np.ndarray:
    """The default: the action the wrapper is stepped with is the residual action a_r.

    (The wrappers hand the action to the reward as it is when this is the residual: the
    penalties read it in float64 either way.)"""
    return np.asarray(action, dtype=np.float64)


class RecoRewardWrapper(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Replace the reward with ``reward(s, a_r, s')`` and put its every part into ``info``.

    Args:
        env: any Gymnasium env the adapter can read.
        reward: a ``CompiledReward`` (``recospec.compile_descriptor``).
        adapter: turns the env into states (``MujocoAdapter``, ``DictObsAdapter``); it is bound
            here, once, to exactly what the reward reads.
        trigger: ``"reset"`` measures the normalizers (the paper's d_init, theta_init) on every
            reset state; ``"manual"`` waits for :meth:`trigger` (recovery triggered mid-episode)
            and returns reward 0 until then.
        residual: maps the step's action to the residual action a_r that the action penalties
            read (default: the action itself, as when this wraps a residual env); ``None``
            turns the action penalties off.
        info: ``"terms"`` (default) puts every term and penalty into ``info``; ``"total"`` only
            the total and the stage, the cheaper step: the whole breakdown of the last step
            stays one call away, ``env.last_output.as_info()``.

    ``info`` gains ``reco/total`` (the returned reward), ``reco/term/<k>/{delta,gate,
    contribution}``, ``reco/penalty/<name>``, ``reco/env_reward`` (what the env returned) and
    ``reco/active``. HER-style ``compute_reward`` relabeling is not offered: the compiled reward
    reads whole states, not (achieved, desired) goal pairs.

    The constructor arguments are recorded (``RecordConstructorArgs``), so ``env.spec.make()``
    rebuilds the wrapped env, with its own deep copy of the reward and the adapter.
    """

    def __init__(
        self,
        env: gym.Env,
        reward: Any,
        adapter: Adapter,
        *,
        trigger: str = "reset",
        residual: Callable[[Any], Any] | None = action_as_residual,
        prefix: str = "reco",
        info: str = "terms",
    ):
        if trigger not in TRIGGERS:
            raise UsageError(f"expected trigger in {TRIGGERS}, found {trigger!r}")
        if info not in INFO:
            raise UsageError(f"expected info in {INFO}, found {info!r}")
        if not hasattr(reward, "requirements") or not callable(reward):
            raise UsageError(
                f"expected a CompiledReward (recospec.compile_descriptor), found {type(reward).__name__}"
            )
        gym.utils.RecordConstructorArgs.__init__(
            self, reward=reward, adapter=adapter, trigger=trigger, residual=residual, prefix=prefix,
            info=info,
        )
        gym.Wrapper.__init__(self, env)
        self.compiled = reward
        self.adapter = adapter
        self.trigger_mode = trigger
        self.residual = residual
        self.prefix = prefix
        adapter.bind(env, reward.requirements)
        self._state: dict | None = None
        self._view: dict | None = None  # the last state as the adapter's flat view, if it has one
        self._read_view = getattr(adapter, "view", None)
        self._active = False
        self._keys = (f"{prefix}/env_reward", f"{prefix}/active")
        self.info_level = info
        self._total_keys = (f"{prefix}/total", f"{prefix}/stage", f"{prefix}/stage_reward")
        self.last_output = None  # the RewardOutput of the last step (None before the first)

    @property
    def state(self) -> dict | None:
        """The adapter's state after the last reset or step (what the next step starts from);
        made from the adapter's view when first asked for, so steps do not build it."""
        if self._state is None and self._view is not None:
            self._state = state_of_view(self._view)
        return self._state

    def trigger(self) -> None:
        """Start recovery now: measure the normalizers on the current state, clear the history."""
        state = self.state
        if state is None:
            raise UsageError("expected reset() before trigger(), found none")
        self.compiled.reset(state)
        self._active = True

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        self._state = self.adapter.state(self.env, obs)
        self._view = None
        self._active = False
        self.last_output = None
        if self.trigger_mode == "reset":
            self.trigger()
        return obs, {**info, f"{self.prefix}/active": self._active}

    def step(self, action):
        """The env's step with the compiled reward. ``info`` is the env's own dictionary with
        the ``reco/...`` entries added (in place, as gymnasium's wrappers add theirs)."""
        if self._state is None and self._view is None:
            raise UsageError("expected reset() before step(), found none")
        obs, env_reward, terminated, truncated, info = self.env.step(action)
        env_key, active_key = self._keys
        info[env_key] = env_reward
        info[active_key] = self._active
        read_view = self._read_view
        if read_view is not None:
            self._view, self._state = read_view(self.env, obs), None
        else:
            self._state = self.adapter.state(self.env, obs)
        if not self._active:
            return obs, 0.0, terminated, truncated, info
        residual = self.residual
        if residual is None:
            a_r = None
        else:
            a_r = action if residual is action_as_residual else residual(action)
        if read_view is not None:
            out = self.compiled.step_view(a_r, self._view)
        else:
            out = self.compiled.step(a_r, self._state)
        self.last_output = out
        if self.info_level == "terms":
            info.update(out.as_info(self.prefix))
        else:
            total_key, stage_key, paid_key = self._total_keys
            info[total_key] = out.total
            if out.next_stage is not None:
                info[stage_key], info[paid_key] = out.next_stage, out.stage_reward
        return obs, float(out.total), terminated, truncated, info
