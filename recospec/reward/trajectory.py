"""Recorded trajectories as plain data: what the standalone interpreter (`recospec eval`) reads.

Two formats, both holding states s_0 .. s_T in docs/state.md's shape and, optionally, the
residual action a_t taken in s_t:

- JSON Lines: one state object per line (``{"pos": {...}, "grasp": {...}, "action": [...]}``),
  optionally after a first line ``{"meta": {...}}``;
- ``.npz``: arrays named ``pos/<entity>`` (T+1, 3), ``angle/<entity>`` (T+1,),
  ``grasp/<gripper>/<object>`` and ``contact/<a>/<b>`` (T+1,), ``action`` (T, A) or (T+1, A),
  and optionally ``meta``, a 0-d string array holding a JSON object.

s_0 is the trigger state. ``meta`` is data about the trajectory that no reward reads: what
``recospec rank`` needs (``recovering``: true or false, ``behaviour``, ``task``, ``failure``,
``seed``), and anything else a recorder wants to keep. Every problem is a
:class:`TrajectoryError` naming the line or array.
"""

from __future__ import annotations

import json
import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from recospec.errors import RecoError

MAX_BYTES = 256 * 1024 * 1024
CHANNELS = ("pos", "angle", "grasp", "contact")


class TrajectoryError(RecoError):
    """A trajectory file that cannot be read as states."""


@dataclass(frozen=True)
class Trajectory:
    states: tuple[dict, ...]
    actions: tuple[np.ndarray | None, ...]  # actions[t] taken in states[t]; len == len(states) - 1
    meta: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.states)


def read_trajectory(path: str | Path) -> Trajectory:
    path = Path(path)
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise TrajectoryError(f"expected a readable trajectory file, found {exc.strerror}: {path}") from None
    if size > MAX_BYTES:
        raise TrajectoryError(f"expected a trajectory of at most {MAX_BYTES} bytes, found {size}")
    if path.suffix == ".npz":
        traj = _read_npz(path)
    else:
        traj = _read_jsonl(path)
    if len(traj.states) < 2:
        raise TrajectoryError(
            f"expected at least two states (a trigger and one step), found {len(traj.states)} in {path}"
        )
    return traj


def _read_jsonl(path: Path) -> Trajectory:
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise TrajectoryError(f"{path}: expected UTF-8 text, found byte 0x{exc.object[exc.start]:02x}") from None
    states, actions = [], []
    meta: dict = {}
    for lineno, line in enumerate(text.splitlines(), 1):
        if not line.strip():
            continue
        try:
            obj = json.loads(line, parse_constant=_reject_constant)
        except ValueError as exc:
            raise TrajectoryError(f"{path}:{lineno}: expected a JSON state object, found {exc}") from None
        if not isinstance(obj, dict):
            raise TrajectoryError(f"{path}:{lineno}: expected a JSON object, found {type(obj).__name__}")
        if "meta" in obj and not states and not meta:
            meta = _meta(obj, f"{path}:{lineno}")
            continue
        unknown = set(obj) - set(CHANNELS) - {"action", "t"}
        if unknown:
            raise TrajectoryError(
                f"{path}:{lineno}: expected keys {', '.join(CHANNELS)}, action, found {', '.join(sorted(unknown))}"
            )
        states.append({k: obj[k] for k in CHANNELS if k in obj})
        action = obj.get("action")
        actions.append(None if action is None else _action(action, f"{path}:{lineno}"))
    return Trajectory(tuple(states), tuple(actions[:-1]) if actions else (), meta)


def _meta(obj: dict, where: str) -> dict:
    """The ``{"meta": {...}}`` line: one key, an object; ``recovering`` a bool if given."""
    if set(obj) != {"meta"} or not isinstance(obj["meta"], dict):
        raise TrajectoryError(f"{where}: expected a first line {{\"meta\": {{...}}}} and nothing "
                              f"else, found keys {', '.join(sorted(map(str, obj)))}")
    meta = obj["meta"]
    if "recovering" in meta and not isinstance(meta["recovering"], bool):
        raise TrajectoryError(f"{where}: expected meta.recovering true or false, found "
                              f"{meta['recovering']!r}")
    return meta


def _reject_constant(name: str):
    raise ValueError(f"non-finite number {name}")


def _action(value, where: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise TrajectoryError(f"{where}: expected the action as a list of numbers") from None
    if arr.ndim != 1 or not np.all(np.isfinite(arr)):
        raise TrajectoryError(f"{where}: expected the action as a flat list of finite numbers")
    return arr


def _read_npz(path: Path) -> Trajectory:
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: np.asarray(data[k]) for k in data.files}
    except (OSError, ValueError, zipfile.BadZipFile) as exc:
        raise TrajectoryError(f"{path}: expected an .npz archive of arrays, found {exc}") from None
    meta: dict = {}
    if "meta" in arrays:
        raw = arrays.pop("meta")
        if raw.ndim != 0 or raw.dtype.kind != "U":
            raise TrajectoryError(f"{path}: expected meta as a 0-d string array of JSON, found "
                                  f"dtype {raw.dtype} shape {raw.shape}")
        try:
            meta = _meta({"meta": json.loads(str(raw), parse_constant=_reject_constant)},
                         f"{path}: meta")
        except ValueError as exc:
            raise TrajectoryError(f"{path}: expected meta as JSON, found {exc}") from None
    lengths = {k: len(v) for k, v in arrays.items() if k != "action" and v.ndim >= 1}
    if not lengths:
        raise TrajectoryError(f"{path}: expected arrays named pos/<entity> ..., found none")
    n = min(lengths.values())
    if len(set(lengths.values())) != 1:
        raise TrajectoryError(f"{path}: expected every state array to have the same length, found {sorted(set(lengths.values()))}")
    states = []
    for t in range(n):
        state: dict = {}
        for key, arr in arrays.items():
            if key == "action":
                continue
            parts = key.split("/")
            if parts[0] not in CHANNELS or len(parts) not in (2, 3):
                raise TrajectoryError(f"{path}: expected array names like pos/<entity>, found {key!r}")
            table = state.setdefault(parts[0], {})
            value = arr[t].tolist()
            if len(parts) == 2:
                table[parts[1]] = value
            else:
                table.setdefault(parts[1], {})[parts[2]] = value
        states.append(state)
    actions: list = [None] * (n - 1)
    if "action" in arrays:
        act = arrays["action"]
        if act.ndim != 2 or len(act) not in (n - 1, n):
            raise TrajectoryError(f"{path}: expected action of shape (T, A) with T = {n - 1}, found {act.shape}")
        actions = [_action(a, f"{path}: action[{i}]") for i, a in enumerate(act[: n - 1])]
    return Trajectory(tuple(states), tuple(actions), meta)


def evaluate(reward, traj: Trajectory) -> dict:
    """Reset on s_0 and step through the trajectory per step; totals per term and overall."""
    reward.reset(traj.states[0])
    steps = []
    totals = {"total": 0.0}
    for t in range(len(traj.states) - 1):
        out = reward(traj.states[t], traj.actions[t], traj.states[t + 1])
        row = {"t": t, "total": out.total}
        if out.stage is not None:
            row["stage"], row["next_stage"] = out.stage, out.next_stage
            row["stage_reward"] = out.stage_reward
            totals["stage_reward"] = totals.get("stage_reward", 0.0) + out.stage_reward
        for name, term in out.terms.items():
            row[f"{name}"] = term.contribution
            row[f"{name}.gate"] = term.gate
            totals[name] = totals.get(name, 0.0) + term.contribution
        for name, value in out.penalties.items():
            row[f"-{name}"] = value
            totals[f"-{name}"] = totals.get(f"-{name}", 0.0) + value
        totals["total"] += out.total
        steps.append(row)
    if not all(math.isfinite(v) for v in totals.values()):
        raise TrajectoryError("expected finite rewards, found a non-finite total")  # pragma: no cover
    return {"steps": steps, "totals": totals, "bindings": reward.bindings,
            "fingerprint": reward.fingerprint}
