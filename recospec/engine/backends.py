"""The two backends of one semantics: Python floats for single states, numpy for batches.

Vectors are 3-tuples in both (of floats, or of arrays), so every arithmetic closure is shared
and the batched result is bit-identical to the per-step one. Non-finite values follow one rule
in every backend (docs/compiler.md, "Numbers"): IEEE 754 arithmetic, and a NaN operand makes
every operation's result NaN (``max``, ``min`` and ``clip`` included; comparisons are false);
only a denominator of magnitude below EPS and the ``sqrt`` of a negative number are replaced.
Each operation is written out to give the same bits, signed zeros included, in Python floats,
numpy and torch (engine/torch_backend.py): no library's own ``maximum`` decides a tie.
"""

from __future__ import annotations

import math
from typing import Any

from recospec.engine.bound import inline


class _LazyNumpy:
    """numpy, imported on first use: a static ``recospec check`` never needs it."""

    def __getattr__(self, name: str):
        import numpy

        globals()["np"] = numpy
        return getattr(numpy, name)


np: Any = _LazyNumpy()

EPS = 1e-9  # |denominator| below this divides by +-EPS instead (zero normalizers stay finite)
BIG = 1e12  # potentials and penalties are clipped to [-BIG, BIG]; NaN becomes 0


class _Singleton:
    """A backend is one object per process: the reward compares backends by identity, so a
    copy (``copy.deepcopy`` of a reward, as ``env.spec.make()`` does) or a pickle gives the
    same object back."""

    _global = ""  # the module-level name of the one instance

    def __copy__(self):
        return self

    def __deepcopy__(self, memo):
        return self

    def __reduce__(self):
        return self._global


class _Scalar(_Singleton):
    batched = False
    name = "python"
    _global = "SCALAR"

    @staticmethod
    @inline(f"({{0}} / {{1}} if {{1}} >= {EPS!r} or {{1}} <= {-EPS!r} else {{_div}}({{0}}, {{1}}))")
    def div(a, b):
        if -EPS < b < EPS:  # never true for NaN: a NaN denominator stays, a / NaN is NaN
            b = EPS if b >= 0 else -EPS
        return a / b

    @staticmethod
    @inline("({0} if {0} >= {1} or {0} != {0} else {1})")
    def maximum(a, b):
        return a if a >= b or a != a else b  # a on a tie (max(-0.0, 0.0) is -0.0), NaN wins

    @staticmethod
    @inline("({0} if {0} <= {1} or {0} != {0} else {1})")
    def minimum(a, b):
        return a if a <= b or a != a else b

    @staticmethod
    def sqrt(x):
        return math.sqrt(x) if x >= 0 else 0.0 if x < 0 else x  # NaN stays NaN

    @staticmethod
    @inline("abs({0})")
    def absolute(x):
        return abs(x)

    @staticmethod
    @inline("(bool({0}) and bool({1}))")
    def land(a, b):
        return bool(a) and bool(b)

    @staticmethod
    @inline("(bool({0}) or bool({1}))")
    def lor(a, b):
        return bool(a) or bool(b)

    @staticmethod
    @inline("(not {0})")
    def lnot(a):
        return not a

    @staticmethod
    @inline("({1} if {0} else {2})")
    def where(c, a, b):
        return a if c else b

    @staticmethod
    @inline("(1.0 if {0} is True else 0.0 if {0} is False else float({0}))")
    def to_float(x):
        return 1.0 if x is True else 0.0 if x is False else float(x)

    @staticmethod
    @inline(f"({{0}} if {{0}}.__class__ is float and {-BIG!r} <= {{0}} <= {BIG!r} "
            f"else {{_sanitize}}({{0}}))")
    def sanitize(x):
        if x.__class__ is not float:
            x = float(x)
        if -BIG <= x <= BIG:  # the common case in one comparison; NaN fails it
            return x
        return 0.0 if math.isnan(x) else BIG if x > 0 else -BIG


_Scalar.div.uses = {"_div": _Scalar.div}
_Scalar.sanitize.uses = {"_sanitize": _Scalar.sanitize}


class _Array(_Singleton):
    """numpy batches: every value an array with a leading dimension N (or a constant).

    Beside the closures' operations, a batched backend gives the reward what it needs to hold
    per-row state (stages, memories, results) in its own arrays; engine/torch_backend.py has
    the same methods for torch tensors on any device.
    """

    batched = True
    name = "numpy"
    _global = "ARRAY"

    @staticmethod
    def div(a, b):
        b = np.asarray(b, dtype=np.float64)
        small = np.abs(b) < EPS  # False for NaN, as in the scalar rule
        return a / np.where(small, np.where(b >= 0, EPS, -EPS), b)

    @staticmethod
    def maximum(a, b):
        # spelled out, not np.maximum: that one returns b on a tie (max(-0.0, 0.0) is 0.0)
        return np.where((a >= b) | np.isnan(a), a, b)

    @staticmethod
    def minimum(a, b):
        return np.where((a <= b) | np.isnan(a), a, b)

    @staticmethod
    def sqrt(x):
        x = np.asarray(x, dtype=np.float64)
        return np.sqrt(np.where(x < 0, 0.0, x))

    @staticmethod
    def absolute(x):
        return np.abs(x)

    @staticmethod
    def land(a, b):
        return np.logical_and(a, b)

    @staticmethod
    def lor(a, b):
        return np.logical_or(a, b)

    @staticmethod
    def lnot(a):
        return np.logical_not(a)

    @staticmethod
    def where(c, a, b):
        return np.where(c, a, b)

    @staticmethod
    def to_float(x):
        return np.asarray(x, dtype=np.float64)

    @staticmethod
    def sanitize(x):
        """NaN -> 0, clipped to [-BIG, BIG] (so +-inf -> +-BIG)."""
        y = np.minimum(np.maximum(np.asarray(x, dtype=np.float64), -BIG), BIG)  # NaN stays NaN
        if y.ndim == 0:
            return np.where(np.isnan(y), 0.0, y)
        y[np.isnan(y)] = 0.0  # y is a new array
        return y

    @staticmethod
    def quiet():
        """A context where numpy's floating-point warnings and errors are off: an infinity or
        a NaN is a value here, as in Python floats, never a warning or (under ``np.seterr``
        raise, or ``-W error``) an exception the scalar path would not raise."""
        return np.errstate(all="ignore")

    # ---- arrays the reward keeps per row ----------------------------------------------------
    # ``like`` is a value of the batch (it says where new arrays live); numpy ignores it.

    @staticmethod
    def owns(x) -> bool:
        return True

    @staticmethod
    def zeros(n: int, like=None):
        return np.zeros(n)

    @staticmethod
    def ones(n: int, like=None):
        return np.ones(n)

    @staticmethod
    def zeros_like(a):
        return np.zeros_like(a)

    @staticmethod
    def stages(n: int, value: int, like=None):
        return np.full(n, value, dtype=np.int64)

    @staticmethod
    def table(values, dtype: str = "float", like=None):
        """A small lookup array (indexed by stage)."""
        return np.asarray(values, dtype={"float": np.float64, "bool": bool, "int": np.int64}[dtype])

    @staticmethod
    def single_value(u):
        """The one value every entry of ``u`` holds (an int), or None when they differ."""
        first = u[0] if len(u) else None
        return None if first is None or not (u == first).all() else int(first)

    @staticmethod
    def lookup(table, index):
        """``table[index]``: a small table (per stage) read at every row's stage."""
        return table[index]

    @staticmethod
    def bools(x):
        return np.asarray(x, dtype=bool)

    @staticmethod
    def floats(x):
        return np.asarray(x, dtype=np.float64)

    @staticmethod
    def rows(x, size: int, like=None):
        """``x`` as a float64 array of shape (size,): a constant is broadcast (and copied)."""
        arr = np.asarray(x, dtype=np.float64)
        if arr.shape != (size,):
            arr = np.broadcast_to(arr, (size,)).copy()
        return arr

    @staticmethod
    def pmax(a, b):
        """Elementwise maximum that propagates NaN (``np.maximum``)."""
        return np.maximum(a, b)

    @staticmethod
    def pmin(a, b):
        return np.minimum(a, b)

    @staticmethod
    def has(mask) -> bool:
        """Whether any row is set, to skip work no row needs (on a GPU torch answers True
        without asking: no device sync)."""
        return bool(mask.any())

    @staticmethod
    def all(mask) -> bool:
        return bool(np.all(mask))

    @staticmethod
    def nonzero(mask) -> list[int]:
        return np.flatnonzero(mask).tolist()

    @staticmethod
    def index(rows, like=None):
        return np.asarray(rows, dtype=np.intp)

    @staticmethod
    def copy(x):
        return np.array(x, copy=True)

    @staticmethod
    def columns(a):
        """The columns of a 2-D array as the rows of a new C-contiguous (A, N) array."""
        return np.array(np.asarray(a).T, order="C", copy=True)

    @staticmethod
    def action(action, like=None):
        return np.asarray(action, dtype=np.float64)

    @staticmethod
    def read(channel: str, key, raw, device=None):
        """A batched state value as a view value: positions as three (N,) columns."""
        return _read_array(channel, key, raw)

    @staticmethod
    def length(value) -> int:
        return len(np.asarray(value))

    @staticmethod
    def take(x, index):
        return np.asarray(x)[index]

    @staticmethod
    def merged(old, new, rows):
        """``old`` with ``rows`` (an index array) taken from ``new``, as a new array."""
        out = np.array(old, copy=True)
        out[rows] = np.asarray(new)[rows]
        return out


class ShapeError(ValueError):
    """A batched value of the wrong shape (engine/state.py turns it into a StateError)."""


def _read_array(channel: str, key, raw):
    if channel == "pos":
        arr = np.asarray(raw, dtype=np.float64)
        if arr.shape[-1:] != (3,) or arr.ndim != 2:
            raise ShapeError(f"expected pos of '{key[1]}' of shape (N, 3), found shape {arr.shape}")
        return (arr[:, 0], arr[:, 1], arr[:, 2])
    arr = np.asarray(raw, dtype=np.bool_ if channel == "contact" else np.float64)
    if arr.ndim != 1:
        raise ShapeError(f"expected {channel} of {', '.join(key[1:])} as an (N,) array, "
                         f"found shape {arr.shape}")
    return arr


SCALAR = _Scalar()
ARRAY = _Array()
