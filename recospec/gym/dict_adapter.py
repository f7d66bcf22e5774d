"""The dict-observation adapter: states read out of an env's observation dict.

For envs that expose only observations (gymnasium-robotics' Fetch tasks, anything behind a
process boundary). Positions and angles are slices of observation entries; grasp quality,
contacts and ``touched`` are small functions of the observation, since observations rarely
carry them directly. Every read is ``obs[key][..., slice]``, so a vector env's batched
observation yields a batched state with no extra code.
"""

from __future__ import annotations

import difflib
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from recospec.engine.requirements import Requirements
from recospec.engine.torch_backend import TORCH, is_tensor
from recospec.errors import BindError, StateError, UsageError
from recospec.gym.adapter import empty_state, required

Index = int | slice | tuple[int, int]
ObsFn = Callable[[Mapping[str, Any]], Any]


def _as_slice(index: Index) -> slice | int:
    if isinstance(index, tuple) and len(index) == 2:
        return slice(*index)
    if isinstance(index, (slice, int)):
        return index
    raise UsageError(f"expected an int, a slice or a (start, stop) pair, found {index!r}")


def _width(index: slice | int, size: int) -> int:
    return 1 if isinstance(index, int) else len(range(*index.indices(size)))


def _floats(value: Any, ix: slice | int):
    """``value[..., ix]`` as a float64 copy: numpy, or a torch tensor on its own device (a
    batched env's observations stay where they are; the copy keeps the state from aliasing an
    observation buffer the env reuses)."""
    if is_tensor(value):
        return TORCH.float_copy(value[..., ix])
    return np.array(np.asarray(value)[..., ix], dtype=np.float64)


class DictObsAdapter:
    """States from observation dicts (numpy arrays, or torch tensors on any device).

    ``pos``: entity -> (obs key, slice of 3); ``angle``: entity -> (obs key, index);
    ``grasp``: (gripper, object) -> f(obs) in [0, 1]; ``contact``: (a, b) -> f(obs) -> bool;
    ``touched``: entity -> f(obs) -> bool. Functions receive the (possibly batched) observation
    dict and must accept a leading batch dimension when used over a vector env.

    >>> adapter = DictObsAdapter(pos={"gripper": ("observation", (0, 3)),
    ...                               "goal": ("desired_goal", (0, 3))})
    """

    reads_observation = True

    def __init__(
        self,
        pos: Mapping[str, tuple[str, Index]] | None = None,
        angle: Mapping[str, tuple[str, Index]] | None = None,
        grasp: Mapping[tuple[str, str], ObsFn] | None = None,
        contact: Mapping[tuple[str, str], ObsFn] | None = None,
        touched: Mapping[str, ObsFn] | None = None,
    ):
        self.pos = {e: (key, _as_slice(ix)) for e, (key, ix) in (pos or {}).items()}
        self.angle = {e: (key, _as_slice(ix)) for e, (key, ix) in (angle or {}).items()}
        self.grasp = dict(grasp or {})
        self.contact = dict(contact or {})
        self.touched = dict(touched or {})
        for channel in (self.grasp, self.contact, self.touched):
            for name, fn in channel.items():
                if not callable(fn):
                    raise UsageError(f"expected a function of the observation for {name!r}, found {fn!r}")
        self.requirements: Requirements | None = None

    def bind(self, env: Any, requirements: Requirements) -> None:
        """Check that every value the reward reads has a mapping that fits the observation space.

        ``env`` may be an env, a vector env (its single observation space is used), a
        ``gymnasium.spaces.Dict`` or None (no space to check against).
        """
        problems: list[str] = []
        self._missing("pos", requirements.pos, self.pos, problems)
        self._missing("angle", requirements.angle, self.angle, problems)
        self._missing("grasp", requirements.grasp, self.grasp, problems)
        self._missing("touched", required(requirements, "touched"), self.touched, problems)
        for a, b in requirements.contact:
            if (a, b) not in self.contact and (b, a) not in self.contact:
                problems.append(f"contact {a!r}-{b!r}: expected a mapping, found none")
        space = self._space(env)
        if space is not None:
            for channel, table, width in (("pos", self.pos, 3), ("angle", self.angle, 1)):
                for e in getattr(requirements, channel):
                    if e in table:
                        self._check_slot(channel, e, *table[e], width, space, problems)
        if problems:
            raise BindError("cannot bind the reward to these observations:\n  " + "\n  ".join(problems))
        self._pos = [(e, *self.pos[e]) for e in requirements.pos]
        self._angle = [(e, *self.angle[e]) for e in requirements.angle]
        self._grasp = [(g, o, self.grasp[(g, o)]) for g, o in requirements.grasp]
        self._contact = [
            (a, b, self.contact.get((a, b)) or self.contact[(b, a)]) for a, b in requirements.contact
        ]
        self._touched = [(e, self.touched[e]) for e in required(requirements, "touched")]
        self._view_contact = [(("contact", *sorted((a, b))), fn) for a, b, fn in self._contact]
        self.requirements = requirements

    @staticmethod
    def _missing(channel: str, wanted, table: Mapping, problems: list[str]) -> None:
        known = [str(k) for k in table]
        for item in wanted:
            if item in table:
                continue
            close = difflib.get_close_matches(str(item), known, n=3, cutoff=0.4)
            hint = f"; closest mapped: {', '.join(close)}" if close else ""
            problems.append(f"{channel} of {item!r}: expected a mapping, found none{hint}")

    @staticmethod
    def _space(env: Any):
        if env is None:
            return None
        space = getattr(env, "single_observation_space", None) or getattr(env, "observation_space", env)
        return space if hasattr(space, "spaces") and isinstance(space.spaces, Mapping) else None

    @staticmethod
    def _check_slot(channel, entity, key, index, width, space, problems) -> None:
        if key not in space.spaces:
            close = difflib.get_close_matches(key, list(space.spaces), n=3, cutoff=0.4)
            hint = f"; closest keys: {', '.join(close)}" if close else ""
            problems.append(f"{channel} of {entity!r}: expected an observation key {key!r}, found none{hint}")
            return
        shape = space.spaces[key].shape
        size = shape[-1] if shape else 1
        got = _width(index, size)
        out_of_range = isinstance(index, int) and not -size <= index < size
        if got != width or out_of_range:
            problems.append(
                f"{channel} of {entity!r}: expected {width} value(s) of {key!r} (size {size}), "
                f"found index {index!r} selecting {0 if out_of_range else got}"
            )

    def state(self, env: Any = None, obs: Mapping[str, Any] | None = None) -> dict:
        """The state of observation ``obs`` (single, or batched with a leading dimension)."""
        if self.requirements is None:
            raise UsageError("expected bind(env, reward.requirements) before state(), found none")
        if obs is None:
            raise UsageError("expected an observation dict (state(env, obs)), found None")
        out = empty_state()
        for e, key, ix in self._pos:
            out["pos"][e] = _floats(obs[key], ix)
        for e, key, ix in self._angle:
            value = _floats(obs[key], ix)
            out["angle"][e] = value.reshape(value.shape[:-1]) if isinstance(ix, slice) else value
        for g, o, fn in self._grasp:
            out["grasp"].setdefault(g, {})[o] = fn(obs)
        for a, b, fn in self._contact:
            out["contact"].setdefault(a, {})[b] = fn(obs)
        for e, fn in self._touched:
            out["touched"][e] = fn(obs)
        return out

    def view(self, env: Any = None, obs: Mapping[str, Any] | None = None) -> dict:
        """A single observation's state as the engine's flat view (engine/state.py), keyed by
        the reward's requirements: what :class:`~recospec.gym.RecoRewardWrapper` hands the
        reward per step. The same numbers as :meth:`state`; a batched observation is refused
        (the vector wrapper reads batched states)."""
        if self.requirements is None:
            raise UsageError("expected bind(env, reward.requirements) before view(), found none")
        if obs is None:
            raise UsageError("expected an observation dict (view(env, obs)), found None")
        view: dict = {}
        for e, key, ix in self._pos:
            value = obs[key]
            if type(value) is not np.ndarray or value.ndim != 1 or value.dtype.kind != "f":
                value = np.asarray(value, dtype=np.float64)
            xyz = value[..., ix].tolist()
            if type(xyz) is not list or len(xyz) != 3:
                raise StateError(f"expected pos of '{e}' of shape (3,) from a single "
                                 f"observation, found {np.shape(xyz)}")
            view["pos", e] = tuple(xyz)
        for e, key, ix in self._angle:
            view["angle", e] = _scalar("angle", e, np.asarray(obs[key], dtype=np.float64)[..., ix])
        for g, o, fn in self._grasp:
            view["grasp", g, o] = _scalar("grasp", f"{g}, {o}", fn(obs))
        for key, fn in self._view_contact:
            value = fn(obs)
            if type(value) is not bool:
                value = np.asarray(value, dtype=np.bool_)
                if value.ndim != 0:
                    raise StateError(f"expected contact of {key[1]}, {key[2]} as a scalar, "
                                     f"found shape {value.shape}")
                value = bool(value)
            view[key] = value
        return view


def _scalar(channel: str, name: str, value: Any) -> float:
    """One number of a single state (an int or float, or an array of one value)."""
    if type(value) is float:
        return value
    arr = np.asarray(value, dtype=np.float64)
    if arr.size != 1 or arr.ndim > 1:
        raise StateError(f"expected {channel} of {name} as a scalar, found shape {arr.shape}")
    return float(arr.reshape(()))
