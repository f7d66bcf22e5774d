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
    model_config = ConfigDict(frozen=True, extra="forbid", defer_build=True)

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

    model_config = ConfigDict(frozen=True, extra="forbid", defer_build=True)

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


# ---- bounded rejections ------------------------------------------------------------------------

#: Reasons of one code listed in a rejection; the rest are counted in one more reason. A
#: descriptor of 76,000 misspelled labels would otherwise cost a did-you-mean search and three
#: printed lines each (issue 14, class 11); a VLM is re-prompted with 20 reasons at most anyway.
MAX_REASONS_PER_CODE = 32


def more_reasons(code: str, fields: list[str]) -> Reason:
    """The one reason standing for ``fields``, reasons of ``code`` past the listed ones."""
    span = fields[0] if len(fields) == 1 else f"{fields[0]} .. {fields[-1]}"
    return Reason(code=code, field=_common_path(fields), value=len(fields),
                  message=f"expected at most {MAX_REASONS_PER_CODE} {code} reasons listed, "
                          f"found {len(fields)} more ({span})",
                  hint="fix the ones listed first: the others are of the same kind")


def with_unlisted(reasons: list[Reason], unlisted: dict[str, list[str]]) -> tuple[Reason, ...]:
    """``reasons`` and, right after each code's last listed reason, one :func:`more_reasons`
    for the fields of that code that were only counted (``unlisted``: code -> fields)."""
    last = {r.code: i for i, r in enumerate(reasons)}
    out = list(reasons)
    for code, fields in sorted(unlisted.items(), key=lambda kv: -last.get(kv[0], -1)):
        out.insert(last.get(code, len(out) - 1) + 1, more_reasons(code, fields))
    return tuple(out)


def dedupe_reasons(reasons: list[Reason]) -> list[Reason]:
    """``reasons`` without repeats of one (code, field, message): a role reported for each of
    the two components that need it is one reason."""
    seen, out = set(), []
    for r in reasons:
        key = (r.code, r.field, r.message)
        if key not in seen:
            seen.add(key)
            out.append(r)
    return out


def _common_path(fields: list[str]) -> str:
    """``$.entities`` for ``$.entities[3]`` .. ``$.entities[9]``; ``$`` when they share less."""
    first = fields[0].split("[")[0]
    return first if all(f.split("[")[0] == first for f in fields) else "$"
