"""The two backends of one semantics: Python floats for single states, numpy for batches.

Vectors are 3-tuples in both (of floats, or of arrays), so every arithmetic closure is shared
and the batched result is bit-identical to the per-step one. Division, ``sqrt``, ``max`` and
``min`` are defined so that both backends agree on zero, NaN and infinity (docs/compiler.md).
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


class _Scalar:
    batched = False

    @staticmethod
    @inline(f"({{0}} / {{1}} if {{1}} >= {EPS!r} or {{1}} <= {-EPS!r} else {{_div}}({{0}}, {{1}}))")
    def div(a, b):
        if not (b >= EPS or b <= -EPS):
            b = -EPS if b < 0 or math.isnan(b) else EPS
        return a / b

    @staticmethod
    @inline("({1} if {1} > {0} else {0})")  # max(a, b) exactly: b only when b > a
    def maximum(a, b):
        return max(a, b)

    @staticmethod
    @inline("({1} if {1} < {0} else {0})")  # min(a, b) exactly: b only when b < a
    def minimum(a, b):
        return min(a, b)

    @staticmethod
    def sqrt(x):
        return math.sqrt(x) if x >= 0 else 0.0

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
        return 0.0 if x != x else BIG if x > 0 else -BIG


_Scalar.div.uses = {"_div": _Scalar.div}
_Scalar.sanitize.uses = {"_sanitize": _Scalar.sanitize}


class _Array:
    batched = True

    @staticmethod
    def div(a, b):
        b = np.asarray(b, dtype=np.float64)
        ok = np.abs(b) >= EPS
        safe = np.where(ok, b, np.where(b >= 0, EPS, -EPS))
        return a / safe

    @staticmethod
    def maximum(a, b):
        return np.where(a >= b, a, b)

    @staticmethod
    def minimum(a, b):
        return np.where(a <= b, a, b)

    @staticmethod
    def sqrt(x):
        x = np.asarray(x, dtype=np.float64)
        return np.sqrt(np.where(x >= 0, x, 0.0))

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
        x = np.asarray(x, dtype=np.float64)
        return np.where(np.isnan(x), 0.0, np.clip(x, -BIG, BIG))  # NaN -> 0, +-inf -> +-BIG


SCALAR = _Scalar()
ARRAY = _Array()
