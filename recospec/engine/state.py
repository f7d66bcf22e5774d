"""State views: what a closure reads, taken from a plain-data state (docs/state.md).

Every helper that reads, splits or merges states lives here: single and batched views, the
batch length, single rows and row subsets, and merging re-triggered rows into a batch.
"""

from __future__ import annotations

from collections.abc import Mapping

from recospec.engine.backends import ARRAY, ShapeError, np
from recospec.engine.requirements import Key
from recospec.engine.torch_backend import TORCH, is_tensor
from recospec.errors import StateError


def array_backend(state: Mapping | None):
    """The batched backend a state's values call for: torch when its first leaf is a tensor
    (a state whose leaves are torch tensors), numpy otherwise."""
    leaf = first_leaf(state) if isinstance(state, Mapping) else None
    return TORCH if is_tensor(leaf) else ARRAY


def first_leaf(state: Mapping):
    for channel in ("pos", "angle", "grasp", "contact"):
        table = state.get(channel)
        if isinstance(table, Mapping):
            for value in table.values():
                if isinstance(value, Mapping):
                    for inner in value.values():
                        return inner
                else:
                    return value
    return None


def make_view(state: Mapping, keys, batched: bool, backend=None, device=None) -> dict:
    """Read exactly ``keys`` from a plain-data state into the flat form closures use.

    A batch is read by ``backend`` (numpy unless given: ``array_backend`` chooses from the
    state), onto ``device`` for torch."""
    if type(state) is not dict and not isinstance(state, Mapping):
        raise StateError(f"expected a state mapping, found {type(state).__name__}")
    view: dict = {}
    if not batched:
        for key in keys:
            # the per-step hot path: plain dicts of plain numbers, no numpy, no ABC checks
            try:
                table = state[key[0]]
                raw = table[key[1]] if len(key) == 2 else table[key[1]][key[2]]
            except (KeyError, TypeError, IndexError):
                raw = None
            fast = None if raw is None else _read_scalar_fast(key[0], raw)
            view[key] = fast if fast is not None else _read_key(state, key, False)
        return view
    xp = ARRAY if backend is None else backend
    for key in keys:
        raw = _lookup(state, key[0], *key[1:])
        try:
            view[key] = xp.read(key[0], key, raw, device)
        except ShapeError as exc:
            raise StateError(str(exc)) from None
        except (TypeError, ValueError, RuntimeError) as exc:
            raise StateError(f"expected numbers for {key[0]} of {', '.join(key[1:])}, "
                             f"found {exc}") from None
    return view


def state_of_view(view: Mapping) -> dict:
    """The nested plain-data state of a single state's view (the inverse of ``make_view``)."""
    out: dict = {"pos": {}, "angle": {}, "grasp": {}, "contact": {}}
    for key, value in view.items():
        channel = key[0]
        if channel == "pos":
            out["pos"][key[1]] = list(value)
        elif len(key) == 2:
            out[channel][key[1]] = value
        else:
            out[channel].setdefault(key[1], {})[key[2]] = value
    return out


def _lookup(state: Mapping, channel: str, *names: str):
    table = state.get(channel)
    if not isinstance(table, Mapping):
        raise StateError(f"expected channel '{channel}' in the state, found none")
    if len(names) == 1:
        if names[0] not in table:
            raise StateError(f"expected '{channel}' of entity '{names[0]}' in the state, found none")
        return table[names[0]]
    a, b = names
    for x, y in ((a, b), (b, a)) if channel == "contact" else ((a, b),):
        inner = table.get(x)
        if isinstance(inner, Mapping) and y in inner:
            return inner[y]
    raise StateError(f"expected '{channel}' of ({a}, {b}) in the state, found none")


def _read_key(state: Mapping, key: Key, batched: bool):
    channel = key[0]
    raw = _lookup(state, channel, *key[1:])
    fast = _read_scalar_fast(channel, raw)
    if fast is not None:
        return fast
    try:
        if channel == "pos":
            arr = np.asarray(raw, dtype=np.float64)
            if arr.shape != (3,):
                raise StateError(f"expected pos of '{key[1]}' of shape (3,), found shape {arr.shape}")
            return (float(arr[0]), float(arr[1]), float(arr[2]))
        dtype = np.bool_ if channel == "contact" else np.float64
        arr = np.asarray(raw, dtype=dtype)
        if arr.ndim != 0:
            raise StateError(
                f"expected {channel} of {', '.join(key[1:])} as a scalar, found shape {arr.shape}"
            )
        return bool(arr) if dtype is np.bool_ else float(arr)
    except (TypeError, ValueError) as exc:
        raise StateError(f"expected numbers for {channel} of {', '.join(key[1:])}, found {exc}") from None


_FLOATS = (float, int)


def _is_array(x) -> bool:
    return type(x).__name__ == "ndarray" and type(x).__module__ == "numpy"


def _read_scalar_fast(channel: str, raw):
    """The common per-step cases without numpy: lists/tuples/1-D arrays of plain numbers."""
    if channel == "pos":
        if _is_array(raw) and raw.shape == (3,) and raw.dtype.kind in "fiu":
            x, y, z = raw.tolist()
            return (float(x), float(y), float(z))
        if isinstance(raw, (list, tuple)) and len(raw) == 3:
            x, y, z = raw
            if type(x) in _FLOATS and type(y) in _FLOATS and type(z) in _FLOATS:
                return (float(x), float(y), float(z))
        return None
    if channel == "contact":
        if type(raw) is bool:
            return raw
        return None
    if type(raw) in _FLOATS:
        return float(raw)
    return None


def is_batched(state: Mapping) -> bool:
    """A state is a batch when its values have a leading dimension (positions: (N, 3))."""
    if not isinstance(state, Mapping):
        return False
    for channel, per_entity in (("pos", 2), ("angle", 1), ("grasp", 1), ("contact", 1)):
        table = state.get(channel)
        if not isinstance(table, Mapping):
            continue
        for value in table.values():
            if isinstance(value, Mapping):
                for inner in value.values():
                    return _ndim(inner) == per_entity
                continue
            return _ndim(value) == per_entity
    return False


def _ndim(value) -> int:
    if type(value) in (list, tuple):
        return 1 + (_ndim(value[0]) if value else 0)
    if type(value) in (float, int, bool):
        return 0
    return int(getattr(value, "ndim", 0)) if hasattr(value, "ndim") else np.ndim(value)


# ---- batches: length, rows, merging -----------------------------------------------------


def full_rows(x, size: int) -> np.ndarray:
    return ARRAY.rows(x, size)


def batch_len(state: Mapping) -> int:
    leaf = first_leaf(state)
    if leaf is None:
        raise StateError("expected a batched state with at least one value, found none")
    return int(leaf.shape[0]) if hasattr(leaf, "shape") else len(np.asarray(leaf))


def _map_state(state: Mapping, fn) -> dict:
    out: dict = {}
    for channel, table in state.items():
        if not isinstance(table, Mapping):
            continue
        out[channel] = {
            k: ({kk: fn(vv) for kk, vv in v.items()} if isinstance(v, Mapping) else fn(v))
            for k, v in table.items()
        }
    return out


def merge_rows(old: Mapping, new: Mapping, rows: np.ndarray) -> dict:
    """``old`` with ``rows`` taken from ``new`` (same channels and entities in both)."""
    out: dict = {}
    for channel, table in old.items():
        if not isinstance(table, Mapping):
            continue
        out[channel] = {}
        for name, value in table.items():
            if isinstance(value, Mapping):
                out[channel][name] = {
                    k: _merged(v, _lookup_new(new, channel, name, k), rows) for k, v in value.items()
                }
            else:
                out[channel][name] = _merged(value, _lookup_new(new, channel, name), rows)
    return out


def _lookup_new(state: Mapping, channel: str, *names: str):
    try:
        value = state[channel]
        for n in names:
            value = value[n]
        return value
    except (KeyError, TypeError):
        raise StateError(f"expected '{channel}' of {'/'.join(names)} in the new trigger state") from None


def _merged(old, new, rows):
    if is_tensor(old) or is_tensor(new):
        return TORCH.merged(old, new, rows)
    return ARRAY.merged(old, new, _host_index(rows))


def _host_index(index):
    """A row index for numpy values: a torch index (a reward on the torch backend reading
    numpy values) taken to the host, so that one row stays a row and not a scalar index."""
    return index.cpu().numpy() if is_tensor(index) else index


def to_host(state: Mapping) -> Mapping:
    """A batch with torch tensors as numpy arrays (itself when it holds none): a CPU tensor's
    array is a view of its memory, not a copy."""
    if not is_tensor(first_leaf(state)):
        return state
    return _map_state(state, host_action)


def host_action(x):
    """A tensor as a numpy array (a view for a CPU tensor); anything else as it is."""
    return x.detach().cpu().numpy() if is_tensor(x) else x


def tensor_of(x):
    """A numpy array as a CPU tensor sharing its memory (a copy only where torch cannot share:
    a read-only or negatively strided array); anything else as it is."""
    if not isinstance(x, np.ndarray):
        return x
    if not x.flags.writeable or any(s < 0 for s in x.strides):
        x = x.copy()
    return TORCH.from_host(x)


def state_row(state: Mapping, i: int) -> dict:
    """Row ``i`` of a batch as a single state (a tensor's row is taken to the host)."""
    return _map_state(state, lambda v: v[i].cpu().numpy() if is_tensor(v) else np.asarray(v)[i])


def take_rows(state: Mapping, index) -> dict:
    host = _host_index(index)
    return _map_state(state, lambda v: TORCH.take(v, index) if is_tensor(v) else np.asarray(v)[host])


# ---- states read from files: every number finite, every shape right ------------------------

CHANNELS = ("pos", "angle", "grasp", "contact")
_MAX_FLOAT = 1.7976931348623157e308


def _number_problem(value, contact: bool) -> str | None:
    """Why ``value`` is not a number a state may hold (None when it is one)."""
    if contact:
        if type(value) is bool or (type(value) in (int, float) and value in (0, 1)):
            return None
        return f"{_shown(value)} (contact is true or false)"
    if type(value) is bool:
        return f"{_shown(value)} (a boolean is not a number)"
    if type(value) is int:
        return None if abs(value) <= _MAX_FLOAT else "an integer too large for a float"
    if type(value) is float:
        return None if value - value == 0.0 else f"{value} (not a finite number)"
    return _shown(value) + ("" if value is not None else " (not a number)")


def _shown(value) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def check_state(state, where: str) -> dict:
    """A single state read from a file (JSON data), checked strictly, or :class:`StateError`.

    Channels are ``pos`` ({entity: [x, y, z]}), ``angle`` ({entity: number}), ``grasp``
    ({gripper: {object: number}}) and ``contact`` ({a: {b: true|false}}); numbers are finite
    ints or floats (not booleans, strings or null). The state itself is returned.
    """
    if not isinstance(state, dict):
        raise StateError(f"{where}: expected a state object, found {type(state).__name__}")
    unknown = sorted(map(str, set(state) - set(CHANNELS)))
    if unknown:
        raise StateError(f"{where}: expected keys {', '.join(CHANNELS)}, found "
                         f"{', '.join(_shown(k) for k in unknown[:5])}")
    for channel, table in state.items():
        if not isinstance(table, dict):
            raise StateError(f"{where}: expected {channel} as an object of entities, found "
                             f"{type(table).__name__}")
        for name, value in table.items():
            if channel in ("grasp", "contact"):
                if not isinstance(value, dict):
                    raise StateError(f"{where}: expected {channel}.{name} as an object, found "
                                     f"{_shown(value)}")
                for other, v in value.items():
                    problem = _number_problem(v, channel == "contact")
                    if problem:
                        raise StateError(f"{where}: expected a number for {channel}.{name}."
                                         f"{other}, found {problem}")
            elif channel == "pos":
                if type(value) is not list or len(value) != 3:
                    raise StateError(f"{where}: expected pos.{name} as [x, y, z], found "
                                     f"{_shown(value)}")
                for v in value:
                    problem = _number_problem(v, False)
                    if problem:
                        raise StateError(f"{where}: expected numbers in pos.{name}, found {problem}")
            else:
                problem = _number_problem(value, False)
                if problem:
                    raise StateError(f"{where}: expected a number for angle.{name}, found {problem}")
    return state
