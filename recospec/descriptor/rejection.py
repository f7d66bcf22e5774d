"""Rejection reasons as data: what the compiler returns instead of a reward.

A VLM loop can re-prompt with these: each reason has a stable code, the JSON path of the field,
the offending value, a message ("expected X, found Y") and a hint. docs/rejections.md lists the
codes; ``REJECTION_CODES`` is the machine-readable list.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict

RejectionCode = Literal[
    "invalid_json",
    "too_large",
    "schema",
    "unknown_task",
    "unknown_failure",
    "unknown_stage",
    "low_confidence",
    "mask_length",
    "mask_not_binary",
    "unresolved_entity",
    "ambiguous_entity",
    "missing_role",
    "empty_reward",
]

REJECTION_CODES: tuple[str, ...] = RejectionCode.__args__  # type: ignore[attr-defined]


class Reason(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    code: RejectionCode
    field: str  # JSON path into the descriptor, e.g. "$.reward_mask[2]"; "$" for the whole
    value: Any = None
    message: str
    hint: str | None = None

    def render(self) -> str:
        text = f"[{self.code}] {self.field}: {self.message}"
        return text + (f" (hint: {self.hint})" if self.hint else "")


class Rejection(BaseModel):
    """Every reason a descriptor was refused; ``codes`` is handy for tests and dashboards."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    reasons: tuple[Reason, ...]
    task: str | None = None

    @property
    def codes(self) -> tuple[str, ...]:
        return tuple(r.code for r in self.reasons)

    def __str__(self) -> str:
        head = f"descriptor rejected ({len(self.reasons)} reason(s))"
        return head + "".join(f"\n  {r.render()}" for r in self.reasons)

    def to_json(self) -> dict:
        return self.model_dump(mode="json")
