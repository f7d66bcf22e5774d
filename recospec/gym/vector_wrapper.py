"""``RecoRewardVectorWrapper``: the compiled reward over a Gymnasium vector env, one batched call.

Each step builds one batched state (an observation adapter reads the batched observation; a
simulator adapter reads each sub-env of a ``SyncVectorEnv`` and the rows are stacked) and calls
the reward once on the batch. Sub-envs that reset start a new recovery episode: their rows of
the trigger state are replaced and the reward re-triggered for them.

Autoreset (gymnasium 1.x, ``metadata["autoreset_mode"]``):

- ``NEXT_STEP`` (the default): the step after an episode ends resets that sub-env and ignores
  its action; its row gets reward 0 (there is no transition) and ``_reco/...`` masks it out.
- ``SAME_STEP``: the ending step returns the reset observation and keeps the last one in
  ``info["final_obs"]``; the reward is computed on the final observation. This needs an
  observation adapter, since the simulator of a sub-env that reset no longer holds its final
  state.
- ``DISABLED``: the caller resets sub-envs with ``reset(options={"reset_mask": mask})``; the
  masked rows are re-triggered.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv, VectorWrapper

from recospec.engine.state import array_backend, first_leaf
from recospec.engine.state import merge_rows as merge_state_rows
from recospec.engine.torch_backend import is_tensor
from recospec.errors import UsageError
from recospec.gym.adapter import Adapter, stack_states
from recospec.gym.reward_wrapper import INFO, action_as_residual


def merge_rows(old: dict, new: dict, rows) -> dict:
    """``old`` with the batch rows where ``rows`` (a boolean mask) is True taken from ``new``."""
    xp = array_backend(old)
    return merge_state_rows(old, new, xp.index(xp.nonzero(xp.bools(rows)), first_leaf(old)))


class RecoRewardVectorWrapper(VectorWrapper):
    """Replace a vector env's rewards with one batched call of a compiled reward per step.

    Arguments are those of :class:`~recospec.gym.RecoRewardWrapper` (the reward is reset with
    batched trigger states). ``info`` gains the batched ``reco/...`` arrays and, for each, a
    ``_reco/...`` mask that is False for rows without a transition this step.
    """

    def __init__(
        self,
        env: VectorEnv,
        reward: Any,
        adapter: Adapter,
        *,
        residual: Callable[[Any], Any] | None = action_as_residual,
        prefix: str = "reco",
        info: str = "terms",
    ):
        if info not in INFO:
            raise UsageError(f"expected info in {INFO}, found {info!r}")
        super().__init__(env)
        self.info_level = info
        self.last_output = None
        self.compiled = reward
        self.adapter = adapter
        self.residual = residual
        self.prefix = prefix
        self.autoreset_mode = env.metadata.get("autoreset_mode", AutoresetMode.NEXT_STEP)
        self._sub_envs = None
        if not adapter.reads_observation:
            self._sub_envs = getattr(env.unwrapped, "envs", None)
            if self._sub_envs is None:
                raise UsageError(
                    f"expected a SyncVectorEnv for a simulator adapter (its sub-envs run in this "
                    f"process), found {type(env.unwrapped).__name__}; use an observation adapter "
                    f"(DictObsAdapter) for envs in other processes"
                )
            if self.autoreset_mode == AutoresetMode.SAME_STEP:
                raise UsageError(
                    "expected NEXT_STEP or DISABLED autoreset for a simulator adapter, found "
                    "SAME_STEP: a sub-env that reset in the same step no longer holds its final "
                    "state; use an observation adapter, or another autoreset mode"
                )
        adapter.bind(self._sub_envs[0] if self._sub_envs else env, reward.requirements)
        self._state: dict | None = None
        self._trigger: dict | None = None
        self._xp: Any = None  # the reward's batched backend, known from the first reset
        self._ended: Any = None

    def _batched_state(self, obs) -> dict:
        if self._sub_envs is None:
            return self.adapter.state(self.env, obs)
        return stack_states([self.adapter.state(e) for e in self._sub_envs])

    def _retrigger(self, rows, state: dict) -> None:
        self._trigger = merge_rows(self._trigger, state, rows)
        self.compiled.reset_rows(self._xp.nonzero(rows), self._trigger)

    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None):
        mask = None if options is None else options.get("reset_mask")  # the env pops it
        obs, info = self.env.reset(seed=seed, options=options)
        state = self._batched_state(obs)
        if mask is not None and self._trigger is not None:
            rows = self._xp.bools(mask)
            self._retrigger(rows, state)
            self._state = merge_rows(self._state, state, rows)
            self._ended[rows] = False
        else:
            self._trigger = self._state = state
            self.last_output = None
            self.compiled.reset(state)
            xp = self._xp = self.compiled.io_backend  # numpy, or torch for states of tensors
            self._ended = xp.bools(xp.zeros(self.num_envs, self.compiled.io_device))
        return obs, info

    def step(self, actions):
        """One step of every sub-env and one batched reward call (streaming: each batched state
        is read once). Rewards, and the ``reco/...`` arrays in ``info``, are numpy arrays, or
        tensors on the state's device for a state of torch tensors."""
        if self._state is None:
            raise UsageError("expected reset() before step(), found none")
        xp = self._xp
        obs, env_rewards, terminated, truncated, info = self.env.step(actions)
        state = self._batched_state(obs)
        next_step = self.autoreset_mode == AutoresetMode.NEXT_STEP
        restarted = self._ended if next_step else None
        done = xp.bools(terminated) | xp.bools(truncated)
        end_state = state
        same_step = self.autoreset_mode == AutoresetMode.SAME_STEP and bool(done.any())
        if same_step:
            final = self._final_obs(obs, info, done)
            end_state = merge_rows(state, self.adapter.state(self.env, final), done)
        a_r = None if self.residual is None else self.residual(actions)
        out = self.compiled.step(a_r, end_state)
        rewards = xp.copy(out.total)
        self.last_output = out
        if self.info_level == "terms":
            extra = out.as_info(self.prefix)
        elif out.next_stage is not None:
            extra = {f"{self.prefix}/stage": out.next_stage,
                     f"{self.prefix}/stage_reward": out.stage_reward}
        else:
            extra = {}
        valid = xp.bools(xp.ones(self.num_envs, rewards))
        if restarted is not None and bool(restarted.any()):
            rewards[restarted] = 0.0
            valid = ~restarted
            self._retrigger(restarted, state)
        if same_step:
            self._retrigger(done, state)
        self._ended = done
        self._state = state
        info = dict(info)
        info[f"{self.prefix}/env_reward"] = (env_rewards if is_tensor(env_rewards)
                                             else np.asarray(env_rewards))
        for key, value in extra.items():
            info[key] = xp.floats(value)
            info[f"_{key}"] = valid
        info[f"_{self.prefix}/env_reward"] = valid
        info[f"{self.prefix}/total"] = rewards
        info[f"_{self.prefix}/total"] = valid
        return obs, rewards, terminated, truncated, info

    def _final_obs(self, obs, info, done: np.ndarray):
        """The batched observation with each ended row replaced by its ``final_obs``."""
        finals = info["final_obs"]
        space = self.env.single_observation_space
        singles = list(gym.vector.utils.iterate(self.observation_space, obs))
        rows = [finals[i] if done[i] else singles[i] for i in range(self.num_envs)]
        return gym.vector.utils.concatenate(
            space, rows, gym.vector.utils.create_empty_array(space, self.num_envs)
        )
