"""A frozen residual actor loaded from the library: latent h_t in, residual a_r out.

At deployment the actor sees only the base policy's latent (the paper's asymmetric design); the
critic's simulator state is not needed, so :meth:`ResidualActor.act` feeds zeros in its place
(the actor's features extractor never reads it; tests/train check that it does not matter).
Observations are normalized with the training run's frozen VecNormalize statistics.
"""

from __future__ import annotations

import pickle
import zipfile
from pathlib import Path

import numpy as np

from recospec.train.config import EntryKey
from recospec.train.library import Entry, LibraryError, PolicyLibrary

LEARNERS = {"ppo": "stable_baselines3:PPO", "sac": "stable_baselines3:SAC"}


def learner_class(name: str):
    import importlib

    module, attr = LEARNERS[name].split(":")
    return getattr(importlib.import_module(module), attr)


class ResidualActor:
    """``act(latent) -> a_r`` (deterministic: the mean action), clipped to [-1, 1]."""

    def __init__(self, model, normalizer=None, label: str = "", scales=None, learner: str = ""):
        from recospec.train.residual import ResidualScales

        self.model = model
        self.normalizer = normalizer
        self.label = label
        self.learner = learner
        self.scales = scales or ResidualScales.for_space(model.action_space)
        space = model.observation_space
        self._state_zeros = np.zeros(space["state"].shape, dtype=np.float32)
        self._latent_shape = tuple(space["latent"].shape)

    @classmethod
    def from_entry(cls, entry: Entry, *, device: str = "cpu") -> ResidualActor:
        model_path = entry.path / "model.zip"
        learner = entry.meta.get("learner")
        if learner not in LEARNERS or not model_path.is_file():
            raise LibraryError(f"expected model.zip and a learner in {sorted(LEARNERS)} in "
                               f"{entry.path}, found {learner!r}")
        from recospec.train.residual import DEFAULT_SCALE, ResidualScales

        try:
            model = learner_class(learner).load(model_path, device=device)
            normalizer = load_normalizer(entry.path / "vecnormalize.pkl")
        except (OSError, EOFError, ValueError, KeyError, AttributeError, zipfile.BadZipFile,
                pickle.UnpicklingError) as exc:
            raise LibraryError(f"expected a readable model.zip and vecnormalize.pkl in "
                               f"{entry.path}, found {type(exc).__name__}: {exc}; retrain the "
                               "entry") from None
        sc = entry.meta.get("residual_scales") or {}
        # every entry records its scales; 2.0 was the gripper default before 0.5
        scales = ResidualScales.for_space(model.action_space, float(sc.get("xyz", DEFAULT_SCALE)),
                                          float(sc.get("gripper", 2.0)))
        return cls(model, normalizer, entry.key.label(), scales, learner)

    def act(self, latent: np.ndarray) -> np.ndarray:
        latent = np.asarray(latent, dtype=np.float32).ravel()
        if latent.shape != self._latent_shape:
            raise LibraryError(f"expected a base latent of shape {self._latent_shape} for policy "
                               f"{self.label}, found {latent.shape}: it was trained behind "
                               "another base policy")
        obs = {"latent": latent, "state": self._state_zeros}
        if self.normalizer is not None:
            obs = self.normalizer.normalize_obs(obs)
        action, _ = self.model.predict(obs, deterministic=True)
        return np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)


def load_normalizer(path: Path):
    """The frozen VecNormalize of a run (unpickled without its venv: only its statistics)."""
    if not path.is_file():
        return None
    with open(path, "rb") as f:
        norm = pickle.load(f)
    norm.training = False
    return norm


def load_actor(library: PolicyLibrary, key: EntryKey, spec, *, device: str = "cpu") -> ResidualActor:
    """The entry's frozen residual actor, after checking its fingerprints against ``spec``."""
    entry = library.get(key)
    library.verify(entry, spec)
    return ResidualActor.from_entry(entry, device=device)
