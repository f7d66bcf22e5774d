"""The residual action of the paper's Eq. 1 and the gripper decision.

``a = Pi_A(a_b + beta * scale * clip(a_r, -1, 1))``: the residual is clipped to [-1, 1] before it
is scaled, each action dimension has its own scale, and the sum is projected onto the env's
action space (a ``Box``: clipped to its bounds). ``beta`` is the dispatcher's 0/1 switch.

Fetch's gripper command is effectively on/off: the finger servo targets the current opening
plus the command, so any value above about +0.05 opens fully and any negative value closes
(docs/fetch.md, facts.md). The scripted base commands +-0.2 (``GRIP_COMMAND``); with the paper's
uniform 0.25 a residual would need ``|a_r| > 0.8`` to override it. recospec gives the gripper
dimension its own scale, ``GRIPPER_SCALE = 0.5``: a saturated residual overrides the base with
a margin of 0.3 (``-0.2 + 0.5 = +0.3`` opens), the flip needs ``|a_r[3]| > 0.4``, so PPO's early
exploration noise flips the fingers in fewer steps than a larger scale would, and a residual near
0 leaves the base's command alone. A base that commands +-1 needs a scale of at least 2
(``--gripper-scale 2``). The composition stays exactly Eq. 1; only the scale differs.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from recospec.errors import UsageError

DEFAULT_SCALE = 0.25  # the paper's default residual scale (x, y, z)
GRIPPER_SCALE = 0.5  # see the module docstring: authority over the base's +-0.2 gripper


@dataclass(frozen=True)
class ResidualScales:
    """Per-dimension residual scales; ``fetch()`` is the 4-D Fetch action ``[dx, dy, dz, grip]``."""

    values: tuple[float, ...]

    def __post_init__(self):
        if not self.values:
            raise UsageError("expected at least one residual scale, found none")
        for v in self.values:
            if not np.isfinite(v) or v < 0:
                raise UsageError(f"expected finite residual scales >= 0, found {v!r}")

    @classmethod
    def fetch(cls, xyz: float = DEFAULT_SCALE, gripper: float = GRIPPER_SCALE) -> ResidualScales:
        return cls((float(xyz),) * 3 + (float(gripper),))

    @classmethod
    def uniform(cls, dims: int, scale: float = DEFAULT_SCALE) -> ResidualScales:
        return cls((float(scale),) * int(dims))

    @classmethod
    def for_space(cls, space, xyz: float = DEFAULT_SCALE,
                  gripper: float = GRIPPER_SCALE) -> ResidualScales:
        """Fetch's scales for a 4-D action space, else ``xyz`` on every dimension."""
        dims = int(np.prod(space.shape))
        return cls.fetch(xyz, gripper) if dims == 4 else cls.uniform(dims, xyz)

    def array(self) -> np.ndarray:
        return np.asarray(self.values, dtype=np.float64)


def compose_action(base: np.ndarray, residual: np.ndarray | None, beta: float,
                   scales: Sequence[float] | np.ndarray, low: np.ndarray,
                   high: np.ndarray) -> np.ndarray:
    """Eq. 1: ``clip(a_b + beta * scale * clip(a_r, -1, 1), low, high)``.

    ``residual=None`` (no residual policy) is the base action projected onto the bounds.
    """
    a_b = np.asarray(base, dtype=np.float64)
    if residual is None or beta == 0:
        return np.clip(a_b, low, high)
    a_r = np.clip(np.asarray(residual, dtype=np.float64), -1.0, 1.0)
    if a_r.shape != a_b.shape:
        raise UsageError(f"expected a residual of shape {a_b.shape}, found {a_r.shape}")
    return np.clip(a_b + float(beta) * np.asarray(scales, dtype=np.float64) * a_r, low, high)
