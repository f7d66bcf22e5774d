"""The policy library on disk: one folder per (task, failure, variant, seed).

``<root>/<task>/<failure>/<variant>/seed-<seed>/`` holds the frozen residual actor
(``model.zip`` and ``vecnormalize.json``), the training checkpoints (``checkpoints/``), the
TensorBoard logs (``tb/``) and ``meta.json``, written last and atomically: an entry without
``meta.json`` is a run in progress (or an interrupted one, resumable with ``--resume``).

``meta.json`` records the spec's fingerprint (:func:`recospec.compiler.spec_fingerprint`) and
the compiled reward's, the descriptor, the learner and its hyperparameters, the steps, the
residual scales and the evaluation results. :meth:`PolicyLibrary.load` refuses an entry whose
fingerprints do not match the spec it is loaded against (:class:`FingerprintMismatch`): a
policy trained on another reward is not a recovery policy for this one.

**Whose entries are read** (docs/security.md): an entry is read only when it and every folder
from the library's root down to it belong to the user and are writable by no one else, and
its files are opened without following a final symlink and checked on the open descriptor
(recospec.safeio). A library from someone else is refused unless trusted explicitly:
``--trust-library`` or ``RECOSPEC_TRUST_LIBRARY=1``. Even then nothing in it is unpickled
(recospec/train/safe_models.py).
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from recospec import safeio
from recospec.errors import RecoError
from recospec.train.checkpoint import write_json_atomic
from recospec.train.config import EntryKey
from recospec.train.safe_models import TRUST_ENV, trust_from_env

META = "meta.json"
META_MAX_BYTES = 16 * 1024 * 1024


class LibraryError(RecoError):
    """A library entry that is missing, incomplete or unreadable."""


class FingerprintMismatch(LibraryError):
    """An entry trained on a different spec or reward than the one it is loaded against."""


class UntrustedEntry(LibraryError):
    """An entry another user owns or may write, read without ``--trust-library``."""


# meta.json fields recospec reads, and the types they must have (others are kept as written)
_FIELD_TYPES = {
    "task": str, "failure": str, "variant": str, "learner": str, "spec_fingerprint": str,
    "reward_fingerprint": str, "base_policy": str, "preset": str, "evaluation": dict,
    "residual_scales": dict, "hyperparameters": dict, "descriptor": dict,
}


def _check_meta(meta, where: Path) -> dict:
    if not isinstance(meta, dict):
        raise LibraryError(f"expected {META} in {where} to hold an object, found "
                           f"{type(meta).__name__}")
    for name, kind in _FIELD_TYPES.items():
        if name in meta and not isinstance(meta[name], kind):
            raise LibraryError(f"expected {META} field {name!r} in {where} to be a "
                               f"{kind.__name__}, found {type(meta[name]).__name__}")
    for name in ("seed", "steps", "episode_steps"):
        value = meta.get(name, 0)
        if type(value) is not int or (name != "seed" and value < 0):
            raise LibraryError(f"expected {META} field {name!r} in {where} to be a "
                               f"{'non-negative ' if name != 'seed' else ''}integer, found "
                               f"{str(value)[:40]!r}")
    if "reward_gamma" in meta:
        gamma = meta["reward_gamma"]
        if type(gamma) not in (int, float) or not 0.0 <= gamma <= 1.0:
            raise LibraryError(f"expected {META} field 'reward_gamma' in {where} in [0, 1], "
                               f"found {str(gamma)[:40]!r}")
    for name, value in (meta.get("residual_scales") or {}).items():
        if type(value) not in (int, float) or not math.isfinite(value) or value <= 0:
            raise LibraryError(f"expected residual_scales.{name} in {where} to be a positive "
                               f"number, found {str(value)[:40]!r}")
    for name, value in (meta.get("evaluation") or {}).items():
        if not isinstance(value, dict):
            raise LibraryError(f"expected evaluation {str(name)[:40]!r} in {where} to be an "
                               "object")
        for field, (low, high) in _EVALUATION_RANGES.items():
            number = value.get(field, low)
            if type(number) not in (int, float) or not math.isfinite(number) \
                    or not low <= number <= high:
                raise LibraryError(f"expected evaluation {str(name)[:40]!r} field {field!r} in "
                                   f"{where} to be a number in [{low:g}, {high:g}], found "
                                   f"{str(number)[:40]!r}")
    return meta


# the evaluation results recospec shows (library ls) and the range each must be in
_EVALUATION_RANGES = {"success_rate": (0.0, 1.0), "qscore": (0.0, math.inf),
                      "active_fraction": (0.0, 1.0), "trials": (0, math.inf)}


@dataclass(frozen=True)
class Entry:
    key: EntryKey
    path: Path
    meta: dict[str, Any]
    trusted: bool = False  # read under --trust-library: ownership checks were waived

    @property
    def learner(self) -> str:
        return str(self.meta.get("learner", "?"))

    @property
    def steps(self) -> int:
        return int(self.meta.get("steps", 0))


class PolicyLibrary:
    """Entries under ``root``, indexed by :class:`~recospec.train.config.EntryKey`."""

    def __init__(self, root: str | Path, *, trust: bool | None = None):
        self.root = Path(root)
        self.trust = trust_from_env() if trust is None else bool(trust)

    def check_trusted(self, path: Path) -> None:
        """Refuse ``path`` unless it and every folder from the root down to it are the user's
        own and writable by no one else (skipped under ``--trust-library``)."""
        if self.trust:
            return
        try:
            rel = path.relative_to(self.root)
        except ValueError:
            rel = Path(path.name)
        folder = self.root
        try:
            safeio.check_folder(folder, "library folder")
            for part in rel.parts:
                folder = folder / part
                safeio.check_folder(folder, "library folder")
        except safeio.UntrustedFileError as exc:
            raise UntrustedEntry(f"{exc}; pass --trust-library (or set {TRUST_ENV}=1) to read "
                                 "a library you trust that someone else wrote") from None
        except safeio.FileReadError as exc:
            raise LibraryError(str(exc)) from None

    def path(self, key: EntryKey) -> Path:
        return self.root / key.relpath()

    def make_folder(self, key: EntryKey) -> Path:
        """The entry's folder, created; a library that is not a writable folder is our error."""
        path = self.path(key)
        try:
            path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            why = (exc.strerror or type(exc).__name__).lower()
            raise LibraryError(f"expected a writable library folder at {self.root}, found "
                               f"{why} ({exc.filename or path})") from None
        return path

    def exists(self, key: EntryKey) -> bool:
        return (self.path(key) / META).is_file()

    def entries(self) -> Iterator[Entry]:
        """Every complete, readable entry, sorted by key (:meth:`unreadable` lists the rest)."""
        found = []
        for meta_path in self._metas():
            try:
                found.append(self._read(meta_path.parent))
            except LibraryError:
                continue
        yield from sorted(found, key=lambda e: (e.key.task, e.key.failure, e.key.variant,
                                                e.key.seed))

    def unreadable(self) -> list[tuple[Path, str]]:
        """Entry folders whose ``meta.json`` cannot be read, with why: shown, never skipped silently."""
        out = []
        for meta_path in self._metas():
            try:
                self._read(meta_path.parent)
            except LibraryError as exc:
                out.append((meta_path.parent, str(exc)))
        return out

    def _metas(self) -> list[Path]:
        if not self.root.is_dir():
            return []
        return sorted(self.root.glob(f"*/*/*/seed-*/{META}"))

    def running(self) -> list[Path]:
        """Entry folders a live process is training now (it holds their lock)."""
        from recospec.train import lock

        if not self.root.is_dir():
            return []
        return sorted(p.parent for p in self.root.glob(f"*/*/*/seed-*/{lock.LOCK}")
                      if lock.busy(p.parent))

    def in_progress(self) -> list[Path]:
        """Entry folders with checkpoints but no ``meta.json`` (running or interrupted)."""
        if not self.root.is_dir():
            return []
        return sorted(p.parent for p in self.root.glob("*/*/*/seed-*/checkpoints")
                      if not (p.parent / META).is_file())

    def get(self, key: EntryKey) -> Entry:
        path = self.path(key)
        if not (path / META).is_file():
            raise LibraryError(
                f"expected a trained entry {key.label()} in {self.root}, found "
                f"{'an unfinished run (resume it with --resume)' if path.exists() else 'none'}"
            )
        return self._read(path)

    def _read(self, path: Path) -> Entry:
        self.check_trusted(path)
        try:
            meta = safeio.read_json(path / META, limit=META_MAX_BYTES, what=META,
                                    private=not self.trust)
        except safeio.UntrustedFileError as exc:
            raise UntrustedEntry(f"{exc}; pass --trust-library (or set {TRUST_ENV}=1) to read "
                                 "a library you trust that someone else wrote") from None
        except (safeio.FileReadError, safeio.JSONInputError) as exc:
            raise LibraryError(f"expected a readable {META} in {path}, found: {exc}") from None
        _check_meta(meta, path)
        try:
            key = EntryKey(meta["task"], meta["failure"], meta["variant"], meta["seed"])
        except (KeyError, TypeError, ValueError, RecoError) as exc:
            raise LibraryError(f"expected task, failure, variant and seed in {path / META}, "
                               f"found {type(exc).__name__}: {exc}") from None
        if os.path.normpath(self.path(key)) != os.path.normpath(path):
            raise LibraryError(f"expected {path / META} to describe the entry of its own folder, "
                               f"found {key.label()[:200]!r}")
        return Entry(key, path, meta, self.trust)

    def write(self, key: EntryKey, meta: dict[str, Any]) -> Entry:
        path = self.path(key)
        path.mkdir(parents=True, exist_ok=True)
        full = {**meta, "task": key.task, "failure": key.failure, "variant": key.variant,
                "seed": key.seed}
        write_json_atomic(path / META, full)
        return Entry(key, path, full)

    def record_evaluation(self, key: EntryKey, name: str, results: dict[str, Any]) -> Entry:
        """Add evaluation results under ``meta["evaluation"][name]`` (under the entry's lock, so
        two evaluations recording at once both keep their results)."""
        from recospec.train import lock

        with lock.hold(self.path(key), f"library entry {key.label()}", wait=True):
            entry = self.get(key)
            meta = dict(entry.meta)
            meta.setdefault("evaluation", {})[name] = results
            return self.write(key, meta)

    def verify(self, entry: Entry, spec) -> None:
        """Raise :class:`FingerprintMismatch` unless ``entry`` was trained on ``spec``'s reward."""
        from recospec.compiler.fingerprint import spec_fingerprint
        from recospec.train.descriptors import compile_reward

        problems = []
        current = spec_fingerprint(spec)
        if entry.meta.get("spec_fingerprint") != current:
            problems.append(f"spec fingerprint: expected {current[:16]}..., found "
                            f"{str(entry.meta.get('spec_fingerprint'))[:16]}...")
        if not problems:
            reward = compile_reward(spec, entry.key.task, entry.key.failure, entry.key.variant,
                                    descriptor=entry.meta.get("descriptor"),
                                    gamma=float(entry.meta.get("reward_gamma", 0.99)))
            if entry.meta.get("reward_fingerprint") != reward.fingerprint:
                problems.append(f"reward fingerprint: expected {reward.fingerprint}, found "
                                f"{entry.meta.get('reward_fingerprint')}")
        if problems:
            raise FingerprintMismatch(
                f"refusing library entry {entry.key.label()} ({entry.path}): it was trained on a "
                f"different spec or reward than the current one ({'; '.join(problems)}); "
                "retrain it against the current spec"
            )
