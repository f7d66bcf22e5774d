"""Train one library entry: residual PPO (or SAC) from a failure state on a compiled reward.

:func:`train` builds ``n_envs`` copies of :class:`~recospec.train.env.ResidualRecoveryEnv`
(each with its own task env, base policy and compiled reward) in a ``DummyVecEnv`` under
``VecNormalize``, the learner with the asymmetric policy of :mod:`recospec.train.policies`, and
runs it with checkpoints; ``resume=True`` continues from the newest complete checkpoint. The
finished actor and ``meta.json`` go into the policy library (recospec/train/library.py).
"""

from __future__ import annotations

import json
import os
import platform
import shutil
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from recospec.errors import RecoError, UsageError
from recospec.lang.specindex import load_task_spec
from recospec.ports import resolve_factory as resolve
from recospec.train import lock, safe_models, safe_resume
from recospec.train.config import TrainConfig
from recospec.train.library import Entry, LibraryError, PolicyLibrary

DEFAULT_BASE = "recospec.train.trainer:scripted_base"


def scripted_base(env):
    """The scripted Fetch base policy of the env's task, injecting no failures of its own.

    Recovery episodes start in the failure state; a base that also drops the other objects at
    its nominal rates would mix new failures into every episode (and every evaluation trial).
    """
    from recospec.fetch.base_policy import ScriptedBasePolicy

    return ScriptedBasePolicy(env.task.name, rates={})


def check_failures(spec, task: str, failures) -> None:
    """Every name in ``failures`` is a failure of ``task``, or one error naming all that are not."""
    decl = spec.tasks[task]
    unknown = [f for f in failures if decl.failure(f) is None]
    if unknown:
        known = ", ".join(f.name for f in decl.failures)
        raise UsageError(f"expected failures of task {task} ({known}), found "
                         f"{', '.join(map(repr, unknown))}")


def base_factory(base: str) -> Callable:
    """The base-policy factory a ``--base`` value names: ``module:callable``, or a policy server
    of the openpi protocol (``openpi://HOST:PORT`` or a server file ``*.toml``, docs/vla.md),
    whose factory connects to it. A wrong server file fails here, before any env is built."""
    from recospec.vla.config import is_remote

    if not is_remote(base):
        return resolve(base)
    from functools import partial

    from recospec.vla.config import load
    from recospec.vla.remote_base import make_base

    load(base)
    return partial(make_base, base)


def make_task_env(task: str, episode_steps: int, render_mode: str | None = None, spec=None):
    """The Fetch env of ``task``; ``spec`` (a user's, from ``--spec``) reaches it, so its
    failures' start blocks can be reset into (recospec/fetch/start_states.py)."""
    import gymnasium as gym

    from recospec.fetch.registration import ENV_IDS, register_envs, spec_kwargs

    register_envs()
    if task not in ENV_IDS:
        raise UsageError(f"expected a task with a Fetch env ({', '.join(ENV_IDS)}), found {task!r}")
    return gym.make(ENV_IDS[task], max_episode_steps=episode_steps, render_mode=render_mode,
                    **spec_kwargs(spec))


def env_factory(config: TrainConfig, spec, rank: int, base: str = DEFAULT_BASE,
                env_fn: Callable | None = None):
    """A thunk building env copy ``rank`` (for DummyVecEnv)."""

    def build():
        from stable_baselines3.common.monitor import Monitor

        from recospec.reward.metrics import TaskMetrics
        from recospec.train.descriptors import compile_reward
        from recospec.train.env import ResidualRecoveryEnv
        from recospec.train.residual import ResidualScales

        inner = env_fn() if env_fn is not None else make_task_env(
            config.task, config.episode_steps, spec=spec)
        policy = base_factory(base)(inner.unwrapped)
        reward = compile_reward(spec, config.task, config.failure, config.variant,
                                gamma=float(config.hyperparameters()["gamma"]))
        # M2 binds no failure roles: the M3 reward decides which scenes show the failure, so
        # every variant trains from the same start states
        check = (compile_reward(spec, config.task, config.failure, "M3")
                 if config.variant == "M2" else None)
        scales = ResidualScales.for_space(inner.action_space, config.xyz_scale, config.gripper_scale)
        env = ResidualRecoveryEnv(inner, policy, reward, failure=config.failure, scales=scales,
                                  metrics=TaskMetrics(spec, config.task), scene_check=check)
        env.action_space.seed(config.seed + rank)
        return Monitor(env, info_keywords=("episode/qscore", "episode/success"))

    return build


def _policy_kwargs(hp: dict[str, Any]) -> dict[str, Any]:
    from torch import nn

    arch = list(hp["net_arch"])
    return {"net_arch": {"pi": arch, "vf": arch} if "n_steps" in hp else {"pi": arch, "qf": arch},
            "activation_fn": nn.Tanh}


def build_model(config: TrainConfig, venv, tb_dir: str | None, device: str = "auto"):
    from stable_baselines3 import PPO, SAC

    from recospec.train.policies import AsymmetricPPOPolicy, AsymmetricSACPolicy

    hp = config.hyperparameters()
    common = {"gamma": hp["gamma"], "learning_rate": hp["learning_rate"], "seed": config.seed,
              "tensorboard_log": tb_dir, "device": device, "verbose": 0,
              "policy_kwargs": _policy_kwargs(hp)}
    if config.algo == "ppo":
        return PPO(AsymmetricPPOPolicy, venv, n_steps=hp["n_steps"], batch_size=hp["batch_size"],
                   n_epochs=hp["n_epochs"], gae_lambda=hp["gae_lambda"],
                   clip_range=hp["clip_range"], **common)
    return SAC(AsymmetricSACPolicy, venv, batch_size=hp["batch_size"],
               buffer_size=hp["buffer_size"], learning_starts=hp["learning_starts"], **common)


def _versions() -> dict[str, str]:
    import gymnasium
    import stable_baselines3
    import torch

    from recospec import __version__

    return {"recospec": __version__, "stable_baselines3": stable_baselines3.__version__,
            "torch": torch.__version__, "gymnasium": gymnasium.__version__,
            "python": platform.python_version()}


def train(config: TrainConfig, *, base: str = DEFAULT_BASE, env_fn: Callable | None = None,
          device: str = "cpu", stream=None, torch_threads: int | None = 1) -> Entry:
    """Train (or resume) one entry and write it into the library; returns the entry.

    ``base`` names the base-policy factory (``"module:callable"``, called with the unwrapped
    task env); ``env_fn`` replaces the Fetch task env (tests). ``torch_threads=1`` keeps two
    parallel runs from fighting over the two cores.
    """
    import torch

    from recospec.train.descriptors import compile_reward

    if torch_threads:
        torch.set_num_threads(torch_threads)
    library = PolicyLibrary(config.library)
    key = config.key
    if library.exists(key) and config.resume:
        return library.get(key)
    base_factory(base)  # a bad --base fails before a folder is made
    spec = load_task_spec(config.task, config.specs)
    reward = compile_reward(spec, config.task, config.failure, config.variant,
                            gamma=float(config.hyperparameters()["gamma"]))
    folder = library.make_folder(key)
    library.check_trusted(folder)  # never resume from, or write into, a folder others may write
    with lock.hold(folder, f"library entry {key.label()}"):
        return _train_locked(config, library, spec, reward, base=base, env_fn=env_fn,
                             device=device, stream=stream)


def run_record(config: TrainConfig, spec, reward, base: str) -> dict[str, Any]:
    """What a checkpoint must match to be resumed: the reward, the learner, its settings."""
    from recospec.compiler.fingerprint import spec_fingerprint

    return {"spec_fingerprint": spec_fingerprint(spec), "reward_fingerprint": reward.fingerprint,
            "algo": config.algo, "preset": config.preset,
            "hyperparameters": config.hyperparameters(),
            "residual_scales": {"xyz": config.xyz_scale, "gripper": config.gripper_scale},
            "episode_steps": config.episode_steps, "base_policy": base}


def check_resumable(recorded: dict[str, Any] | None, current: dict[str, Any], where: Path) -> None:
    """Refuse to resume a checkpoint made for another reward, learner or setting.

    Checkpoints written before this record existed carry none and are resumed as they are.
    """
    if not recorded:
        return
    changed = [f"{k}: checkpoint {json.dumps(recorded.get(k), sort_keys=True)}, now "
               f"{json.dumps(v, sort_keys=True)}"
               for k, v in current.items() if k in recorded and recorded[k] != v]
    if changed:
        raise UsageError(f"expected to resume the run the checkpoints in {where} were made by, "
                         f"found it changed ({'; '.join(changed)}): rerun with the settings it "
                         "was started with, or remove the folder to start over")


def _train_locked(config: TrainConfig, library: PolicyLibrary, spec, reward, *, base: str,
                  env_fn: Callable | None, device: str, stream) -> Entry:
    from stable_baselines3.common.callbacks import CallbackList
    from stable_baselines3.common.vec_env import DummyVecEnv

    from recospec.compiler.fingerprint import spec_fingerprint
    from recospec.train import checkpoint
    from recospec.train.callbacks import ProgressCallback, ResumableCheckpoint, RewardTermsCallback
    from recospec.train.descriptors import canonical_descriptor

    key = config.key
    folder = library.path(key)
    ckpt_dir = folder / "checkpoints"
    if library.exists(key):
        if config.resume:
            return library.get(key)
        raise UsageError(f"expected no entry {key.label()} in {library.root}, found one: "
                         "remove it, or pass --resume to keep it")
    last = checkpoint.latest(ckpt_dir)
    if last is not None and not config.resume:
        raise UsageError(f"expected a fresh run, found checkpoints of an unfinished run in "
                         f"{ckpt_dir}: pass --resume to continue it, or remove the folder")
    record = run_record(config, spec, reward, base)
    if last is not None:
        check_resumable(last.meta.get("run"), record, ckpt_dir)
    hp = config.hyperparameters()
    venv = DummyVecEnv([env_factory(config, spec, i, base, env_fn) for i in range(hp["n_envs"])])
    tb_dir = str(folder / "tb") if config.tensorboard else None
    started = time.time()
    wall_before = 0.0
    if last is not None:
        venv = _normalize(config, venv, hp)
        model = build_model(config, venv, tb_dir, device)
        try:  # rebuilt from our config, then filled with data only (train/safe_models.py, train/safe_resume.py)
            safe_resume.restore_checkpoint(last, model, venv, device=device)
        except RecoError as exc:
            raise LibraryError(f"expected a readable checkpoint in {last.path}, found {exc}; "
                               "remove that folder to resume from the one before it") from None
        model.num_timesteps = last.steps
        wall_before = float(last.meta.get("wall_s", 0.0))
        venv.seed(config.seed + last.steps)
    else:
        venv = _normalize(config, venv, hp)
        venv.seed(config.seed)
        model = build_model(config, venv, tb_dir, device)
    done = model.num_timesteps
    resumed_from = last.steps if last is not None else None

    def meta() -> dict[str, Any]:
        return {"config": config.to_json(), "seed": config.seed, "run": record,
                "wall_s": wall_before + time.time() - started, "resumed_from": resumed_from}

    ckpt = ResumableCheckpoint(ckpt_dir, config.checkpoint_every, meta, venv)
    callbacks = [RewardTermsCallback(), ckpt]
    if config.progress:
        callbacks.append(ProgressCallback(config.steps, key.label(),
                                          config.log_every or config.checkpoint_every, stream))
    remaining = max(0, config.steps - done)
    if remaining:
        model.learn(remaining, callback=CallbackList(callbacks), reset_num_timesteps=last is None,
                    tb_log_name=config.algo)
    wall = wall_before + time.time() - started
    # a remote base's round trips (recospec/vla/remote_base.py); None for a local base
    base_timing = [t for t in venv.env_method("base_timing") if t] or None
    safe_models.save_model(model, folder / "model.zip")
    safe_models.save_normalizer(venv, folder / safe_models.NORMALIZER)
    venv.close()
    entry = library.write(key, {
        "spec_fingerprint": spec_fingerprint(spec),
        "reward_fingerprint": reward.fingerprint,
        "reward_gamma": float(hp["gamma"]),
        "descriptor": canonical_descriptor(spec, config.task, config.failure),
        "learner": config.algo,
        "preset": config.preset,
        "hyperparameters": hp,
        "steps": int(model.num_timesteps),
        "episode_steps": config.episode_steps,
        "residual_scales": {"xyz": config.xyz_scale, "gripper": config.gripper_scale},
        "base_policy": base,
        "base_timing": base_timing,
        "resumed_from": resumed_from,
        "wall_s": round(wall, 1),
        "steps_per_s": round((model.num_timesteps - done) / max(1e-9, time.time() - started), 1),
        "versions": _versions(),
        "host": {"cpus": os.cpu_count(), "machine": platform.machine()},
        "evaluation": {},
    })
    shutil.rmtree(ckpt_dir, ignore_errors=True)
    return entry


def _normalize(config: TrainConfig, venv, hp: dict[str, Any]):
    from stable_baselines3.common.vec_env import VecNormalize

    # SAC's targets bootstrap from a replay buffer: normalize its observations only
    return VecNormalize(venv, norm_obs=True, norm_reward=config.algo == "ppo", gamma=hp["gamma"])
