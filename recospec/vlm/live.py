"""Observations of a live Fetch env for a detector: a failure reset, its frames and its state.

``recospec detect --env`` and ``recospec detector-eval`` use :func:`observe_failure`: reset the
env into a failure (``options={"failure": F}``, seeded), keep the reset frame, then hold the
robot still (action 0: the mocap stays put and the finger servos keep their opening, so a held
object stays held) for ``(frames - 1) * interval`` steps, rendering every ``interval`` steps.
The history thus ends at the moment of detection, whose simulator state is the observation's
``state``. No base policy acts here: the failure state is where a detector must see the failure.
Needs gymnasium, mujoco and the Fetch backend; imported only by the commands that need them.
"""

from __future__ import annotations

from typing import Any

from recospec.errors import UsageError
from recospec.ports import DetectorInput
from recospec.vlm.frames import DEFAULT_FRAMES, DEFAULT_INTERVAL, FrameHistory


def env_id(name: str) -> str:
    """An env id (``recospec/SodaCanDisposal-v0``) or a task name with a Fetch env, as an id."""
    from recospec.fetch.registration import ENV_IDS, register_envs

    register_envs()
    if name in ENV_IDS.values():
        return name
    if name in ENV_IDS:
        return ENV_IDS[name]
    known = ", ".join(ENV_IDS.values())
    raise UsageError(f"expected a Fetch env id or task ({known}), found {name!r}")


def task_for(name: str) -> str:
    """The task of an env id or task name."""
    from recospec.fetch.registration import ENV_IDS

    wanted = env_id(name)
    return next(task for task, i in ENV_IDS.items() if i == wanted)


def make_env(name: str, *, frames: int = DEFAULT_FRAMES, interval: int = DEFAULT_INTERVAL,
             width: int = 480, height: int = 480, spec=None):
    """The env, rendering offscreen when frames are wanted, long enough to hold for them;
    ``spec`` (a user's, ``--spec``) gives it the spec's failures and their start blocks."""
    import gymnasium as gym

    from recospec.fetch.registration import spec_kwargs

    kwargs: dict[str, Any] = {"max_episode_steps": max(1, (frames - 1) * interval + 1),
                              **spec_kwargs(spec)}
    if frames > 0:
        kwargs.update(render_mode="rgb_array", width=width, height=height)
    return gym.make(env_id(name), **kwargs)


def task_of(env) -> str:
    return env.unwrapped.task_name


def observe_failure(env, failure: str, seed: int, *, instruction: str = "",
                    frames: int = DEFAULT_FRAMES, interval: int = DEFAULT_INTERVAL
                    ) -> DetectorInput:
    """Reset into ``failure`` with ``seed``; the frames (if any) and the state at the last one."""
    import numpy as np

    _, info = env.reset(seed=seed, options={"failure": failure})
    kept: tuple = ()
    if frames > 0:
        history = FrameHistory(size=frames, interval=interval)
        history.reset(env)
        hold = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)
        for _ in range((frames - 1) * interval):
            env.step(hold)
            history.step(env)
        kept = history.frames
    return DetectorInput(task=task_of(env), instruction=instruction, frames=kept,
                         state=env.unwrapped.task_state(), info=dict(info))
