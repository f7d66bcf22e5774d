"""Left folds as one flat node: ``a + b + ... + z`` grounded without nesting.

Lowering turns ``a + b + c`` into the left-deep tree ``(a + b) + c``, a quantifier over a class
of a thousand instances folds a thousand terms, and ``max`` takes any number of arguments. A
closure per fold step would nest as deep as the chain is long: grounding, evaluating and fusing
it would recurse once per step, and a 500-term sum would exhaust Python's stack. A
:class:`LeftFold` grounds each step as before (the same decisions, the same constant folding)
but keeps the steps in one :class:`~recospec.engine.bound.Bound` whose ``chain`` lists the
operations: its closure runs them in a loop and engine/fuse.py writes them one line each. The
operations and their order are exactly those of the nested tree, so every value is the same,
bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable

from recospec.engine.bound import Bound, Value
from recospec.engine.requirements import Requirements


def _stand_in(v: dict) -> Value:  # pragma: no cover - never called: see LeftFold
    raise RuntimeError("the stand-in for a fold's left operand was evaluated")


class LeftFold:
    """Builds ``op_n(... op_2(op_1(base, x_1), x_2) ..., x_n)`` one step at a time.

    A step is a function of the left operand (a Bound) that grounds one operation on it, as
    the nested code would. While the fold is constant, each result replaces the base. From the
    first step that builds ``op(left, x)`` on a left operand, later steps see a stand-in of the
    right type instead of the fold so far, and each result ``op(stand-in, x)`` is kept as one
    more ``(op, x)``: nothing nests. A step that builds anything else on the stand-in (no spec
    that lints clean does) is done again on the real chain so far, and the fold restarts there.
    """

    def __init__(self, base: Bound):
        self._restart(base)

    def _restart(self, base: Bound) -> None:
        self.base = self.head = base
        self.first: Bound | None = None  # the first recorded step's own Bound
        self.ops: list[Callable] = []
        self.parts: list[Bound] = []

    def push(self, step: Callable[[Bound], Bound]) -> None:
        result = step(self.head)
        if _applies_to(result, self.head):
            if not self.ops:
                self.first = result
            self.ops.append(result.op)
            self.parts.append(result.parts[1])
            self.head = Bound(fn=_stand_in, type=result.type)
        elif self.ops:
            self._restart(step(self.bound()))
        else:
            self._restart(result)

    def bound(self) -> Bound:
        """The fold as one Bound: the base when nothing was recorded, the plain two-operand
        Bound for one step, a chain for more."""
        if not self.ops:
            return self.base
        if len(self.ops) == 1:
            return self.first
        return chain(tuple(self.ops), (self.base, *self.parts), self.head.type)


def _applies_to(result: Bound, left: Bound) -> bool:
    """Whether ``result`` is an operation applied to ``left`` and one more operand."""
    return (not result.is_const and result.op is not None and not result.chain
            and len(result.parts) == 2 and result.parts[0] is left)


def chain(ops: tuple[Callable, ...], parts: tuple[Bound, ...], type_: str) -> Bound:
    """``ops[-1](... ops[0](parts[0], parts[1]) ..., parts[-1])`` as one Bound, run in a loop."""
    keys: set = set()
    triggers: list = []
    latches: list = []
    for p in parts:
        keys.update(p.reads.keys)
        triggers.extend(p.triggers)
        latches.extend(p.latches)
    first = parts[0].fn
    steps = tuple(zip(ops, [p.fn for p in parts[1:]]))

    def fold(v):
        acc = first(v)
        for op, f in steps:
            acc = op(acc, f(v))
        return acc

    return Bound(fn=fold, type=type_, reads=Requirements(frozenset(keys)),
                 triggers=tuple(triggers), latches=tuple(latches), parts=parts, chain=ops)
