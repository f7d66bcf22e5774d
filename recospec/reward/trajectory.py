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

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from recospec.engine.state import check_state
from recospec.errors import RecoError, StateError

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
    """Read a trajectory file: JSON Lines, or ``.npz``; every problem is a TrajectoryError.

    The file is read through :mod:`recospec.safeio` (a regular file of at most
    :data:`MAX_BYTES`; an ``.npz`` member's declared size is checked before anything is
    allocated) and every state is checked strictly (:func:`recospec.engine.state.check_state`:
    finite numbers, no booleans, strings or nulls for numbers).
    """
    from recospec import safeio

    path = Path(path)
    try:
        if path.suffix == ".npz":
            from recospec.safeio.npz import load_npz

            traj = _read_npz(path, load_npz(path, limit=MAX_BYTES, member_limit=MAX_BYTES,
                                            total_limit=MAX_BYTES, what="trajectory"))
        else:
            traj = _read_jsonl(path, safeio.read_bytes(path, limit=MAX_BYTES, what="trajectory"))
    except (safeio.FileReadError, safeio.JSONInputError, StateError) as exc:
        raise TrajectoryError(str(exc)) from None
    if len(traj.states) < 2:
        raise TrajectoryError(
            f"expected at least two states (a trigger and one step), found {len(traj.states)} in {path}"
        )
    return traj


def _read_jsonl(path: Path, data: bytes) -> Trajectory:
    from recospec import safeio

    text = safeio.decode_utf8(data, f"trajectory {path}")
    states, actions = [], []
    meta: dict = {}
    for lineno, line in enumerate(text.split("\n"), 1):
        if not line.strip():
            continue
        where = f"{path}:{lineno}"
        obj = safeio.loads_json(line, what=where)
        if not isinstance(obj, dict):
            raise TrajectoryError(f"{where}: expected a JSON object, found {type(obj).__name__}")
        if "meta" in obj and not states and not meta:
            meta = _meta(obj, where)
            continue
        unknown = set(obj) - set(CHANNELS) - {"action", "t"}
        if unknown:
            raise TrajectoryError(
                f"{where}: expected keys {', '.join(CHANNELS)}, action, found "
                f"{', '.join(sorted(map(str, unknown))[:5])}"
            )
        states.append(check_state({k: obj[k] for k in CHANNELS if k in obj}, where))
        action = obj.get("action")
        actions.append(None if action is None else _action(action, where))
    return Trajectory(tuple(states), tuple(actions[:-1]) if actions else (), meta)


def _meta(obj: dict, where: str) -> dict:
    """The ``{"meta": {...}}`` line: one key, an object; ``recovering`` a bool if given."""
    if set(obj) != {"meta"} or not isinstance(obj["meta"], dict):
        raise TrajectoryError(f"{where}: expected a first line {{\"meta\": {{...}}}} and nothing "
                              f"else, found keys {', '.join(sorted(map(str, obj))[:5])}")
    meta = obj["meta"]
    if "recovering" in meta and not isinstance(meta["recovering"], bool):
        raise TrajectoryError(f"{where}: expected meta.recovering true or false, found "
                              f"{str(meta['recovering'])[:40]!r}")
    return meta


def _action(value, where: str) -> np.ndarray:
    if not isinstance(value, list) or not all(
            type(v) in (int, float) and math.isfinite(v) for v in value):
        raise TrajectoryError(f"{where}: expected the action as a flat list of finite numbers")
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim != 1 or not np.all(np.isfinite(arr)):
        raise TrajectoryError(f"{where}: expected the action as a flat list of finite numbers")
    return arr


def _read_npz(path: Path, arrays: dict) -> Trajectory:
    from recospec import safeio

    meta: dict = {}
    if "meta" in arrays:
        raw = arrays.pop("meta")
        if raw.ndim != 0 or raw.dtype.kind != "U":
            raise TrajectoryError(f"{path}: expected meta as a 0-d string array of JSON, found "
                                  f"dtype {raw.dtype} shape {raw.shape}")
        meta = _meta({"meta": safeio.loads_json(str(raw), what=f"{path}: meta")}, f"{path}: meta")
    for key, arr in arrays.items():
        parts = key.split("/")
        if key == "action":
            continue
        if parts[0] not in CHANNELS or len(parts) not in (2, 3) or not all(parts):
            raise TrajectoryError(f"{path}: expected array names like pos/<entity>, found "
                                  f"{key[:80]!r}")
        want = 2 if parts[0] == "pos" else 1
        if arr.ndim != want or (want == 2 and arr.shape[1] != 3):
            raise TrajectoryError(f"{path}: expected {key[:80]} of shape "
                                  f"{'(T+1, 3)' if want == 2 else '(T+1,)'}, found {arr.shape}")
        kinds = "biuf" if parts[0] == "contact" else "iuf"
        if arr.dtype.kind not in kinds or (arr.dtype.kind == "f" and not np.all(np.isfinite(arr))):
            raise TrajectoryError(f"{path}: expected finite numbers in {key[:80]}, found dtype "
                                  f"{arr.dtype}{' with non-finite values' if arr.dtype.kind == 'f' else ''}")
    lengths = {k: len(v) for k, v in arrays.items() if k != "action"}
    if not lengths:
        raise TrajectoryError(f"{path}: expected arrays named pos/<entity> ..., found none")
    n = min(lengths.values())
    if len(set(lengths.values())) != 1:
        raise TrajectoryError(f"{path}: expected every state array to have the same length, found {sorted(set(lengths.values()))}")
    columns = {k: v.tolist() for k, v in arrays.items() if k != "action"}
    states = []
    for t in range(n):
        state: dict = {}
        for key, column in columns.items():
            parts = key.split("/")
            table = state.setdefault(parts[0], {})
            if len(parts) == 2:
                table[parts[1]] = column[t]
            else:
                table.setdefault(parts[1], {})[parts[2]] = column[t]
        # the same strict check as a JSON Lines state: pos/x/y or contact/gripper are not states
        states.append(check_state(state, f"{path}: state {t}"))
    actions: list = [None] * (n - 1)
    if "action" in arrays:
        act = arrays["action"]
        if act.ndim != 2 or len(act) not in (n - 1, n) or act.dtype.kind not in "iuf":
            raise TrajectoryError(f"{path}: expected action of shape (T, A) with T = {n - 1}, found "
                                  f"{act.shape} of {act.dtype}")
        actions = [_action(a, f"{path}: action[{i}]") for i, a in enumerate(act[: n - 1].tolist())]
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
