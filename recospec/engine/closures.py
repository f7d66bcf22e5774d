"""Grounding: IR expressions bound to concrete entities, compiled into closures over a state.

Grounding happens once: entity references, goals, static attributes, quantifiers and calls to
components/gates/defs are all resolved when an expression is grounded, and whatever reads no
state is folded to a constant. What remains is a tree of small Python closures over a *view* of
the state (a dict keyed by ``(channel, entity...)``, engine/state.py), for one of the two
backends of engine/backends.py.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from contextlib import contextmanager

from recospec.engine.backends import SCALAR
from recospec.engine.bound import Bound, Fn, GroundingError, _const, inline
from recospec.engine.builtins import IMPLEMENTATIONS
from recospec.engine.chains import LeftFold
from recospec.engine.entities import task_entities
from recospec.engine.requirements import NO_REQUIREMENTS, Key, Requirements
from recospec.lang import ir
from recospec.lang.nesting import MAX_NESTING


class Grounder:
    """Grounds IR expressions of one task in concrete entities, for one backend."""

    def __init__(self, spec: ir.Spec, task: ir.TaskDecl, backend=SCALAR):
        self.spec = spec
        self.task = task
        self.ops = backend
        self.entities = task_entities(spec, task)
        self.classes = {c.name: c.instances for c in task.classes}
        self._stack: list[str] = []

    # ---- entry points ---------------------------------------------------------------

    def bind(self, expr: ir.Expr, names: Mapping[str, str] | None = None) -> Bound:
        with _depth_guard():
            return self._bind(expr, dict(names or {}))

    def bind_call(self, func: str, args: tuple[str, ...]) -> Bound:
        """A component/gate/def applied to concrete entity names (used for term potentials)."""
        decl = self.spec.functions.get(func)
        if decl is None:
            raise GroundingError(f"expected a component, gate or def named '{func}', found none")
        with _depth_guard():
            return self._inline(decl, args)

    # ---- dispatch -------------------------------------------------------------------

    def _bind(self, e: ir.Expr, names: dict[str, str]) -> Bound:
        method = getattr(self, f"_b_{e.node}")
        return method(e, names)

    def _b_num(self, e: ir.Num, names) -> Bound:
        return _const(float(e.value), "number")

    def _b_bool(self, e: ir.Bool, names) -> Bound:
        return _const(bool(e.value), "bool")

    def _b_ref(self, e: ir.Ref, names) -> Bound:
        entity = names.get(e.name)
        if entity is None and e.name in self.entities:
            entity = e.name
        if entity is None:
            raise GroundingError(f"expected a bound entity for '{e.name}', found none")
        return Bound(fn=lambda v, _e=entity: _e, type="entity", const=entity, is_const=True,
                     entity=entity)

    def _b_vector(self, e: ir.Vector, names) -> Bound:
        parts = [self._number(i, names) for i in e.items]
        if all(p.is_const for p in parts):
            return _const(tuple(p.const for p in parts), "vector")
        fa, fb, fc = (p.fn for p in parts)
        return self._derived(lambda v: (fa(v), fb(v), fc(v)), "vector", parts, _vector3)

    def _b_unary(self, e: ir.Unary, names) -> Bound:
        x = self._bind(e.operand, names)
        ops = self.ops
        if e.op == "not":
            return self._fold(ops.lnot, "bool", [x])
        if x.type == "vector":
            return self._fold(_vneg, "vector", [x])
        return self._fold(_neg, "number", [x])

    def _b_binary(self, e: ir.Binary, names) -> Bound:
        # ``a + b + c ...`` lowers to a left-deep tree as long as the chain: walk its left spine
        # in a loop and fold it into one chain node (chains.py), so no length exhausts the stack
        spine: list[ir.Binary] = []
        node: ir.Expr = e
        while isinstance(node, ir.Binary):
            spine.append(node)
            node = node.left
        fold = LeftFold(self._bind(node, names))
        for b in reversed(spine):
            right = self._bind(b.right, names)
            fold.push(lambda left, _op=b.op, _r=right: self._combine(_op, left, _r))
        return fold.bound()

    def _combine(self, op: str, left: Bound, right: Bound) -> Bound:
        """``left op right``, grounded (both operands already are)."""
        ops = self.ops
        if op in ("and", "or"):
            fn = ops.land if op == "and" else ops.lor
            if left.is_const and left.type == "bool":
                # short-circuit on a constant (a Python or a numpy bool: every backend folds
                # alike, so each reads the same keys): keeps static filters static
                if op == "and" and not bool(left.const):
                    return _const(False, "bool")
                if op == "or" and bool(left.const):
                    return _const(True, "bool")
            return self._fold(fn, "bool", [left, right])
        if op in ("==", "!=") and (left.type == "entity" or right.type == "entity"):
            same = left.entity == right.entity
            return _const(same if op == "==" else not same, "bool")
        if op in ("<", "<=", ">", ">=", "==", "!="):
            cmp = _COMPARE[op]
            return self._fold(cmp, "bool", [left, right])
        if left.type == "vector" or right.type == "vector":
            return self._fold(_vector_op(op, left.type, right.type, ops), "vector", [left, right])
        if op == "/":
            return self._fold(ops.div, "number", [left, right])
        return self._fold(_ARITH[op], "number", [left, right])

    def _b_member(self, e: ir.Member, names) -> Bound:
        target = self._bind(e.target, names)
        if target.type == "vector":
            index = "xyz".index(e.name)
            return self._fold(_COMPONENT[index], "number", [target])
        if target.type == "entity":
            info = self.entities.get(target.entity)
            if info is None or e.name not in info.attrs:
                raise GroundingError(
                    f"expected attribute '{e.name}' on entity '{target.entity}', found none"
                )
            return _const(float(info.attrs[e.name]), "number")
        raise GroundingError(f"expected a vector or an entity before '.{e.name}'")

    def _b_quantifier(self, e: ir.Quantifier, names) -> Bound:
        instances = self.classes.get(e.domain)
        if instances is None:
            raise GroundingError(f"expected a class named '{e.domain}', found none")
        parts = [self._bind(e.body, {**names, e.var: inst}) for inst in instances]
        ops = self.ops
        if e.quant in ("all", "any"):
            fn, type_ = (ops.land if e.quant == "all" else ops.lor), "bool"
            fold = LeftFold(_const(e.quant == "all", "bool"))
        else:
            fn, type_ = _ARITH["+"], "number"
            fold = LeftFold(_const(0.0, "number"))
            if e.quant == "count":
                parts = [self._fold(ops.to_float, "number", [p]) for p in parts]
        for p in parts:
            fold.push(lambda left, _p=p: self._fold(fn, type_, [left, _p]))
        return fold.bound()

    def _b_call(self, e: ir.Call, names) -> Bound:
        f = e.func
        builtin = IMPLEMENTATIONS.get(f)
        if builtin is not None:
            return builtin(self, e, names)
        decl = self.spec.functions.get(f)
        if decl is None:
            raise GroundingError(f"expected a function named '{f}', found none")
        args = []
        for a in e.args:
            b = self._bind(a, names)
            if b.type != "entity":
                raise GroundingError(f"expected entity arguments to '{f}', found a {b.type}")
            args.append(b.entity)
        return self._inline(decl, tuple(args))

    def _inline(self, decl: ir.FunctionDecl, args: tuple[str, ...]) -> Bound:
        if len(args) != len(decl.params):
            raise GroundingError(
                f"expected {len(decl.params)} argument(s) to '{decl.name}', found {len(args)}"
            )
        if decl.name in self._stack:
            raise GroundingError(f"expected no recursion, found '{decl.name}' calling itself")
        self._stack.append(decl.name)
        try:
            return self._bind(decl.body, {p.name: a for p, a in zip(decl.params, args)})
        finally:
            self._stack.pop()

    # ---- helpers ----------------------------------------------------------------------

    def gripper(self) -> str:
        """The task's one entity of kind ``gripper``: the implicit subject of held/touched."""
        found = [n for n, info in self.entities.items() if info.kind == "gripper"]
        if len(found) != 1:
            raise GroundingError(
                f"expected exactly one entity of kind gripper in task '{self.task.name}' for "
                f"held()/touched(), found {len(found)}"
            )
        return found[0]

    def _number(self, e: ir.Expr, names) -> Bound:
        b = self._bind(e, names)
        if b.type == "bool":
            return self._fold(self.ops.to_float, "number", [b])
        return b

    def _entity(self, e: ir.Expr, names) -> str:
        b = self._bind(e, names)
        if b.type != "entity":
            raise GroundingError(f"expected an entity, found a {b.type}")
        return b.entity

    def _derived(self, fn: Fn, type_: str, parts: list[Bound], op: Callable | None = None) -> Bound:
        reads = NO_REQUIREMENTS
        triggers: tuple = ()
        latches: tuple = ()
        for p in parts:
            reads = reads | p.reads
            triggers = triggers + p.triggers
            latches = latches + p.latches
        return Bound(fn=fn, type=type_, reads=reads, triggers=triggers, latches=latches, op=op,
                     parts=tuple(parts))

    def _fold(self, op: Callable, type_: str, parts: list[Bound]) -> Bound:
        """Apply ``op`` to the parts' values; fold to a constant when every part is constant."""
        if all(p.is_const for p in parts):
            return _const(op(*(p.const for p in parts)), type_)
        if len(parts) == 1:
            fa = parts[0].fn
            return self._derived(lambda v: op(fa(v)), type_, parts, op)
        if len(parts) == 2:
            a, b = parts
            fa, fb = a.fn, b.fn
            if a.is_const:
                ca = a.const
                return self._derived(lambda v: op(ca, fb(v)), type_, parts, op)
            if b.is_const:
                cb = b.const
                return self._derived(lambda v: op(fa(v), cb), type_, parts, op)
            return self._derived(lambda v: op(fa(v), fb(v)), type_, parts, op)
        fns = [p.fn for p in parts]
        return self._derived(lambda v: op(*(f(v) for f in fns)), type_, parts, op)

    def _read(self, key: Key, type_: str) -> Bound:
        return Bound(fn=lambda v, _k=key: v[_k], type=type_, reads=Requirements(frozenset([key])),
                     key=key)


@contextmanager
def _depth_guard():
    """Grounding recurses once per level of nesting; the lint rule ``nesting-too-deep`` keeps
    every spec that lints clean far from Python's limit (lang/nesting.py). An IR built by hand
    past it gets our error, not a RecursionError."""
    try:
        yield
    except RecursionError:
        raise GroundingError(
            f"expected an expression nested at most {MAX_NESTING} levels deep (calls inlined), "
            "found one nested too deeply to ground; run `recospec lint` on the spec"
        ) from None


# The operations below are shared by both backends (Python operators on floats or arrays);
# each is marked with the expression the fused single-state path writes instead of a call.
_COMPARE = {
    "<": inline("({0} < {1})")(lambda a, b: a < b),
    "<=": inline("({0} <= {1})")(lambda a, b: a <= b),
    ">": inline("({0} > {1})")(lambda a, b: a > b),
    ">=": inline("({0} >= {1})")(lambda a, b: a >= b),
    "==": inline("({0} == {1})")(lambda a, b: a == b),
    "!=": inline("({0} != {1})")(lambda a, b: a != b),
}

_ARITH = {
    "+": inline("({0} + {1})")(lambda a, b: a + b),
    "-": inline("({0} - {1})")(lambda a, b: a - b),
    "*": inline("({0} * {1})")(lambda a, b: a * b),
}

_COMPONENT = [inline(f"{{0}}[{i}]")(lambda a, _i=i: a[_i]) for i in range(3)]


@inline("({0}, {1}, {2})")
def _vector3(a, b, c):
    return (a, b, c)


@inline("(-{0})")
def _neg(a):
    return -a


@inline("(-{0}[0], -{0}[1], -{0}[2])")
def _vneg(a):
    return (-a[0], -a[1], -a[2])


@inline("({0}[0] + {1}[0], {0}[1] + {1}[1], {0}[2] + {1}[2])")
def _vadd(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@inline("({0}[0] - {1}[0], {0}[1] - {1}[1], {0}[2] - {1}[2])")
def _vsub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@inline("({0}[0] * {1}, {0}[1] * {1}, {0}[2] * {1})")
def _vscale(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


@inline("({0} * {1}[0], {0} * {1}[1], {0} * {1}[2])")
def _svscale(s, a):
    return (s * a[0], s * a[1], s * a[2])


def _vector_op(op: str, lt: str, rt: str, ops) -> Callable:
    if lt == "vector" and rt == "vector":
        if op == "+":
            return _vadd
        if op == "-":
            return _vsub
        raise GroundingError(f"expected '+' or '-' between vectors, found '{op}'")
    if op == "*":
        if lt == "vector":
            return _vscale
        return _svscale
    if op == "/" and lt == "vector":
        return lambda a, s: (ops.div(a[0], s), ops.div(a[1], s), ops.div(a[2], s))
    raise GroundingError(f"expected a vector operation, found vector '{op}' number")
