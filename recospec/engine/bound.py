"""A bound expression: a closure over a state view, its type, what it reads, its constant."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from recospec.engine.requirements import NO_REQUIREMENTS, Requirements
from recospec.errors import RecoError

Value = Any  # float | bool | tuple[float, float, float] | np.ndarray | tuple of arrays
Fn = Callable[[dict], Value]


class GroundingError(RecoError):
    """An expression could not be grounded to concrete entities (a spec/binding mismatch)."""


@dataclass(frozen=True, eq=False)
class Bound:
    """A bound expression: its closure, result type, what it reads, and its value if constant.

    Compared and hashed by identity (``eq=False``): a field-wise ``==`` would walk the parts,
    as deep as the expression, and two closures are never the same value anyway.
    """

    fn: Fn
    type: str  # "number" | "bool" | "vector" | "entity"
    reads: Requirements = NO_REQUIREMENTS
    const: Value = None
    is_const: bool = False
    entity: str | None = None  # for type == "entity"
    triggers: tuple[TriggerSlot, ...] = ()
    latches: tuple[LatchSlot, ...] = ()
    # how it was built, for engine/fuse.py: ``op`` applied to ``parts``, a state ``key`` read,
    # the value of an ``at_trigger`` slot / a ``latched`` memory (of ``parts[0]``), or a left
    # fold: ``chain[i]`` applied in turn to the value so far and ``parts[i + 1]`` (chains.py)
    op: Callable | None = None
    parts: tuple[Bound, ...] = ()
    chain: tuple[Callable, ...] = ()
    key: Any = None
    trigger: TriggerSlot | None = None
    latch: LatchSlot | None = None


def inline(template: str) -> Callable[[Callable], Callable]:
    """Mark an operation with the Python expression that computes exactly what it returns, for
    the fused single-state path (engine/fuse.py): ``{0}``, ``{1}``... are its arguments, each a
    plain name there. Unmarked operations are called."""
    def mark(fn: Callable) -> Callable:
        fn.inline = template
        return fn

    return mark


class TriggerSlot:
    """The value of ``at_trigger(expr)``: measured by :meth:`measure`, read by the closure."""

    __slots__ = ("inner", "measured", "value")

    def __init__(self, inner: Bound):
        self.inner = inner
        self.value: Value = None
        self.measured = False

    def measure(self, view: dict) -> None:
        self.value = self.inner.fn(view)
        self.measured = True


class LatchSlot:
    """The memory of ``latched(p)``: whether ``p`` held at any step since the trigger.

    The reward resets it on the trigger state and updates it with every next state it scores;
    the closure reads ``seen or p(s)``. For a batch, ``seen`` is one bool per row.
    """

    __slots__ = ("inner", "seen")

    def __init__(self, inner: Bound):
        self.inner = inner
        self.seen: Value = None

    def reset(self, view: dict, ops) -> None:
        self.seen = _as_bool(self.inner.fn(view), ops)

    def update(self, view: dict, ops) -> None:
        self.seen = ops.lor(self.seen, _as_bool(self.inner.fn(view), ops))


def _as_bool(value: Value, ops) -> Value:
    return ops.bools(value) if ops.batched else bool(value)


def _const(value: Value, type_: str) -> Bound:
    return Bound(fn=lambda v, _c=value: _c, type=type_, const=value, is_const=True)


