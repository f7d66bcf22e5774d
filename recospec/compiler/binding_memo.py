"""The compiler's binding steps remembered: roles, terms, gates, stage machine and fingerprint.

Steps 5 to 8 of the check (docs/compiler.md) are a pure function of the spec and of what the
descriptor says, its confidence aside: task, failure, stage, entity labels, mask, variant and
gamma. A VLM asked every few steps about one failure sends the same answer again and again,
its confidence changing, so the binding it compiles to is worth keeping. A repeat replays the
result, the reasons and the notes of the first compilation; the spec is held by identity (IR
nodes are frozen), and the memo is cleared when full.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

MAX_ENTRIES = 1024
MAX_SPECS = 16  # specs held alive by the memo (a spec built per call must not pile up)


@dataclass
class BoundReward:
    """What the binding steps gave for one key: (roles, terms, stages, completions, pays), the
    reasons and notes they added, and the plan's fingerprint once a plan was made."""

    result: tuple
    reasons: tuple
    unlisted: dict = field(default_factory=dict)
    notes: tuple = ()
    fingerprint: str | None = None


def binding_key(desc: Any, task, failure, stage: str, variant: str, gamma: float):
    """Everything the binding steps read, as a hashable key (None when a value is not
    hashable). Mask entries keep their type and spelling (``repr``): ``true``, ``1`` and ``1.0``
    select alike, as do ``0.0`` and ``-0.0``, but a reason shows them as given."""
    entities = desc.entities
    mask = desc.reward_mask
    key = (task.name, failure.name, stage, variant, gamma,
           None if entities is None else tuple(entities),
           None if mask is None else tuple((type(v).__name__, repr(v)) for v in mask))
    try:
        hash(key)
    except TypeError:
        return None
    return key


class _Bindings:
    def __init__(self) -> None:
        self._specs: dict[int, tuple[Any, dict]] = {}
        self._size = 0

    def get(self, spec, key) -> BoundReward | None:
        if key is None:
            return None
        held = self._specs.get(id(spec))
        if held is None or held[0] is not spec:
            return None
        return held[1].get(key)

    def put(self, spec, key, value: BoundReward) -> BoundReward | None:
        if key is None:
            return None
        held = self._specs.get(id(spec))
        fresh = held is None or held[0] is not spec
        if self._size >= MAX_ENTRIES or (fresh and len(self._specs) >= MAX_SPECS):
            self.clear()
            fresh = True
        if fresh:
            held = self._specs[id(spec)] = (spec, {})  # the spec kept alive: its id stays its own
        held[1][key] = value
        self._size += 1
        return value

    def clear(self) -> None:
        self._specs.clear()
        self._size = 0


BINDINGS = _Bindings()
