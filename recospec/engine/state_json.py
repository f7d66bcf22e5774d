"""A simulator state written as docs/state.md's JSON, so it can serve as a ``--trigger`` file.

Adapters return numpy arrays and numpy scalars (``task_state()``, ``adapter.state(env)``);
``recospec check --trigger`` and ``recospec explain --trigger`` read plain JSON through
:func:`recospec.engine.state.check_state`, which refuses anything but finite numbers. Writing
by hand loses precision or lets a NaN through as ``NaN`` (which no strict reader accepts), so
:func:`state_to_json` converts and checks every value, and :func:`save_state` writes what it
returns. Floats are written with Python's shortest round-tripping repr, so a saved state reads
back bit for bit and gives the same reward.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from recospec.engine.backends import np
from recospec.engine.state import CHANNELS, check_state
from recospec.errors import StateError, UsageError

#: channels an adapter may add that the JSON form leaves out: compiled rewards read
#: ``touched(e)`` as ``contact(gripper, e)``, which the contact channel carries
DROPPED = ("touched",)


def state_to_json(state: Mapping, where: str = "state") -> dict:
    """``state`` (one state, not a batch) as JSON-ready data: lists of floats for positions,
    floats for angles and grasp qualities, booleans for contacts; empty channels and the
    ``touched`` channel left out. Every number must be finite: a :class:`StateError` names
    the channel and entity otherwise, and for a batched value (write one row with
    ``recospec.engine.state.state_row``)."""
    if not isinstance(state, Mapping):
        raise StateError(f"{where}: expected a state mapping, found {type(state).__name__}")
    unknown = sorted(str(k) for k in state if k not in CHANNELS and k not in DROPPED)
    if unknown:
        raise StateError(f"{where}: expected channels among {', '.join(CHANNELS)}, found "
                         f"{', '.join(unknown[:5])}")
    out: dict[str, dict] = {}
    for channel in CHANNELS:
        table = state.get(channel) or {}
        if not isinstance(table, Mapping):
            raise StateError(f"{where}: expected {channel} as a mapping of entities, found "
                             f"{type(table).__name__}")
        converted = {}
        for name, value in table.items():
            key = _key(name, f"{where}: {channel}")
            if channel == "pos":
                converted[key] = _vector(value, f"{where}: pos.{key}")
            elif channel == "angle":
                converted[key] = _number(value, f"{where}: angle.{key}")
            else:
                if not isinstance(value, Mapping):
                    raise StateError(f"{where}: expected {channel}.{key} as a mapping, found "
                                     f"{type(value).__name__}")
                convert = _contact if channel == "contact" else _number
                converted[key] = {_key(o, f"{where}: {channel}.{key}"):
                                  convert(v, f"{where}: {channel}.{key}.{o}")
                                  for o, v in value.items()}
        if converted:
            out[channel] = converted
    return check_state(out, where)


def save_state(state: Mapping, path: str | Path) -> Path:
    """Write ``state`` to ``path`` as docs/state.md's JSON (:func:`state_to_json`); the file
    is written only when every value checks, and never holds NaN or infinity."""
    path = Path(path)
    text = json.dumps(state_to_json(state, f"state for {path}"), indent=2, allow_nan=False)
    try:
        path.write_text(text + "\n", encoding="utf-8")
    except OSError as exc:
        raise UsageError(f"expected a writable state file, cannot write {str(path)!r}: "
                         f"{exc.strerror or exc}") from None
    return path


def _key(name: Any, where: str) -> str:
    if not isinstance(name, str):
        raise StateError(f"{where}: expected entity names as strings, found {name!r}")
    return name


def _scalar(value: Any, where: str) -> Any:
    array = np.asarray(value)
    if array.ndim != 0:
        raise StateError(f"{where}: expected one number, found shape {array.shape} (a batched "
                         f"state? write one row, recospec.engine.state.state_row(state, i))")
    return array.item()


def _number(value: Any, where: str) -> float:
    item = _scalar(value, where)
    if isinstance(item, bool) or not isinstance(item, (int, float)):
        raise StateError(f"{where}: expected a number, found {item!r}")
    number = float(item)
    if not math.isfinite(number):
        raise StateError(f"{where}: expected a finite number, found {number}")
    return number


def _vector(value: Any, where: str) -> list[float]:
    array = np.asarray(value)
    if array.shape != (3,):
        raise StateError(f"{where}: expected [x, y, z], found shape {array.shape}"
                         + (" (a batched state? write one row)" if array.ndim == 2 else ""))
    return [_number(v, where) for v in array.tolist()]


def _contact(value: Any, where: str) -> bool:
    item = _scalar(value, where)
    if isinstance(item, bool) or (isinstance(item, (int, float)) and item in (0, 1)):
        return bool(item)
    raise StateError(f"{where}: expected true or false, found {item!r}")
