"""Testing a reward before training on it: does every recovery outrank every non-recovery?

Given a descriptor and labelled trajectories (each recovering or not, from the trajectory's
``meta.recovering``), every variant's return on every trajectory is computed by the same
interpreter ``recospec eval`` uses, reset on the trajectory's first state (its trigger). A
variant *ranks* when its smallest return over the recovering trajectories is larger than its
largest over the others; the margin is the difference (docs/rewards.md).

The return is the sum of the rewards, except for the potential variant, whose discounted sum
with its own gamma is what it shapes (it telescopes to gamma^T Phi_T - Phi_0). Penalties are the
spec's, on the actions the trajectory recorded (none recorded: none paid), unless turned off.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from recospec.errors import DescriptorError
from recospec.lang import ir
from recospec.reward.settle import compile_descriptor
from recospec.reward.trajectory import Trajectory


@dataclass
class VariantRanking:
    variant: str
    returns: list[float | None]  # per trajectory; None: its trigger rejects the descriptor
    ranks: bool
    margin: float | None  # min recovering - max other (None: a side is empty or rejected)
    rejected: list[int] = field(default_factory=list)


@dataclass
class RankReport:
    names: list[str]
    recovering: list[bool]
    behaviours: list[str]
    variants: list[VariantRanking]
    penalties: bool

    def variant(self, name: str) -> VariantRanking:
        return next(v for v in self.variants if v.variant == name)

    def to_json(self) -> dict[str, Any]:
        return {
            "penalties": self.penalties,
            "trajectories": [{"name": n, "recovering": r, "behaviour": b}
                             for n, r, b in zip(self.names, self.recovering, self.behaviours)],
            "variants": {v.variant: {"returns": v.returns, "ranks": v.ranks, "margin": v.margin,
                                     "rejected": v.rejected} for v in self.variants},
        }


def episode_return(reward, traj: Trajectory, *, penalties: bool = True) -> float:
    """The return of ``traj`` under ``reward`` (reset on its first state)."""
    reward.reset(traj.states[0])
    discount = reward.gamma if reward.variant == "potential" else 1.0
    total, weight = 0.0, 1.0
    for t in range(len(traj.states) - 1):
        action = traj.actions[t] if penalties else None
        total += weight * float(reward(traj.states[t], action, traj.states[t + 1]).total)
        weight *= discount
    return total


def rank(spec: ir.Spec, descriptor: Any, trajectories: Sequence[Trajectory],
         names: Sequence[str], *, variants: Sequence[str] = ("M2", "M3", "M4", "potential"),
         penalties: bool = True, gamma: float = 0.99) -> RankReport:
    """Every variant's return on every trajectory, and whether each variant ranks."""
    labels = [bool(t.meta.get("recovering", False)) for t in trajectories]
    out = []
    for variant in variants:
        reward = compile_descriptor(spec, descriptor, variant=variant, gamma=gamma)
        returns: list[float | None] = []
        rejected = []
        for i, traj in enumerate(trajectories):
            try:
                returns.append(episode_return(reward, traj, penalties=penalties))
            except DescriptorError:
                returns.append(None)
                rejected.append(i)
        good = [r for r, y in zip(returns, labels) if y]
        bad = [r for r, y in zip(returns, labels) if not y]
        margin = None
        if good and bad and None not in good and None not in bad:
            margin = min(good) - max(bad)
        out.append(VariantRanking(variant, returns, margin is not None and margin > 0, margin,
                                  rejected))
    return RankReport(list(names), labels,
                      [str(t.meta.get("behaviour", "")) for t in trajectories], out, penalties)
