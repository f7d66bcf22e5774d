"""Checkpoints that survive a kill: written whole into a temporary folder, then renamed.

A checkpoint folder ``ckpt-<steps>`` holds the SB3 model (``model.zip``), the VecNormalize
statistics (``vecnormalize.pkl``), SAC's replay buffer (``replay_buffer.pkl``), the RNG states
(``rng.pkl``) and, written last, ``checkpoint.json`` (step count, seed, episodes). The folder
is assembled as ``.tmp-ckpt-<steps>`` and renamed into place, one atomic ``rename`` on POSIX, so
a run killed at any instant leaves either the previous checkpoints or the new one complete,
never a half-written one. :func:`latest` ignores folders without ``checkpoint.json``.
"""

from __future__ import annotations

import json
import os
import pickle
import random
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

KEEP = 2
MARKER = "checkpoint.json"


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
        return self.path / "vecnormalize.pkl"

    @property
    def replay_buffer(self) -> Path:
        return self.path / "replay_buffer.pkl"


def rng_state() -> dict[str, Any]:
    import torch

    return {"python": random.getstate(), "numpy": np.random.get_state(),
            "torch": torch.get_rng_state()}


def restore_rng(state: dict[str, Any]) -> None:
    import torch

    random.setstate(state["python"])
    np.random.set_state(state["numpy"])
    torch.set_rng_state(state["torch"])


def write_json_atomic(path: Path, data: Any) -> None:
    """Write JSON next to ``path`` and rename it over: readers never see half a file."""
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_text(json.dumps(data, indent=2, sort_keys=True, default=str) + "\n")
    os.replace(tmp, path)


def save(folder: Path, model, venv, steps: int, meta: dict[str, Any]) -> Checkpoint:
    """Save a complete checkpoint under ``folder`` and prune all but the newest ``KEEP``."""
    folder.mkdir(parents=True, exist_ok=True)
    name = f"ckpt-{steps:010d}"
    tmp = folder / f".tmp-{name}-{os.getpid()}"
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir()
    model.save(tmp / "model.zip")
    if venv is not None and hasattr(venv, "obs_rms"):
        venv.save(str(tmp / "vecnormalize.pkl"))
    if hasattr(model, "replay_buffer") and model.replay_buffer is not None:
        model.save_replay_buffer(tmp / "replay_buffer.pkl")
    with open(tmp / "rng.pkl", "wb") as f:
        pickle.dump(rng_state(), f)
    full = {**meta, "steps": int(steps)}
    (tmp / MARKER).write_text(json.dumps(full, indent=2, sort_keys=True, default=str) + "\n")
    final = folder / name
    if final.exists():
        shutil.rmtree(final)
    os.rename(tmp, final)
    for old in all_checkpoints(folder)[:-KEEP]:
        shutil.rmtree(old.path, ignore_errors=True)
    return Checkpoint(final, int(steps), full)


def all_checkpoints(folder: Path) -> list[Checkpoint]:
    """Complete checkpoints under ``folder``, oldest first."""
    found = []
    if not folder.is_dir():
        return found
    for path in folder.iterdir():
        marker = path / MARKER
        if not path.name.startswith("ckpt-") or not marker.is_file():
            continue
        try:
            meta = json.loads(marker.read_text())
        except (OSError, ValueError):
            continue
        found.append(Checkpoint(path, int(meta.get("steps", 0)), meta))
    return sorted(found, key=lambda c: c.steps)


def latest(folder: Path) -> Checkpoint | None:
    found = all_checkpoints(folder)
    return found[-1] if found else None


def load_rng(ckpt: Checkpoint) -> None:
    path = ckpt.path / "rng.pkl"
    if path.is_file():
        with open(path, "rb") as f:
            restore_rng(pickle.load(f))
