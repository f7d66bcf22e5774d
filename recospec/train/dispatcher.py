"""The deployment rule of the paper (section 4.1): which residual acts, and when.

    beta_t = 1[rho_t >= tau_deploy and c_t in C_train]

The base policy acts by default. Every ``interval`` env steps the detector is asked; when it
reports a failure category, normalized to the task's vocabulary, with confidence at or above
the deployment threshold, *and* the library holds a trained policy for that category, that
policy's residual is switched on (beta = 1) until the next query; otherwise the base acts alone
(beta = 0). A descriptor that is not a dict, names no known category or carries a confidence
that is not a finite number never activates anything.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from recospec.errors import UsageError
from recospec.lang.labels import normalize_label


def activation(confidence: float, category: str | None, trained, threshold: float) -> int:
    """The paper's beta_t: 1 exactly when confidence >= threshold and the category is trained."""
    return int(category is not None and category in trained and confidence >= threshold)


@dataclass(frozen=True)
class Decision:
    beta: int
    category: str | None = None
    confidence: float | None = None
    policy: Any = None
    queried: bool = False


NO_RECOVERY = Decision(0)


class Dispatcher:
    """Apply :func:`activation` at a fixed monitoring interval.

    Args:
        task: the task's IR (its failure names and aliases normalize detector labels).
        policies: category -> residual actor (anything with ``act(latent)``), the trained set
            C_train.
        threshold: tau_deploy.
        interval: env steps between detector queries (1: every step).
    """

    def __init__(self, task, policies: Mapping[str, Any], threshold: float, interval: int = 1):
        if interval < 1:
            raise UsageError(f"expected a monitoring interval >= 1, found {interval}")
        if not (0.0 <= threshold <= 1.0):
            raise UsageError(f"expected a deployment threshold in [0, 1], found {threshold}")
        from recospec.compiler.vocabulary import vocabulary

        self.vocab = vocabulary(task).failures
        self.policies = dict(policies)
        unknown = [c for c in self.policies if c not in self.vocab.values()]
        if unknown:
            raise UsageError(f"expected policies for failures of task {task.name}, found {unknown}")
        self.threshold = float(threshold)
        self.interval = int(interval)
        self.current = NO_RECOVERY

    def category(self, label: Any) -> str | None:
        if not isinstance(label, str):
            return None
        return self.vocab.get(normalize_label(label))

    def decide(self, descriptor: Mapping[str, Any] | None) -> Decision:
        """The decision for one detector answer (None: nothing detected)."""
        if not isinstance(descriptor, Mapping):
            return Decision(0, queried=True)
        category = self.category(descriptor.get("failure"))
        confidence = descriptor.get("confidence")
        if isinstance(confidence, bool) or not isinstance(confidence, (int, float)) \
                or not math.isfinite(confidence):
            return Decision(0, category, None, queried=True)
        beta = activation(float(confidence), category, self.policies, self.threshold)
        return Decision(beta, category, float(confidence),
                        self.policies[category] if beta else None, queried=True)

    def due(self, step: int) -> bool:
        return step % self.interval == 0

    def step(self, t: int, detect) -> Decision:
        """At step ``t``: query ``detect()`` when due, else keep the last decision."""
        if self.due(t):
            self.current = self.decide(detect())
        return self.current

    def reset(self) -> None:
        self.current = NO_RECOVERY
