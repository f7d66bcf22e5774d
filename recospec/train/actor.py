"""A frozen residual actor loaded from the library: latent h_t in, residual a_r out.

At deployment the actor sees only the base policy's latent (the paper's asymmetric design); the
critic's simulator state is not needed, so :meth:`ResidualActor.act` feeds zeros in its place
(the actor's features extractor never reads it; tests/train check that it does not matter).
Observations are normalized with the training run's frozen VecNormalize statistics
(``vecnormalize.json``). Nothing is unpickled (recospec/train/safe_models.py).
"""

from __future__ import annotations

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
        """The entry's actor, rebuilt from recospec's own policy classes and filled with the
        weights of ``model.zip`` (read with ``torch.load(weights_only=True)``; the zip's
        pickled members are never read) and the statistics of ``vecnormalize.json``."""
        from recospec.errors import RecoError
        from recospec.train import safe_models, safe_resume

        model_path = entry.path / "model.zip"
        learner = entry.meta.get("learner")
        net_arch = (entry.meta.get("hyperparameters") or {}).get("net_arch")
        if learner not in LEARNERS or not model_path.is_file():
            raise LibraryError(f"expected model.zip and a learner in {sorted(LEARNERS)} in "
                               f"{entry.path}, found {learner!r}")
        if not isinstance(net_arch, list) or not 1 <= len(net_arch) <= 16 \
                or not all(type(w) is int and 1 <= w <= 65536 for w in net_arch):
            raise LibraryError(f"expected hyperparameters.net_arch as a list of 1 to 16 widths "
                               f"(1-65536) in {entry.path / 'meta.json'}, found "
                               f"{str(net_arch)[:60]!r}")
        from recospec.train.residual import DEFAULT_SCALE, ResidualScales

        private = not entry.trusted
        try:
            safe_resume.refuse_legacy(entry.path, ("vecnormalize",)
                                      if (entry.path / safe_models.NORMALIZER).is_file() else ())
            model = safe_models.load_policy(model_path, learner, net_arch, device=device,
                                            private=private)
            normalizer = safe_models.load_normalizer(entry.path / safe_models.NORMALIZER,
                                                     private=private)
            if normalizer is not None:
                normalizer.check_space(model.observation_space)
        except RecoError as exc:
            raise LibraryError(f"expected a readable model.zip and {safe_models.NORMALIZER} in "
                               f"{entry.path}, found: {exc}; retrain the entry") from None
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


def load_actor(library: PolicyLibrary, key: EntryKey, spec, *, device: str = "cpu") -> ResidualActor:
    """The entry's frozen residual actor, after checking its fingerprints against ``spec``."""
    entry = library.get(key)
    library.verify(entry, spec)
    return ResidualActor.from_entry(entry, device=device)
