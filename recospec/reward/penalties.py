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

from recospec.engine.backends import ARRAY, SCALAR
from recospec.errors import StateError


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

    def reset_rows(self, rows: np.ndarray) -> None:
        """Some rows of a batch were re-triggered: only their previous action is zeroed."""
        if self._prev is not None:
            prev = self._prev.copy()
            prev[rows] = 0.0
            self._prev = prev

    def __call__(self, action, *, batched: bool, n: int | None = None) -> dict[str, Any]:
        """The penalties of ``action`` (``{}`` for no action: a trace without actions)."""
        if action is None:
            return {}
        a = np.asarray(action, dtype=np.float64)
        expected_ndim = 2 if batched else 1
        if a.ndim != expected_ndim or (batched and a.shape[0] != n):
            want = f"({n}, A)" if batched else "(A,)"
            raise StateError(f"expected a residual action of shape {want}, found {a.shape}")
        prev = self._prev
        if prev is None or prev.shape != a.shape:
            prev = np.zeros_like(a)
        self._prev = a.copy()
        if batched:
            return self._batch(a, prev)
        sq = d2 = d1 = 0.0
        flips = 0
        for x, p in zip(a.tolist(), prev.tolist()):
            sq += x * x
            d = x - p
            d2 += d * d
            d1 += abs(d)
            flips += 1 if x * p < 0 else 0
        return self._scaled(SCALAR.sanitize, sq, d2, d1, flips)

    def _batch(self, a: np.ndarray, prev: np.ndarray) -> dict[str, Any]:
        n, dims = a.shape
        sq = np.zeros(n)
        d2 = np.zeros(n)
        d1 = np.zeros(n)
        flips = np.zeros(n)
        columns, prev_columns = np.ascontiguousarray(a.T), np.ascontiguousarray(prev.T)
        for i in range(dims):  # summed in the same order as the scalar path
            x, p = columns[i], prev_columns[i]
            d = x - p
            sq = sq + x * x
            d2 = d2 + d * d
            d1 = d1 + np.abs(d)
            flips = flips + (x * p < 0)
        return self._scaled(ARRAY.sanitize, sq, d2, d1, flips)

    def _scaled(self, sanitize, sq, d2, d1, flips) -> dict[str, Any]:
        return {
            "residual": sanitize(self.lambda1 * sq),
            "smoothness": sanitize(self.lambda2 * d2),
            "action_delta": sanitize(self.action_delta * d1),
            "sign_flip": sanitize(self.sign_flip * flips),
        }
