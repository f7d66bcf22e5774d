"""Omega(a_r): the action penalties of the residual, and the action history they need.

Four terms, each from the task's ``regularize`` block (docs/language.md): ``lambda1 |a|^2``
(residual), ``lambda2 |a - a'|^2`` (smoothness), ``action_delta |a - a'|_1`` and ``sign_flip``
per dimension whose sign flipped since the last step. The previous action starts at zero at
every trigger. Single actions are summed with Python floats, batches with numpy in the same
order, so both paths agree bit for bit.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from recospec.engine.backends import ARRAY, BIG, SCALAR
from recospec.errors import StateError
from recospec.reward.output import PENALTIES


class ActionPenalties:
    """The penalties of one reward: coefficients, and the last residual action seen."""

    def __init__(self, regularization: Mapping[str, float]):
        self.lambda1 = float(regularization.get("lambda1", 0.0))
        self.lambda2 = float(regularization.get("lambda2", 0.0))
        self.action_delta = float(regularization.get("action_delta", 0.0))
        self.sign_flip = float(regularization.get("sign_flip", 0.0))
        self._prev: np.ndarray | None = None

    def reset(self) -> None:
        """A new trigger: the previous action is zero again."""
        self._prev = None

    def reset_rows(self, rows, xp=ARRAY) -> None:
        """Some rows of a batch were re-triggered: only their previous action is zeroed."""
        prev = self._prev
        if prev is not None and type(prev) is not list:
            prev = xp.copy(prev)
            prev[:, rows] = 0.0  # a batch's previous actions are kept as columns (A, N)
            self._prev = prev

    def __call__(self, action, *, batched: bool, n: int | None = None) -> dict[str, Any]:
        """The penalties of ``action`` (``{}`` for no action: a trace without actions)."""
        if action is None:
            return {}
        values = self.batch(action, n, ARRAY) if batched else self.single(action)
        return dict(zip(PENALTIES, values))

    def batch(self, action, n: int, xp=ARRAY, like=None) -> tuple:
        """The four penalties of a batch of actions (N, A), in :data:`PENALTIES` order, on the
        backend ``xp``; () for no action."""
        if action is None:
            return ()
        a = xp.action(action, like)
        if a.ndim != 2 or a.shape[0] != n:
            raise StateError(f"expected a residual action of shape ({n}, A), found {tuple(a.shape)}")
        columns = xp.columns(a)  # (A, N): each action dimension contiguous, a fresh copy
        prev = self._prev  # kept as columns too
        if (prev is None or type(prev) is list or not xp.owns(prev)
                or tuple(prev.shape) != tuple(columns.shape)):
            prev = xp.zeros_like(columns)
        self._prev = columns
        if a.shape[1] == 0:  # no action dimensions: nothing to penalize
            zero = xp.zeros(n, a)
            return (zero, zero, zero, zero)
        sq = d2 = d1 = flips = None
        for x, p in zip(columns, prev):  # summed column by column: the scalar path's order
            d = x - p
            if sq is None:  # 0 + the first column, exactly (squares and |d| are never -0.0)
                sq, d2, d1, flips = x * x, d * d, xp.absolute(d), xp.to_float(x * p < 0)
            else:
                sq = sq + x * x
                d2 = d2 + d * d
                d1 = d1 + xp.absolute(d)
                flips = flips + (x * p < 0)
        clean = xp.sanitize
        return (clean(self.lambda1 * sq), clean(self.lambda2 * d2),
                clean(self.action_delta * d1), clean(self.sign_flip * flips))

    def single(self, action) -> tuple[float, float, float, float]:
        """The four penalties of one action, in :data:`PENALTIES` order, with Python floats.

        The per-step path: the action is read once into floats (``tolist`` of a float array is
        exact) and the previous one is kept as a list.
        """
        xs = action.tolist() if type(action) is np.ndarray and action.dtype.kind == "f" else None
        if type(xs) is not list or (xs and type(xs[0]) is not float):  # not 1-D
            a = np.asarray(action, dtype=np.float64)
            if a.ndim != 1:
                raise StateError(f"expected a residual action of shape (A,), found {a.shape}")
            xs = a.tolist()
        prev = self._prev
        if type(prev) is not list or len(prev) != len(xs):
            prev = [0.0] * len(xs)
        self._prev = xs
        sq = d2 = d1 = 0.0
        flips = 0
        for x, p in zip(xs, prev):
            sq += x * x
            d = x - p
            d2 += d * d
            d1 += abs(d)
            if x * p < 0:
                flips += 1
        out = (self.lambda1 * sq, self.lambda2 * d2, self.action_delta * d1,
               self.sign_flip * flips)
        for value in out:
            if not -BIG <= value <= BIG:  # NaN or beyond the clip: sanitize all four
                clean = SCALAR.sanitize
                return tuple(clean(v) for v in out)
        return out
