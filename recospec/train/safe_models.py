"""Saving and loading what a library entry or a checkpoint holds, without running its code.

SB3's own loaders unpickle: ``VecNormalize.load`` a whole pickled object, ``Learner.load`` the
cloudpickled members of ``model.zip``'s ``data`` (spaces, schedules, the policy class), the
replay buffer a pickle too. A library copied from someone else would run their code. So here:

- **Weights**: ``model.zip`` is still what SB3 writes (SB3 can read it), but recospec reads
  only its ``*.pth`` members, bounded in size, with ``torch.load(weights_only=True)`` (tensors
  and plain containers, no code), and rebuilds the policy (or, to resume, the whole learner)
  from its own configuration: the learner, ``net_arch`` and the space sizes read off the
  weights' shapes. ``data`` is never deserialized.
- **Normalization statistics** (``vecnormalize.json``) and **RNG states** (``rng.json``) are
  JSON; the **replay buffer** (``replay_buffer.npz``) is arrays, read with declared sizes
  checked against the buffer they must fill (recospec.safeio.npz).
- Every file is written exclusively (a fresh random temporary, ``O_EXCL``), fsynced and renamed
  (recospec.safeio.write_atomic).

docs/security.md says which files are read and how.
"""

from __future__ import annotations

import io
import math
import os
import tempfile
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from recospec import safeio

TRUST_ENV = "RECOSPEC_TRUST_LIBRARY"


def trust_from_env() -> bool:
    """Whether the user trusts library entries another user owns or may write (docs/security.md)."""
    return os.environ.get(TRUST_ENV, "").strip().lower() in ("1", "true", "yes")

MAX_MODEL_BYTES = 2 * 1024 ** 3  # the paper's (4096, 1024, 128) networks, optimizers included
MAX_JSON_BYTES = 64 * 1024 ** 2
NORMALIZER = "vecnormalize.json"
RNG = "rng.json"
REPLAY = "replay_buffer.npz"


class ModelFileError(safeio.FileReadError):
    """A saved model, statistics or RNG file that is not what recospec writes."""


# ---- writing ----------------------------------------------------------------------------------


def atomic_target(path: Path, write) -> None:
    """Let ``write(tmp_path)`` fill an exclusive temporary beside ``path``, then rename it."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix, dir=path.parent)
    try:
        os.close(fd)
        write(tmp)
        fd = os.open(tmp, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def save_model(model, path: Path) -> None:
    atomic_target(Path(path), lambda tmp: model.save(tmp))


def save_normalizer(venv, path: Path) -> None:
    def stats(rms) -> dict:
        return {"mean": np.asarray(rms.mean, dtype=np.float64).tolist(),
                "var": np.asarray(rms.var, dtype=np.float64).tolist(), "count": float(rms.count)}

    obs = venv.obs_rms
    doc = {"format": "recospec.vecnormalize/1",
           "obs_rms": {k: stats(v) for k, v in obs.items()} if isinstance(obs, dict) else stats(obs),
           "ret_rms": stats(venv.ret_rms), "clip_obs": float(venv.clip_obs),
           "clip_reward": float(venv.clip_reward), "gamma": float(venv.gamma),
           "epsilon": float(venv.epsilon), "norm_obs": bool(venv.norm_obs),
           "norm_reward": bool(venv.norm_reward),
           "norm_obs_keys": list(venv.norm_obs_keys) if venv.norm_obs_keys else None}
    safeio.write_atomic(path, safeio.dumps_json(doc, indent=1) + "\n")


# ---- reading ----------------------------------------------------------------------------------


def read_json_object(path: Path, what: str, private: bool) -> dict:
    doc = safeio.read_json(path, limit=MAX_JSON_BYTES, what=what, private=private)
    if not isinstance(doc, dict):
        raise ModelFileError(f"expected {what} {path} to hold an object")
    return doc


def read_weights(path: Path, *, device: str = "cpu", private: bool = True,
                 names: tuple[str, ...] | None = None) -> dict[str, Any]:
    """The ``*.pth`` members of an SB3 ``model.zip`` (``"policy"``, ``"policy.optimizer"``, ...,
    ``"pytorch_variables"``), each loaded with ``torch.load(weights_only=True)``."""
    import torch

    data = safeio.read_bytes(path, limit=MAX_MODEL_BYTES, what="model", private=private)
    out: dict[str, Any] = {}
    total = 0
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as archive:
            for info in archive.infolist():
                if not info.filename.endswith(".pth"):
                    continue  # "data" (cloudpickle inside) is never read
                name = info.filename[:-4]
                if names is not None and name not in names:
                    continue
                if info.file_size > MAX_MODEL_BYTES:
                    raise ModelFileError(f"expected model members of at most {MAX_MODEL_BYTES} "
                                         f"bytes, found {info.filename} declaring {info.file_size}")
                total += info.file_size
                if total > MAX_MODEL_BYTES:
                    raise ModelFileError(f"expected model members of at most {MAX_MODEL_BYTES} "
                                         f"bytes in all in {path}, found more")
                with archive.open(info) as member:
                    raw = member.read(MAX_MODEL_BYTES + 1)
                out[name] = torch.load(io.BytesIO(raw), map_location=device, weights_only=True)
                _check_finite(out[name], f"{path}: {info.filename}")
    except safeio.FileReadError:
        raise
    except Exception as exc:  # noqa: BLE001 - zipfile, torch's weights-only unpickler, ...
        raise ModelFileError(f"expected an SB3 model.zip of weights at {path}, found "
                             f"{type(exc).__name__}: {str(exc)[:300]}") from None
    if "policy" not in out:
        raise ModelFileError(f"expected policy.pth in {path}, found none")
    return out


def _check_finite(value: Any, where: str, depth: int = 0) -> None:
    """Every tensor and float in a loaded ``.pth`` (weights, optimizer moments, learning rates,
    betas, eps) is finite: a NaN weight would otherwise surface as a NaN action much later."""
    import torch

    if depth > 32:
        raise ModelFileError(f"expected weights in {where}, found nesting deeper than 32")
    if isinstance(value, torch.Tensor):
        if (value.is_floating_point() or value.is_complex()) and value.numel() \
                and not bool(torch.isfinite(value).all()):
            raise ModelFileError(f"expected finite numbers in {where}, found NaN or infinity")
    elif isinstance(value, float):
        if not math.isfinite(value):
            raise ModelFileError(f"expected finite numbers in {where}, found {value}")
    elif isinstance(value, dict):
        for item in value.values():
            _check_finite(item, where, depth + 1)
    elif isinstance(value, (list, tuple)):
        for item in value:
            _check_finite(item, where, depth + 1)


MAX_SPACE_SIZE = 65536  # latent, state and action sizes read off the weights (as net_arch's widths)
_FIRST_LAYERS = {"ppo": "mlp_extractor.policy_net", "sac": "actor.latent_pi"}


def _dims(learner: str, state: dict) -> tuple[int, int, int]:
    """(latent, state, action) sizes read off the weights' shapes."""
    try:
        if learner == "ppo":
            latent = state["mlp_extractor.policy_net.0.weight"].shape[1]
            both = state["mlp_extractor.value_net.0.weight"].shape[1]
            action = state["action_net.weight"].shape[0]
        else:
            latent = state["actor.latent_pi.0.weight"].shape[1]
            action = state["actor.mu.weight"].shape[0]
            both = state["critic.qf0.0.weight"].shape[1] - action
    except (KeyError, AttributeError, IndexError, TypeError) as exc:
        raise ModelFileError(f"expected the weights of recospec's {learner} policy, found "
                             f"no {exc}") from None
    return int(latent), int(both - latent), int(action)


def spaces_for(learner: str, state: dict):
    """The observation and action spaces of recospec's residual env, sized from the weights."""
    from gymnasium import spaces

    latent, obs, action = _dims(learner, state)
    if min(latent, obs, action) < 1 or max(latent, obs, action) > MAX_SPACE_SIZE:
        raise ModelFileError(f"expected sizes in [1, {MAX_SPACE_SIZE}], found latent {latent}, "
                             f"state {obs}, action {action}")
    return (spaces.Dict({"latent": spaces.Box(-np.inf, np.inf, (latent,), np.float32),
                         "state": spaces.Box(-np.inf, np.inf, (obs,), np.float32)}),
            spaces.Box(-1.0, 1.0, (action,), np.float32))


def load_policy(path: Path, learner: str, net_arch, *, device: str = "cpu",
                private: bool = True):
    """recospec's asymmetric policy, built from its own classes, holding ``path``'s weights."""
    from torch import nn

    from recospec.train.policies import AsymmetricPPOPolicy, AsymmetricSACPolicy

    state = read_weights(path, device=device, private=private, names=("policy",))["policy"]
    if not isinstance(state, dict):
        raise ModelFileError(f"expected a state dict in {path}'s policy.pth")
    obs_space, act_space = spaces_for(learner, state)
    arch = [int(w) for w in net_arch]
    _check_arch(learner, arch, state, path)
    cls, key = (AsymmetricPPOPolicy, "vf") if learner == "ppo" else (AsymmetricSACPolicy, "qf")
    policy = cls(obs_space, act_space, lambda _: 0.0, net_arch={"pi": arch, key: arch},
                 activation_fn=nn.Tanh)
    try:
        policy.load_state_dict(state, strict=True)
    except (RuntimeError, ValueError) as exc:
        raise ModelFileError(f"expected weights matching net_arch {arch} in {path}, found "
                             f"{str(exc)[:300]}") from None
    policy.to(device)
    policy.set_training_mode(False)
    return policy


def _check_arch(learner: str, arch: list[int], state: dict, path: Path) -> None:
    """``net_arch`` (from meta.json) against the weights' own layer widths, before a policy of
    that size is allocated: a width of 10^7 in meta.json must not reach torch."""
    prefix = _FIRST_LAYERS[learner]
    widths = []
    for i in range(len(arch) + 1):
        weight = state.get(f"{prefix}.{2 * i}.weight")
        if weight is None:
            break
        widths.append(int(weight.shape[0]) if getattr(weight, "ndim", 0) == 2 else -1)
    if widths != arch:
        raise ModelFileError(f"expected weights with layers of net_arch {arch[:8]} in {path}, "
                             f"found {widths[:8]}")


#: the only pytorch_variables a recospec learner saves (SAC's entropy coefficient, learned or
#: fixed)
PYTORCH_VARIABLES = ("log_ent_coef", "ent_coef_tensor")


def restore_model(model, path: Path, *, device: str = "cpu", private: bool = True) -> None:
    """Load ``path``'s weights (and optimizer states, SAC's entropy coefficient) into a learner
    built fresh from recospec's configuration: the resume path, with nothing unpickled."""
    weights = read_weights(path, device=device, private=private)
    variables = weights.pop("pytorch_variables", None) or {}
    try:
        model.set_parameters(weights, exact_match=True, device=device)
        if not isinstance(variables, dict):
            raise TypeError(f"pytorch_variables is a {type(variables).__name__}, not a dict")
        for name, value in variables.items():
            if name not in PYTORCH_VARIABLES:
                raise ValueError(f"unexpected pytorch variable {str(name)[:60]!r} (expected one "
                                 f"of {', '.join(PYTORCH_VARIABLES)})")
            target = getattr(model, name, None)
            if value is None or target is None:
                continue
            if tuple(value.shape) != tuple(target.shape) or value.dtype != target.dtype:
                raise ValueError(f"{name} of shape {tuple(value.shape)} ({value.dtype}), "
                                 f"expected {tuple(target.shape)} ({target.dtype})")
            target.data = value.data
    except (RuntimeError, ValueError, TypeError, KeyError, AttributeError) as exc:
        raise ModelFileError(f"expected a checkpoint of this run's learner at {path}, found "
                             f"{str(exc)[:300]}") from None


class FrozenNormalizer:
    """The observation half of VecNormalize, from its JSON statistics; never updated."""

    def __init__(self, doc: dict, where: str):
        try:
            self.norm_obs = bool(doc["norm_obs"])
            self.keys = list(doc.get("norm_obs_keys") or [])
            self.epsilon = float(doc["epsilon"])
            self.clip = float(doc["clip_obs"])
            rms = doc["obs_rms"]
            self.stats = {k: (np.asarray(rms[k]["mean"], dtype=np.float64),
                              np.asarray(rms[k]["var"], dtype=np.float64)) for k in self.keys}
        except (KeyError, TypeError, ValueError) as exc:
            raise ModelFileError(f"expected normalization statistics in {where}, found "
                                 f"{type(exc).__name__}: {exc}") from None
        for k, (mean, var) in self.stats.items():
            if mean.shape != var.shape or mean.ndim != 1 or not np.all(np.isfinite(mean)) \
                    or not np.all(np.isfinite(var)) or np.any(var < 0):
                raise ModelFileError(f"expected a finite mean and a finite, non-negative var of "
                                     f"one shape for {k} in {where}")
        if not (math.isfinite(self.epsilon) and self.epsilon > 0
                and math.isfinite(self.clip) and self.clip > 0):
            raise ModelFileError(f"expected epsilon > 0 and clip_obs > 0 in {where}, found "
                                 f"{self.epsilon} and {self.clip}")
        self.where = where

    def check_space(self, space) -> None:
        """The statistics fit the policy's observation space (its keys and their shapes)."""
        for k, (mean, _) in self.stats.items():
            sub = space.spaces.get(k) if hasattr(space, "spaces") else None
            if sub is None or tuple(sub.shape) != mean.shape:
                raise ModelFileError(f"expected statistics of shape "
                                     f"{None if sub is None else tuple(sub.shape)} for {k} in "
                                     f"{self.where}, found {mean.shape}")

    def normalize_obs(self, obs: dict) -> dict:
        if not self.norm_obs:
            return obs
        out = dict(obs)
        for key in self.keys:
            mean, var = self.stats[key]
            out[key] = np.clip((obs[key] - mean) / np.sqrt(var + self.epsilon),
                               -self.clip, self.clip).astype(np.float32)
        return out


def load_normalizer(path: Path, *, private: bool = True) -> FrozenNormalizer | None:
    if not path.is_file():
        return None
    return FrozenNormalizer(read_json_object(path, "normalization statistics", private), str(path))


def restore_normalizer(venv, path: Path, *, private: bool = True) -> None:
    """Copy ``path``'s statistics into a fresh VecNormalize of the same run."""
    doc = read_json_object(path, "normalization statistics", private)

    def fill(rms, stats: dict, what: str) -> None:
        mean = np.asarray(stats["mean"], dtype=np.float64)
        var = np.asarray(stats["var"], dtype=np.float64)
        count = float(stats["count"])
        if mean.shape != np.shape(rms.mean) or var.shape != np.shape(rms.var):
            raise ModelFileError(f"expected {what} statistics of shape {np.shape(rms.mean)} in "
                                 f"{path}, found {mean.shape}")
        if not (np.all(np.isfinite(mean)) and np.all(np.isfinite(var)) and np.all(var >= 0)
                and math.isfinite(count) and count > 0):
            raise ModelFileError(f"expected a finite mean, a finite non-negative var and a count "
                                 f"> 0 for {what} in {path}")
        rms.mean, rms.var, rms.count = mean, var, count

    try:
        if isinstance(venv.obs_rms, dict):
            for key, rms in venv.obs_rms.items():
                fill(rms, doc["obs_rms"][key], key)
        else:
            fill(venv.obs_rms, doc["obs_rms"], "observation")
        fill(venv.ret_rms, doc["ret_rms"], "return")
    except (KeyError, TypeError, ValueError) as exc:
        raise ModelFileError(f"expected normalization statistics in {path}, found "
                             f"{type(exc).__name__}: {exc}") from None
