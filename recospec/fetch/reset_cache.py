"""Settled reset states, kept per process so that a repeated (seed, failure) reset is a restore.

A failure reset drives the arm to the failure's pose and lets the objects settle: about 60 ms,
a fifth of a 100-step training episode (docs/fetch.md, "Speed"). The result depends only on
the task, the failure, the seed, the number of settle steps and the compiled model, so a
:class:`ResetCache` keeps, per such key, what the reset left behind:

- the MuJoCo integration state one substep before the end (``mjSTATE_INTEGRATION``: time,
  qpos, qvel, act, warm start, ctrl, applied forces, mocap, equality flags), from which one
  substep reproduces the data exactly, derived quantities included;
- the geom colours the seed drew (the cans' colours live in the model, not the data);
- the env's random generator state after the reset, so the next draw is the same;
- the reset info.

It lives in memory, per process, bounded (least recently used entries go first), never on
disk: the key would have to name the version of every module that draws or executes a plan, a
file would be one more thing another user could plant, and a training run refills its cache
within its first few hundred episodes anyway (docs/fetch.md says why and how much it hits).
"""

from __future__ import annotations

import copy
import hashlib
from collections import OrderedDict
from dataclasses import dataclass

import mujoco
import numpy as np

from recospec.errors import UsageError

#: 3.5-5.6 KB of data an entry (soda: 362 state values, 47 colours; sorting: 498 and 86), so
#: 2048 entries hold about 12 MB with Python's own overhead.
DEFAULT_ENTRIES = 2048


@dataclass(frozen=True)
class SavedReset:
    """What one reset left behind (see the module docstring); arrays are private copies."""

    before_last_substep: np.ndarray
    geom_rgba: np.ndarray
    rng_state: dict
    info: dict


class ResetCache:
    """A bounded least-recently-used map from reset keys to :class:`SavedReset`."""

    def __init__(self, max_entries: int = DEFAULT_ENTRIES):
        if isinstance(max_entries, bool) or not isinstance(max_entries, int) or max_entries < 0:
            raise UsageError(f"expected max_entries an int >= 0, found {max_entries!r}")
        self.max_entries = max_entries
        self._entries: OrderedDict[tuple, SavedReset] = OrderedDict()
        self.hits = 0
        self.misses = 0

    def __len__(self) -> int:
        return len(self._entries)

    def get(self, key: tuple) -> SavedReset | None:
        saved = self._entries.get(key)
        if saved is None:
            self.misses += 1
            return None
        self._entries.move_to_end(key)
        self.hits += 1
        return saved

    def put(self, key: tuple, saved: SavedReset) -> None:
        if self.max_entries == 0:
            return
        self._entries[key] = saved
        self._entries.move_to_end(key)
        while len(self._entries) > self.max_entries:
            self._entries.popitem(last=False)

    def clear(self) -> None:
        """Forget every entry and the counts (after changing a model in place, say)."""
        self._entries.clear()
        self.hits = self.misses = 0

    @property
    def hit_rate(self) -> float:
        asked = self.hits + self.misses
        return self.hits / asked if asked else 0.0


#: The process's cache, shared by every Fetch task env that caches resets.
RESET_CACHE = ResetCache()


def save(state: np.ndarray, geom_rgba: np.ndarray, rng: np.random.Generator,
         info: dict) -> SavedReset:
    return SavedReset(state.copy(), geom_rgba.copy(), copy.deepcopy(rng.bit_generator.state),
                      copy.deepcopy(info))


def restore(saved: SavedReset, model: mujoco.MjModel, data: mujoco.MjData,
            rng: np.random.Generator) -> dict:
    """Put ``saved`` back into ``model``/``data``/``rng``; returns a fresh copy of its info."""
    mujoco.mj_resetData(model, data)
    mujoco.mj_setState(model, data, saved.before_last_substep, mujoco.mjtState.mjSTATE_INTEGRATION)
    mujoco.mj_step(model, data)
    model.geom_rgba[:] = saved.geom_rgba
    rng.bit_generator.state = copy.deepcopy(saved.rng_state)
    return copy.deepcopy(saved.info)


def model_fingerprint(model: mujoco.MjModel) -> str:
    """A digest of the compiled model (MuJoCo's binary model file: every array and option).

    Two envs share cached resets only when their models are the same; taken right after
    compiling, before anything (render sizes, a reset) changes the model.
    """
    buffer = np.zeros(mujoco.mj_sizeModel(model), dtype=np.uint8)
    mujoco.mj_saveModel(model, None, buffer)
    return hashlib.sha256(buffer.tobytes()).hexdigest()
