"""What one evaluation of a compiled reward returns: the total, each term, each penalty."""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Any

import numpy as np

PENALTIES = ("residual", "smoothness", "action_delta", "sign_flip")


TERM_FIELDS = ("phi", "next_phi", "delta", "gate", "contribution")


@dataclass
class TermValue:
    """One term of one evaluation: potentials before/after, gate, and what it added."""

    phi: Any
    next_phi: Any
    delta: Any
    gate: Any
    contribution: Any


@dataclass
class RewardOutput:
    """One evaluation. ``stage`` is the tracked stage the step was scored in, ``next_stage``
    the one the recovery is in after it (names for a single state, indices into
    ``CompiledReward.stage_names`` for a batch; None when no stage is tracked);
    ``stage_reward`` is what the stage machine paid in the step: in M4 the ``pays`` of every
    stage completed, in the potential variant its stage part gamma * rank(u') - rank(u)."""

    total: Any
    terms: dict[str, TermValue] = field(default_factory=dict)
    penalties: dict[str, Any] = field(default_factory=dict)
    stage: Any = None
    next_stage: Any = None
    stage_reward: Any = 0.0
    potential: Any = None  # potential variant: (Phi(s, u), Phi(s', u')), else None

    def as_info(self, prefix: str = "reco") -> dict[str, Any]:
        """Flat keys for a Gymnasium ``info`` dict (and TensorBoard)."""
        info: dict[str, Any] = {_info_key(prefix, "total"): self.total}
        for name, t in self.terms.items():
            info[_info_key(prefix, "term", name, "delta")] = t.delta
            info[_info_key(prefix, "term", name, "gate")] = t.gate
            info[_info_key(prefix, "term", name, "contribution")] = t.contribution
        for name, value in self.penalties.items():
            info[_info_key(prefix, "penalty", name)] = value
        if self.next_stage is not None:
            info[_info_key(prefix, "stage")] = self.next_stage
            info[_info_key(prefix, "stage_reward")] = self.stage_reward
        return info

    def to_json(self) -> dict:
        def plain(x):
            return x.tolist() if isinstance(x, np.ndarray) else x

        return {
            "total": plain(self.total),
            "terms": {
                n: {k: plain(getattr(t, k)) for k in ("phi", "next_phi", "delta", "gate", "contribution")}
                for n, t in self.terms.items()
            },
            "penalties": {k: plain(v) for k, v in self.penalties.items()},
            "stage": plain(self.stage),
            "next_stage": plain(self.next_stage),
            "stage_reward": plain(self.stage_reward),
        }


@functools.lru_cache(maxsize=4096)
def _info_key(*parts: str) -> str:
    return "/".join(parts)
