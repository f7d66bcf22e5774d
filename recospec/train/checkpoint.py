"""Checkpoints that survive a kill: written whole into a private temporary folder, then renamed.

A checkpoint folder ``ckpt-<steps>`` holds the SB3 model (``model.zip``, of which only the
weights are ever read back), the VecNormalize statistics (``vecnormalize.json``), SAC's replay
buffer (``replay_buffer.npz``), the RNG states (``rng.json``) and, written last,
``checkpoint.json`` (step count, seed, episodes). Nothing in it is a pickle
(recospec/train/safe_models.py). The folder is assembled in a fresh ``mkdtemp`` folder (random
name, mode 0700: nobody can plant a file or a link in it) and renamed into place, one atomic
``rename`` on POSIX, so a run killed at any instant leaves either the previous checkpoints or
the new one complete, never a half-written one. :func:`latest` ignores folders without
``checkpoint.json``.
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from recospec import safeio
from recospec.train import safe_models, safe_resume

KEEP = 2
MARKER = "checkpoint.json"
MAX_MARKER_BYTES = 16 * 1024 * 1024


@dataclass(frozen=True)
class Checkpoint:
    path: Path
    steps: int
    meta: dict[str, Any]

    @property
    def model(self) -> Path:
        return self.path / "model.zip"

    @property
    def vecnormalize(self) -> Path:
        return self.path / safe_models.NORMALIZER

    @property
    def replay_buffer(self) -> Path:
        return self.path / safe_models.REPLAY

    @property
    def rng(self) -> Path:
        return self.path / safe_models.RNG


def write_json_atomic(path: Path, data: Any) -> None:
    """Write JSON over ``path`` through an exclusive, fsynced temporary: readers never see half
    a file, and no planted link is ever written through. NaN and infinity are refused."""
    safeio.write_atomic(path, safeio.dumps_json(data, indent=2, sort_keys=True, default=str)
                        + "\n")


def save(folder: Path, model, venv, steps: int, meta: dict[str, Any]) -> Checkpoint:
    """Save a complete checkpoint under ``folder`` and prune all but the newest ``KEEP``."""
    folder.mkdir(parents=True, exist_ok=True)
    name = f"ckpt-{steps:010d}"
    tmp = Path(tempfile.mkdtemp(prefix=f".tmp-{name}-", dir=folder))
    try:
        safe_models.save_model(model, tmp / "model.zip")
        if venv is not None and hasattr(venv, "obs_rms"):
            safe_models.save_normalizer(venv, tmp / safe_models.NORMALIZER)
        if getattr(model, "replay_buffer", None) is not None:
            safe_resume.save_replay_buffer(model, tmp / safe_models.REPLAY)
        safe_resume.save_rng(tmp / safe_models.RNG)
        full = {**meta, "steps": int(steps)}
        write_json_atomic(tmp / MARKER, full)
        os.chmod(tmp, 0o755 & ~safeio.umask())
        final = folder / name
        if final.is_symlink() or final.is_file():
            final.unlink()
        elif final.exists():
            shutil.rmtree(final)
        os.rename(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    for old in all_checkpoints(folder)[:-KEEP]:
        shutil.rmtree(old.path, ignore_errors=True)
    return Checkpoint(final, int(steps), full)


def _well_formed(meta: Any) -> bool:
    """A marker as :func:`save` writes it: ``steps`` a count, ``wall_s`` finite seconds, ``run``
    the run record (resume compares it with the current run's)."""
    if not isinstance(meta, dict):
        return False
    steps, wall, run = meta.get("steps", 0), meta.get("wall_s", 0.0), meta.get("run")
    return (type(steps) is int and steps >= 0
            and type(wall) in (int, float) and math.isfinite(wall) and wall >= 0
            and (run is None or isinstance(run, dict)))


def all_checkpoints(folder: Path) -> list[Checkpoint]:
    """Complete checkpoints under ``folder``, oldest first (unreadable markers are skipped)."""
    found = []
    if not folder.is_dir():
        return found
    private = not safe_models.trust_from_env()
    for path in folder.iterdir():
        marker = path / MARKER
        if not path.name.startswith("ckpt-") or path.is_symlink():
            continue
        try:
            meta = safeio.read_json(marker, limit=MAX_MARKER_BYTES, what="checkpoint marker",
                                    private=private)
            if not _well_formed(meta):
                continue
            steps = meta.get("steps", 0)
        except (safeio.FileReadError, safeio.JSONInputError):
            continue
        found.append(Checkpoint(path, steps, meta))
    return sorted(found, key=lambda c: c.steps)


def latest(folder: Path) -> Checkpoint | None:
    found = all_checkpoints(folder)
    return found[-1] if found else None


def load_rng(ckpt: Checkpoint, *, private: bool = True) -> None:
    if ckpt.rng.is_file():
        safe_resume.load_rng(ckpt.rng, private=private)
