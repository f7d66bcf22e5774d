"""Fused single-state evaluation: several bound expressions as one straight-line function.

A bound expression's closure is a tree of small functions, one call per node, and after a
simulator step every one of them runs with cold caches. For the per-step path a reward
evaluates its terms' potentials (or one stage's gates) together: :func:`fuse` writes them as a
single Python function over the view, one local variable per node, each state key read once,
shared subexpressions once. It computes exactly what the closures compute: an operation is
written inline only where it is marked with an equivalent expression (``bound.inline``), and is
called otherwise; anything built without a record of its parts is called as its closure.
Batches keep the closures (their operations are array calls, not Python overhead).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from recospec.engine.bound import Bound
from recospec.errors import StateError


def _unmeasured():
    raise StateError("expected reset(trigger_state) before evaluation, found none")


def _latched(slot, now):
    if slot.seen is None:
        _unmeasured()
    return bool(slot.seen) or bool(now)


class _Writer:
    def __init__(self) -> None:
        self.lines: list[str] = []
        self.names: dict[str, object] = {"_unmeasured": _unmeasured, "_latched": _latched}
        self._ids: dict[int, str] = {}
        self._memo: dict[int, tuple[Bound, str]] = {}
        self._reads: dict[object, str] = {}
        self._exprs: dict[str, str] = {}

    def name(self, obj: object, prefix: str) -> str:
        """A global of the generated function holding ``obj`` (one name per object)."""
        known = self._ids.get(id(obj))
        if known is not None:
            return known
        n = f"{prefix}{len(self.names)}"
        self.names[n] = obj
        self._ids[id(obj)] = n
        return n

    def local(self, expr: str) -> str:
        """A local holding ``expr``; an expression already written is reused (every expression
        here is a pure function of its arguments, so this is common-subexpression elimination)."""
        n = self._exprs.get(expr)
        if n is None:
            n = self._exprs[expr] = f"t{len(self.lines)}"
            self.lines.append(f"    {n} = {expr}")
        return n

    def const(self, value: object) -> str:
        if type(value) is float and math.isfinite(value):
            return repr(value)  # round-trips exactly
        return self.name(value, "C")

    def apply(self, op: Callable, args: list[str]) -> str:
        """A local holding ``op(*args)``: its marked expression, or a call."""
        template = getattr(op, "inline", None)
        if template is None:
            return self.local(f"{self.name(op, 'F')}({', '.join(args)})")
        uses = {k: self.name(f, "F") for k, f in getattr(op, "uses", {}).items()}
        return self.local(template.format(*args, **uses))

    def emit(self, b: Bound) -> str:
        """The name (or literal) holding ``b``'s value, writing the lines that compute it."""
        hit = self._memo.get(id(b))
        if hit is not None:
            return hit[1]
        if b.is_const:
            out = self.const(b.const)
        elif b.key is not None:
            out = self._reads.get(b.key)
            if out is None:
                out = self._reads[b.key] = self.local(f"v[{self.name(b.key, 'K')}]")
        elif b.trigger is not None:
            s = self.name(b.trigger, "S")
            out = self.local(f"{s}.value if {s}.measured else _unmeasured()")
        elif b.latch is not None and len(b.parts) == 1:
            now = self.emit(b.parts[0])
            out = self.local(f"_latched({self.name(b.latch, 'L')}, {now})")
        elif b.chain:  # a left fold (chains.py): one line per step, no recursion per step
            out = self.emit(b.parts[0])
            for op, part in zip(b.chain, b.parts[1:]):
                out = self.apply(op, [out, self.emit(part)])
        elif b.op is not None and b.parts:
            out = self.apply(b.op, [self.emit(p) for p in b.parts])
        else:
            out = self.local(f"{self.name(b.fn, 'B')}(v)")
        self._memo[id(b)] = (b, out)  # the bound is kept so its id is not reused
        return out


def fuse(items: Sequence[Bound | float], wrap: Callable | None = None) -> Callable[[dict], list]:
    """One function ``f(view) -> [value, ...]`` computing every item on a single state's view.

    An item is a bound expression or a float constant (kept as it is). ``wrap``, when given, is
    applied to each bound's value (the reward's ``sanitize``). A missing key raises the
    ``KeyError`` the closures would.
    """
    w = _Writer()
    results = []
    for item in items:
        if isinstance(item, Bound):
            value = w.emit(item)
            if wrap is not None:
                value = w.apply(wrap, [value])
            results.append(value)
        else:
            results.append(w.const(float(item)))
    body = "\n".join(w.lines)
    source = f"def fused(v):\n{body}\n    return [{', '.join(results)}]\n"
    namespace = dict(w.names)
    exec(_compiled(source), namespace)  # noqa: S102 - our own code
    fused = namespace["fused"]
    fused.source = source
    return fused


_CODE: dict[str, object] = {}


def _compiled(source: str):
    """The code object of a generated source, compiled once: what differs between rewards of
    one shape (entities, at_trigger slots, constants that are not plain floats) is in the
    function's globals, not its text, so the same text recurs across role assignments and
    descriptors, and Python's compile was most of building a reward."""
    code = _CODE.get(source)
    if code is None:
        if len(_CODE) >= 4096:
            _CODE.clear()
        code = _CODE[source] = compile(source, "<recospec fused>", "exec")
    return code
