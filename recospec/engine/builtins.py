"""How each builtin of the language's table (lang/builtins.py) is grounded into a closure.

The table of names, signatures and whether a builtin reads state is the language's; this is
the implementation of each entry, and the two must name the same builtins (checked on import
and in tests/engine/test_builtins.py).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

from recospec.engine.bound import Bound, GroundingError, LatchSlot, TriggerSlot, inline
from recospec.engine.chains import LeftFold
from recospec.errors import StateError
from recospec.lang import ir
from recospec.lang.builtins import BUILTINS

if TYPE_CHECKING:  # pragma: no cover
    from recospec.engine.closures import Grounder


def _bi_pos(b: Grounder, e: ir.Call, names) -> Bound:
    return b._read(("pos", b._entity(e.args[0], names)), "vector")


def _bi_angle(b: Grounder, e: ir.Call, names) -> Bound:
    return b._read(("angle", b._entity(e.args[0], names)), "number")


def _bi_q_grasp(b: Grounder, e: ir.Call, names) -> Bound:
    g, o = (b._entity(a, names) for a in e.args)
    return b._read(("grasp", g, o), "number")


def _bi_contact(b: Grounder, e: ir.Call, names) -> Bound:
    x, y = sorted(b._entity(a, names) for a in e.args)
    return b._read(("contact", x, y), "bool")


def _bi_touched(b: Grounder, e: ir.Call, names) -> Bound:
    x, y = sorted((b.gripper(), b._entity(e.args[0], names)))
    return b._read(("contact", x, y), "bool")


def _bi_held(b: Grounder, e: ir.Call, names) -> Bound:
    return b._read(("grasp", b.gripper(), b._entity(e.args[0], names)), "number")


def _bi_goal(b: Grounder, e: ir.Call, names) -> Bound:
    entity = b._entity(e.args[0], names)
    info = b.entities.get(entity)
    if info is None or info.goal is None:
        raise GroundingError(f"expected a goal for '{entity}', found none")
    return Bound(fn=lambda v, _g=info.goal: _g, type="entity", const=info.goal, is_const=True,
                 entity=info.goal)


_NORMS: dict[int, Callable] = {}


def _norm_of(ops) -> Callable:
    """The Euclidean norm of a vector with the backend's sqrt, one function per backend."""
    norm = _NORMS.get(id(ops))
    if norm is None:
        sqrt = ops.sqrt

        @inline("{_sqrt}({0}[0] * {0}[0] + {0}[1] * {0}[1] + {0}[2] * {0}[2])")
        def norm(a):
            return sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])

        norm.uses = {"_sqrt": sqrt}
        norm = _NORMS.setdefault(id(ops), norm)
    return norm


def _bi_norm(b: Grounder, e: ir.Call, names) -> Bound:
    v = b._bind(e.args[0], names)
    return b._fold(_norm_of(b.ops), "number", [v])


def _bi_unary(name: str):
    def builtin(b: Grounder, e: ir.Call, names) -> Bound:
        return b._fold(getattr(b.ops, name), "number", [b._number(e.args[0], names)])

    return builtin


def _bi_extremum(name: str):
    def builtin(b: Grounder, e: ir.Call, names) -> Bound:
        fn = getattr(b.ops, name)
        parts = [b._number(a, names) for a in e.args]
        fold = LeftFold(parts[0])  # max(a, b, c) is max(max(a, b), c), one node however long
        for p in parts[1:]:
            fold.push(lambda left, _p=p: b._fold(fn, "number", [left, _p]))
        return fold.bound()

    return builtin


def _bi_clip(b: Grounder, e: ir.Call, names) -> Bound:
    x, lo, hi = (b._number(a, names) for a in e.args)
    ops = b.ops
    return b._fold(lambda v, l, h: ops.minimum(ops.maximum(v, l), h), "number", [x, lo, hi])


def _bi_select(b: Grounder, e: ir.Call, names) -> Bound:
    c, x, y = (b._bind(a, names) for a in e.args)
    if c.is_const and c.type == "bool":  # a Python or a numpy bool: every backend folds it
        return x if bool(c.const) else y
    ops = b.ops
    if x.type == "vector":
        op = lambda cc, p, q: tuple(ops.where(cc, p[i], q[i]) for i in range(3))
        return b._fold(op, "vector", [c, x, y])
    return b._fold(ops.where, x.type, [c, x, y])


def _bi_at_trigger(b: Grounder, e: ir.Call, names) -> Bound:
    inner = b._bind(e.args[0], names)
    if inner.is_const:
        return inner
    slot = TriggerSlot(inner)

    def read(v, _s=slot):
        if not _s.measured:
            raise StateError("expected reset(trigger_state) before evaluation, found none")
        return _s.value

    return Bound(fn=read, type=inner.type, reads=inner.reads, triggers=(slot,), trigger=slot)


def _bi_latched(b: Grounder, e: ir.Call, names) -> Bound:
    inner = b._bind(e.args[0], names)
    if inner.is_const:
        return inner
    slot = LatchSlot(inner)
    lor, now = b.ops.lor, inner.fn

    def read(v, _s=slot):
        if _s.seen is None:
            raise StateError("expected reset(trigger_state) before evaluation, found none")
        return lor(_s.seen, now(v))

    return Bound(fn=read, type="bool", reads=inner.reads, triggers=inner.triggers,
                 latches=inner.latches + (slot,), latch=slot, parts=(inner,))


IMPLEMENTATIONS: dict[str, Callable[[Grounder, ir.Call, dict], Bound]] = {
    "pos": _bi_pos,
    "angle": _bi_angle,
    "q_grasp": _bi_q_grasp,
    "contact": _bi_contact,
    "touched": _bi_touched,
    "held": _bi_held,
    "goal": _bi_goal,
    "norm": _bi_norm,
    "abs": _bi_unary("absolute"),
    "sqrt": _bi_unary("sqrt"),
    "min": _bi_extremum("minimum"),
    "max": _bi_extremum("maximum"),
    "clip": _bi_clip,
    "select": _bi_select,
    "at_trigger": _bi_at_trigger,
    "latched": _bi_latched,
}


if set(IMPLEMENTATIONS) != set(BUILTINS):  # pragma: no cover - a broken build, not bad input
    raise ImportError(
        "the builtins table and its implementations disagree: "
        f"{sorted(set(IMPLEMENTATIONS) ^ set(BUILTINS))}"
    )
