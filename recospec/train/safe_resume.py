"""What a checkpoint holds besides the weights and statistics: RNG states and the replay buffer.

Split from :mod:`recospec.train.safe_models` (the weights and the normalization statistics),
under the same rules: JSON and ``.npz`` arrays only, read through :mod:`recospec.safeio` with
their sizes and shapes checked against what they must fill, written atomically; nothing is
unpickled. :func:`restore_checkpoint` puts a whole checkpoint folder back into a learner and a
VecNormalize built fresh from recospec's configuration (docs/security.md).
"""

from __future__ import annotations

import random
from pathlib import Path

import numpy as np

from recospec import safeio
from recospec.train.safe_models import (
    NORMALIZER,
    REPLAY,
    RNG,
    ModelFileError,
    atomic_target,
    read_json_object,
    restore_model,
    restore_normalizer,
    trust_from_env,
)


def save_rng(path: Path) -> None:
    import torch

    version, mt, gauss = random.getstate()
    name, keys, pos, has_gauss, cached = np.random.get_state()
    doc = {"format": "recospec.rng/1", "python": [version, list(mt), gauss],
           "numpy": [name, np.asarray(keys).tolist(), int(pos), int(has_gauss), float(cached)],
           "torch": torch.get_rng_state().tolist()}
    safeio.write_atomic(path, safeio.dumps_json(doc))


def buffer_arrays(buf) -> dict[str, np.ndarray]:
    """A replay buffer's arrays by the names the ``.npz`` stores them under (dict observations
    as ``observations/<key>``): what is written, and what a read must fill exactly."""
    arrays = {"actions": buf.actions, "rewards": buf.rewards, "dones": buf.dones,
              "timeouts": buf.timeouts}
    for name in ("observations", "next_observations"):
        value = getattr(buf, name)
        if isinstance(value, dict):
            arrays.update({f"{name}/{k}": v for k, v in value.items()})
        else:
            arrays[name] = value
    return arrays


def save_replay_buffer(model, path: Path) -> None:
    buf = model.replay_buffer
    arrays = {"pos": np.asarray(buf.pos), "full": np.asarray(buf.full), **buffer_arrays(buf)}
    atomic_target(Path(path), lambda tmp: np.savez(tmp, **arrays))


def load_rng(path: Path, *, private: bool = True) -> None:
    import torch

    doc = read_json_object(path, "RNG states", private)
    try:
        version, mt, gauss = doc["python"]
        random.setstate((int(version), tuple(int(x) for x in mt), gauss))
        name, keys, pos, has_gauss, cached = doc["numpy"]
        np.random.set_state((str(name), np.asarray(keys, dtype=np.uint32), int(pos),
                             int(has_gauss), float(cached)))
        torch.set_rng_state(torch.tensor(doc["torch"], dtype=torch.uint8))
    except (KeyError, TypeError, ValueError, RuntimeError, OverflowError) as exc:
        raise ModelFileError(f"expected RNG states in {path}, found {type(exc).__name__}: "
                             f"{exc}") from None


def load_replay_buffer(model, path: Path, *, private: bool = True) -> None:
    """Fill ``model``'s (fresh) replay buffer from ``path``: each array must have exactly the
    shape and dtype of the buffer it fills, checked before it is read."""
    from recospec.safeio.npz import load_npz

    buf = model.replay_buffer
    expected = buffer_arrays(buf)
    total = sum(a.nbytes for a in expected.values()) + 1024
    arrays = load_npz(path, limit=total + 1024 * 1024, member_limit=max(a.nbytes for a in
                      expected.values()) + 64, total_limit=total, what="replay buffer",
                      private=private)
    for name, target in expected.items():
        got = arrays.get(name)
        if got is None or got.shape != target.shape or got.dtype != target.dtype:
            raise ModelFileError(f"expected {name} of shape {target.shape} and dtype "
                                 f"{target.dtype} in {path}, found "
                                 f"{None if got is None else (got.shape, got.dtype)}")
        if got.dtype.kind == "f" and not np.all(np.isfinite(got)):
            raise ModelFileError(f"expected finite {name} in {path}, found NaN or infinity")
        target[...] = got
    try:
        buf.pos = int(arrays["pos"])
        buf.full = bool(arrays["full"])
    except (KeyError, TypeError, ValueError) as exc:
        raise ModelFileError(f"expected the buffer's position in {path}, found {exc}") from None
    if not 0 <= buf.pos < buf.buffer_size:
        raise ModelFileError(f"expected a buffer position in [0, {buf.buffer_size}), found {buf.pos}")


LEGACY = ("vecnormalize.pkl", "replay_buffer.pkl", "rng.pkl")


def refuse_legacy(folder: Path, present: tuple[str, ...]) -> None:
    """An entry or checkpoint of an older recospec keeps its statistics in pickles: never
    loaded; say so rather than silently resuming or deploying without them."""
    legacy = [n for n in LEGACY if (folder / n).exists() and n.replace(".pkl", "") not in present]
    if legacy:
        raise ModelFileError(f"expected recospec's data files in {folder}, found pickles of "
                             f"an older recospec ({', '.join(legacy)}), which are never loaded "
                             "(they could run code); retrain it")


def restore_checkpoint(ckpt, model, venv, *, device: str = "cpu") -> None:
    """Resume state from a checkpoint folder into a learner and VecNormalize built fresh."""
    private = not trust_from_env()
    folder = Path(ckpt.path)
    have = tuple(n.split(".")[0] for n in (NORMALIZER, REPLAY, RNG) if (folder / n).is_file())
    refuse_legacy(folder, have)
    restore_model(model, folder / "model.zip", device=device, private=private)
    if (folder / NORMALIZER).is_file():
        restore_normalizer(venv, folder / NORMALIZER, private=private)
        venv.training = True
    if (folder / REPLAY).is_file() and getattr(model, "replay_buffer", None) is not None:
        load_replay_buffer(model, folder / REPLAY, private=private)
    if (folder / RNG).is_file():
        load_rng(folder / RNG, private=private)
