"""The oracle residual: the best correction a residual of bounded authority can add to the base.

A trained residual can do no better than the best residual, so before reading a training result
it helps to know what the best one achieves (docs/results/ceiling.md). The oracle is
hand-written and privileged: it reads the simulator's observation and the base's own job (the
phase it is in and the weakness it carries) and asks the base for the action that phase would
command without the weakness (:meth:`ScriptedBasePolicy.ideal_action`: the true grasp point,
the full reach, the release, the push on the lid). Its residual is the difference, scaled and
clipped to Eq. 1's bounds::

    a_r = clip((a_ideal - a_b) / scale, -1, 1)
    a   = compose_action(a_b, a_r, beta=1, scale)   # recospec/train/residual.py, as in training

Where the base has no weakness the two actions agree and ``a_r`` is 0. Where the difference is
larger than the scale allows (a base moving at full speed, a weakness larger than 3.1 cm at the
base's gain of 8) the oracle is clipped like any residual: that is the ceiling.
"""

from __future__ import annotations

import numpy as np

from recospec.fetch.base_policy import ScriptedBasePolicy


class OracleResidual:
    """``residual(obs, a_b)``: the bounded residual that undoes ``base``'s weakness now."""

    def __init__(self, base: ScriptedBasePolicy, scales):
        self.base = base
        self.scales = np.asarray(scales, dtype=np.float64)

    def residual(self, observation, base_action) -> np.ndarray:
        """Call after ``base.act(observation)`` returned ``base_action``."""
        ideal = np.asarray(self.base.ideal_action(observation), dtype=np.float64)
        gap = ideal - np.asarray(base_action, dtype=np.float64)
        return np.clip(gap / np.maximum(self.scales, 1e-9), -1.0, 1.0)
