"""A compiled reward on one state at a time: Python floats, the fused closures (engine/fuse.py).

The batched evaluation (reward/batch.py) does the same operations in the same order, so a batch
row equals the single evaluation of that row bit for bit.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from recospec.engine.backends import SCALAR
from recospec.errors import StateError
from recospec.reward.bundle import OFF, Bundle
from recospec.reward.output import RewardOutput

if TYPE_CHECKING:  # pragma: no cover
    from recospec.reward.compiled import CompiledReward


def potentials(bundle: Bundle, view: dict) -> list[float]:
    """Every term's potential on a single state's view (one fused function, sanitized)."""
    try:
        return bundle.potentials(view)
    except KeyError as exc:  # a view missing a key the reward reads (make_view checks states)
        raise StateError(f"expected {exc.args[0]!r} in the state view, found none") from None


def evaluate(self: CompiledReward, bundle: Bundle, view: dict, phis: list[float], action,
             next_view: dict, next_phis: list[float]) -> RewardOutput:
    """R(s, a_r, s') on single states, given both views and their potentials; moves the
    reward's stage and memories on."""
    u = self._u
    names = self.stage_names
    nu = bundle.advance(u, next_view) if names and bundle.advances else u
    gates = bundle.gates(u, view)
    total = 0.0
    if self.variant == "potential":
        ngates = bundle.gates(nu, next_view)
        now = shares(bundle, u, gates, phis)
        after = shares(bundle, nu, ngates, next_phis)
        sanitize, gamma = SCALAR.sanitize, self.gamma
        contributions = [sanitize(gamma * nc - c) for c, nc in zip(now, after)]
        for contribution in contributions:
            total += contribution
        staged = gamma * nu - u if names else 0.0
        rank, nrank = (u, nu) if names else (0, 0)
        potential = (rank + sum(now), nrank + sum(after))
    else:
        potential = None
        contributions = [g * (nphi - phi) for g, phi, nphi in zip(gates, phis, next_phis)]
        for contribution in contributions:
            total += contribution
        staged = self._paid[nu] - self._paid[u] if names else 0.0
    total += staged
    if bundle.latches:
        bundle.remember(next_view)
    self._u = nu
    penalties = None if action is None else self.penalties.single(action)
    if penalties is not None:
        for value in penalties:
            total -= value
    return RewardOutput.packed(
        SCALAR.sanitize(total), bundle.names, phis, next_phis, gates, contributions,
        penalties, names[u] if names else None, names[nu] if names else None, staged,
        potential)


def shares(bundle: Bundle, u: int, gates, phis) -> list:
    """Each term's share of progress within stage ``u`` (potential variant, a single state): its
    gated potential clipped to [0, 1], over the number of terms on in that stage; 0 when off.
    (A batch's: reward/batch.py.)"""
    stages = bundle.stages
    if stages and u >= stages:
        return [0.0] * len(phis)
    on = [not (t.gates and t.gates[u] is OFF) for t in bundle.terms]
    count = sum(on)
    up, down = SCALAR.maximum, SCALAR.minimum  # the builtin clip's rule, as a batch clips
    return [down(up(g * phi, 0.0), 1.0) / count if o else 0.0
            for o, g, phi in zip(on, gates, phis)]
