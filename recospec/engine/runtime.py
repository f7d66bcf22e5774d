"""Expression closures: IR expressions bound to concrete entities, evaluated on plain-data states.

Binding happens once: entity references, goals, static attributes, quantifiers and calls to
components/gates/defs are all resolved when an expression is bound, and whatever reads no state
is folded to a constant. What remains is a tree of small Python closures over a *view* of the
state (a dict keyed by ``(channel, entity...)``).

There are two backends with one semantics. The scalar backend works on Python floats (fast for
one state per step); the array backend works on numpy arrays with a leading batch dimension.
Vectors are 3-tuples in both (of floats, or of arrays), so every arithmetic closure is shared
and the batched result is bit-identical to the per-step one. Division, ``sqrt``, ``max`` and
``min`` are defined so that both backends agree on zero, NaN and infinity (docs/compiler.md).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from recospec.lang import ir
from recospec.errors import RecoError, StateError
from recospec.lang.memo import by_identity


class _LazyNumpy:
    """numpy, imported on first use: a static ``recospec check`` never needs it."""

    def __getattr__(self, name: str):
        import numpy

        globals()["np"] = numpy
        return getattr(numpy, name)


np: Any = _LazyNumpy()

EPS = 1e-9  # |denominator| below this divides by +-EPS instead (zero normalizers stay finite)
BIG = 1e12  # potentials and penalties are clipped to [-BIG, BIG]; NaN becomes 0

Value = Any  # float | bool | tuple[float, float, float] | np.ndarray | tuple of arrays
Fn = Callable[[dict], Value]


class BindingError(RecoError):
    """An expression could not be bound to concrete entities (a spec/binding mismatch)."""


# ---- backends -----------------------------------------------------------------------------


class _Scalar:
    batched = False

    @staticmethod
    def div(a, b):
        if not (b >= EPS or b <= -EPS):
            b = -EPS if b < 0 or math.isnan(b) else EPS
        return a / b

    @staticmethod
    def maximum(a, b):
        return max(a, b)

    @staticmethod
    def minimum(a, b):
        return min(a, b)

    @staticmethod
    def sqrt(x):
        return math.sqrt(x) if x >= 0 else 0.0

    @staticmethod
    def absolute(x):
        return abs(x)

    @staticmethod
    def land(a, b):
        return bool(a) and bool(b)

    @staticmethod
    def lor(a, b):
        return bool(a) or bool(b)

    @staticmethod
    def lnot(a):
        return not a

    @staticmethod
    def where(c, a, b):
        return a if c else b

    @staticmethod
    def to_float(x):
        return 1.0 if x is True else 0.0 if x is False else float(x)

    @staticmethod
    def sanitize(x):
        x = float(x)
        if math.isnan(x):
            return 0.0
        return BIG if x > BIG else max(x, -BIG)


class _Array:
    batched = True

    @staticmethod
    def div(a, b):
        b = np.asarray(b, dtype=np.float64)
        ok = np.abs(b) >= EPS
        safe = np.where(ok, b, np.where(b >= 0, EPS, -EPS))
        return a / safe

    @staticmethod
    def maximum(a, b):
        return np.where(a >= b, a, b)

    @staticmethod
    def minimum(a, b):
        return np.where(a <= b, a, b)

    @staticmethod
    def sqrt(x):
        x = np.asarray(x, dtype=np.float64)
        return np.sqrt(np.where(x >= 0, x, 0.0))

    @staticmethod
    def absolute(x):
        return np.abs(x)

    @staticmethod
    def land(a, b):
        return np.logical_and(a, b)

    @staticmethod
    def lor(a, b):
        return np.logical_or(a, b)

    @staticmethod
    def lnot(a):
        return np.logical_not(a)

    @staticmethod
    def where(c, a, b):
        return np.where(c, a, b)

    @staticmethod
    def to_float(x):
        return np.asarray(x, dtype=np.float64)

    @staticmethod
    def sanitize(x):
        x = np.asarray(x, dtype=np.float64)
        return np.where(np.isnan(x), 0.0, np.clip(x, -BIG, BIG))  # NaN -> 0, +-inf -> +-BIG


SCALAR = _Scalar()
ARRAY = _Array()


# ---- requirements -------------------------------------------------------------------------

# A state key: ("pos", e) | ("angle", e) | ("grasp", g, o) | ("contact", a, b), a < b
Key = tuple


@dataclass(frozen=True)
class Requirements:
    """Exactly what a bound expression reads from a state; adapters compute nothing else."""

    keys: frozenset[Key] = frozenset()

    def __or__(self, other: Requirements) -> Requirements:
        return Requirements(self.keys | other.keys)

    def _select(self, channel: str) -> tuple:
        items = sorted(k[1:] for k in self.keys if k[0] == channel)
        return tuple(i[0] if len(i) == 1 else i for i in items)

    @property
    def pos(self) -> tuple[str, ...]:
        return self._select("pos")

    @property
    def angle(self) -> tuple[str, ...]:
        return self._select("angle")

    @property
    def grasp(self) -> tuple[tuple[str, str], ...]:
        return self._select("grasp")

    @property
    def contact(self) -> tuple[tuple[str, str], ...]:
        return self._select("contact")

    @property
    def entities(self) -> tuple[str, ...]:
        return tuple(sorted({e for k in self.keys for e in k[1:]}))

    def to_json(self) -> dict:
        return {
            "pos": list(self.pos),
            "angle": list(self.angle),
            "grasp": [list(p) for p in self.grasp],
            "contact": [list(p) for p in self.contact],
        }


NO_REQUIREMENTS = Requirements()


# ---- bound expressions --------------------------------------------------------------------


@dataclass(frozen=True)
class Bound:
    """A bound expression: its closure, result type, what it reads, and its value if constant."""

    fn: Fn
    type: str  # "number" | "bool" | "vector" | "entity"
    reads: Requirements = NO_REQUIREMENTS
    const: Value = None
    is_const: bool = False
    entity: str | None = None  # for type == "entity"
    triggers: tuple[TriggerSlot, ...] = ()

    @property
    def static(self) -> bool:
        return self.is_const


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


def _const(value: Value, type_: str) -> Bound:
    return Bound(fn=lambda v, _c=value: _c, type=type_, const=value, is_const=True)


@dataclass
class Scope:
    """Names visible while binding: name -> entity name (roles, params, quantifier variables)."""

    entities: Mapping[str, str]
    task_entities: Mapping[str, EntityInfo]


@dataclass(frozen=True)
class EntityInfo:
    name: str
    kind: str
    attrs: Mapping[str, float]
    goal: str | None
    klass: str | None


class Binder:
    """Binds IR expressions of one task to concrete entities, for one backend."""

    def __init__(self, spec: ir.Spec, task: ir.TaskDecl, backend=SCALAR):
        self.spec = spec
        self.task = task
        self.ops = backend
        self.entities = task_entities(spec, task)
        self.classes = {c.name: c.instances for c in task.classes}
        self._stack: list[str] = []

    # ---- entry points ---------------------------------------------------------------

    def bind(self, expr: ir.Expr, names: Mapping[str, str] | None = None) -> Bound:
        return self._bind(expr, dict(names or {}))

    def bind_call(self, func: str, args: tuple[str, ...]) -> Bound:
        """A component/gate/def applied to concrete entity names (used for term potentials)."""
        decl = self.spec.functions.get(func)
        if decl is None:
            raise BindingError(f"expected a component, gate or def named '{func}', found none")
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
            raise BindingError(f"expected a bound entity for '{e.name}', found none")
        return Bound(fn=lambda v, _e=entity: _e, type="entity", const=entity, is_const=True,
                     entity=entity)

    def _b_vector(self, e: ir.Vector, names) -> Bound:
        parts = [self._number(i, names) for i in e.items]
        if all(p.is_const for p in parts):
            return _const(tuple(p.const for p in parts), "vector")
        fa, fb, fc = (p.fn for p in parts)
        return self._derived(lambda v: (fa(v), fb(v), fc(v)), "vector", parts)

    def _b_unary(self, e: ir.Unary, names) -> Bound:
        x = self._bind(e.operand, names)
        ops = self.ops
        if e.op == "not":
            return self._fold(lambda a: ops.lnot(a), "bool", [x])
        if x.type == "vector":
            return self._fold(lambda a: (-a[0], -a[1], -a[2]), "vector", [x])
        return self._fold(lambda a: -a, "number", [x])

    def _b_binary(self, e: ir.Binary, names) -> Bound:
        left, right = self._bind(e.left, names), self._bind(e.right, names)
        op, ops = e.op, self.ops
        if op in ("and", "or"):
            fn = ops.land if op == "and" else ops.lor
            if left.is_const and type(left.const) is bool:
                # short-circuit on a constant: keeps static filters static
                if op == "and" and not left.const:
                    return _const(False, "bool")
                if op == "or" and left.const:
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
            return self._fold(lambda a, _i=index: a[_i], "number", [target])
        if target.type == "entity":
            info = self.entities.get(target.entity)
            if info is None or e.name not in info.attrs:
                raise BindingError(
                    f"expected attribute '{e.name}' on entity '{target.entity}', found none"
                )
            return _const(float(info.attrs[e.name]), "number")
        raise BindingError(f"expected a vector or an entity before '.{e.name}'")

    def _b_quantifier(self, e: ir.Quantifier, names) -> Bound:
        instances = self.classes.get(e.domain)
        if instances is None:
            raise BindingError(f"expected a class named '{e.domain}', found none")
        parts = [self._bind(e.body, {**names, e.var: inst}) for inst in instances]
        ops = self.ops
        if e.quant in ("all", "any"):
            fn = ops.land if e.quant == "all" else ops.lor
            result = _const(e.quant == "all", "bool")
            for p in parts:
                result = self._fold(fn, "bool", [result, p])
            return result
        result = _const(0.0, "number")
        for p in parts:
            term = self._fold(ops.to_float, "number", [p]) if e.quant == "count" else p
            result = self._fold(lambda a, b: a + b, "number", [result, term])
        return result

    def _b_call(self, e: ir.Call, names) -> Bound:
        f = e.func
        builtin = _BUILTINS.get(f)
        if builtin is not None:
            return builtin(self, e, names)
        decl = self.spec.functions.get(f)
        if decl is None:
            raise BindingError(f"expected a function named '{f}', found none")
        args = []
        for a in e.args:
            b = self._bind(a, names)
            if b.type != "entity":
                raise BindingError(f"expected entity arguments to '{f}', found a {b.type}")
            args.append(b.entity)
        return self._inline(decl, tuple(args))

    def _inline(self, decl: ir.FunctionDecl, args: tuple[str, ...]) -> Bound:
        if len(args) != len(decl.params):
            raise BindingError(
                f"expected {len(decl.params)} argument(s) to '{decl.name}', found {len(args)}"
            )
        if decl.name in self._stack:
            raise BindingError(f"expected no recursion, found '{decl.name}' calling itself")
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
            raise BindingError(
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
            raise BindingError(f"expected an entity, found a {b.type}")
        return b.entity

    def _derived(self, fn: Fn, type_: str, parts: list[Bound]) -> Bound:
        reads = NO_REQUIREMENTS
        triggers: tuple = ()
        for p in parts:
            reads = reads | p.reads
            triggers = triggers + p.triggers
        return Bound(fn=fn, type=type_, reads=reads, triggers=triggers)

    def _fold(self, op: Callable, type_: str, parts: list[Bound]) -> Bound:
        """Apply ``op`` to the parts' values; fold to a constant when every part is constant."""
        if all(p.is_const for p in parts):
            return _const(op(*(p.const for p in parts)), type_)
        if len(parts) == 1:
            fa = parts[0].fn
            return self._derived(lambda v: op(fa(v)), type_, parts)
        if len(parts) == 2:
            a, b = parts
            fa, fb = a.fn, b.fn
            if a.is_const:
                ca = a.const
                return self._derived(lambda v: op(ca, fb(v)), type_, parts)
            if b.is_const:
                cb = b.const
                return self._derived(lambda v: op(fa(v), cb), type_, parts)
            return self._derived(lambda v: op(fa(v), fb(v)), type_, parts)
        fns = [p.fn for p in parts]
        return self._derived(lambda v: op(*(f(v) for f in fns)), type_, parts)

    def _read(self, key: Key, type_: str) -> Bound:
        return Bound(fn=lambda v, _k=key: v[_k], type=type_, reads=Requirements(frozenset([key])))


_COMPARE = {
    "<": lambda a, b: a < b,
    "<=": lambda a, b: a <= b,
    ">": lambda a, b: a > b,
    ">=": lambda a, b: a >= b,
    "==": lambda a, b: a == b,
    "!=": lambda a, b: a != b,
}

_ARITH = {
    "+": lambda a, b: a + b,
    "-": lambda a, b: a - b,
    "*": lambda a, b: a * b,
}


def _vector_op(op: str, lt: str, rt: str, ops) -> Callable:
    if lt == "vector" and rt == "vector":
        if op == "+":
            return lambda a, b: (a[0] + b[0], a[1] + b[1], a[2] + b[2])
        if op == "-":
            return lambda a, b: (a[0] - b[0], a[1] - b[1], a[2] - b[2])
        raise BindingError(f"expected '+' or '-' between vectors, found '{op}'")
    if op == "*":
        if lt == "vector":
            return lambda a, s: (a[0] * s, a[1] * s, a[2] * s)
        return lambda s, a: (s * a[0], s * a[1], s * a[2])
    if op == "/" and lt == "vector":
        return lambda a, s: (ops.div(a[0], s), ops.div(a[1], s), ops.div(a[2], s))
    raise BindingError(f"expected a vector operation, found vector '{op}' number")


# ---- builtins -------------------------------------------------------------------------------


def _bi_pos(b: Binder, e: ir.Call, names) -> Bound:
    return b._read(("pos", b._entity(e.args[0], names)), "vector")


def _bi_angle(b: Binder, e: ir.Call, names) -> Bound:
    return b._read(("angle", b._entity(e.args[0], names)), "number")


def _bi_q_grasp(b: Binder, e: ir.Call, names) -> Bound:
    g, o = (b._entity(a, names) for a in e.args)
    return b._read(("grasp", g, o), "number")


def _bi_contact(b: Binder, e: ir.Call, names) -> Bound:
    x, y = sorted(b._entity(a, names) for a in e.args)
    return b._read(("contact", x, y), "bool")


def _bi_touched(b: Binder, e: ir.Call, names) -> Bound:
    x, y = sorted((b.gripper(), b._entity(e.args[0], names)))
    return b._read(("contact", x, y), "bool")


def _bi_held(b: Binder, e: ir.Call, names) -> Bound:
    return b._read(("grasp", b.gripper(), b._entity(e.args[0], names)), "number")


def _bi_goal(b: Binder, e: ir.Call, names) -> Bound:
    entity = b._entity(e.args[0], names)
    info = b.entities.get(entity)
    if info is None or info.goal is None:
        raise BindingError(f"expected a goal for '{entity}', found none")
    return Bound(fn=lambda v, _g=info.goal: _g, type="entity", const=info.goal, is_const=True,
                 entity=info.goal)


def _bi_norm(b: Binder, e: ir.Call, names) -> Bound:
    v = b._bind(e.args[0], names)
    sqrt = b.ops.sqrt
    return b._fold(lambda a: sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]), "number", [v])


def _bi_unary(name: str):
    def builtin(b: Binder, e: ir.Call, names) -> Bound:
        return b._fold(getattr(b.ops, name), "number", [b._number(e.args[0], names)])

    return builtin


def _bi_extremum(name: str):
    def builtin(b: Binder, e: ir.Call, names) -> Bound:
        fn = getattr(b.ops, name)
        parts = [b._number(a, names) for a in e.args]
        result = parts[0]
        for p in parts[1:]:
            result = b._fold(fn, "number", [result, p])
        return result

    return builtin


def _bi_clip(b: Binder, e: ir.Call, names) -> Bound:
    x, lo, hi = (b._number(a, names) for a in e.args)
    ops = b.ops
    return b._fold(lambda v, l, h: ops.minimum(ops.maximum(v, l), h), "number", [x, lo, hi])


def _bi_select(b: Binder, e: ir.Call, names) -> Bound:
    c, x, y = (b._bind(a, names) for a in e.args)
    if c.is_const and type(c.const) is bool:
        return x if c.const else y
    ops = b.ops
    if x.type == "vector":
        op = lambda cc, p, q: tuple(ops.where(cc, p[i], q[i]) for i in range(3))
        return b._fold(op, "vector", [c, x, y])
    return b._fold(ops.where, x.type, [c, x, y])


def _bi_at_trigger(b: Binder, e: ir.Call, names) -> Bound:
    inner = b._bind(e.args[0], names)
    if inner.is_const:
        return inner
    slot = TriggerSlot(inner)

    def read(v, _s=slot):
        if not _s.measured:
            raise StateError("expected reset(trigger_state) before evaluation, found none")
        return _s.value

    return Bound(fn=read, type=inner.type, reads=inner.reads, triggers=(slot,))


_BUILTINS: dict[str, Callable[[Binder, ir.Call, dict], Bound]] = {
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
}

BUILTIN_NAMES = frozenset(_BUILTINS)
STATE_BUILTINS = frozenset({"pos", "angle", "q_grasp", "contact", "touched", "held"})


def reads_state(spec: ir.Spec, expr: ir.Expr, _seen: frozenset = frozenset()) -> bool:
    """Whether an expression can read the simulator state (decidable before binding).

    Used to skip binding filters that only a trigger state can decide. Memoized per node.
    """
    key = id(expr)
    hit = _READS_CACHE.get(key)
    if hit is not None and hit[0] is expr:
        return hit[1]
    result = _reads_state(spec, expr, _seen)
    if len(_READS_CACHE) > 50_000:
        _READS_CACHE.clear()
    _READS_CACHE[key] = (expr, result)
    return result


_READS_CACHE: dict[int, tuple[ir.Expr, bool]] = {}


def _reads_state(spec: ir.Spec, e: ir.Expr, seen: frozenset) -> bool:
    if isinstance(e, ir.Call):
        if e.func in STATE_BUILTINS:
            return True
        decl = spec.functions.get(e.func)
        fresh = decl is not None and e.func not in seen and e.func not in BUILTIN_NAMES
        if fresh and _reads_state(spec, decl.body, seen | {e.func}):
            return True
        return any(reads_state(spec, a, seen) for a in e.args)
    if isinstance(e, ir.Vector):
        return any(reads_state(spec, i, seen) for i in e.items)
    if isinstance(e, ir.Unary):
        return reads_state(spec, e.operand, seen)
    if isinstance(e, ir.Binary):
        return reads_state(spec, e.left, seen) or reads_state(spec, e.right, seen)
    if isinstance(e, ir.Member):
        return reads_state(spec, e.target, seen)
    if isinstance(e, ir.Quantifier):
        return reads_state(spec, e.body, seen)
    return False


# ---- task entities ------------------------------------------------------------------------


@by_identity(maxsize=256)
def task_entities(spec: ir.Spec, task: ir.TaskDecl) -> dict[str, EntityInfo]:
    """Every concrete entity of a task (class instances expanded) with kind, attributes, goal."""
    return _task_entities(spec, task)


def _task_entities(spec: ir.Spec, task: ir.TaskDecl) -> dict[str, EntityInfo]:
    goals: dict[str, str] = {}
    class_instances = {c.name: c.instances for c in task.classes}
    for g in task.goals:
        for source in class_instances.get(g.source.name, (g.source.name,)):
            goals[source] = g.target.name
    out: dict[str, EntityInfo] = {}

    def attrs_for(kind: str, given: tuple[ir.AttrValue, ...]) -> dict[str, float]:
        values: dict[str, float] = {}
        kind_decl = spec.kinds.get(kind)
        if kind_decl is not None:
            for a in kind_decl.attrs:
                if a.default is not None:
                    values[a.name] = a.default
        for a in given:
            values[a.name] = a.value
        return values

    for ent in task.entities:
        out[ent.name] = EntityInfo(ent.name, ent.kind.name, attrs_for(ent.kind.name, ent.attrs),
                                   goals.get(ent.name), None)
    for cls in task.classes:
        attrs = attrs_for(cls.kind.name, cls.attrs)
        for inst in cls.instances:
            out[inst] = EntityInfo(inst, cls.kind.name, attrs, goals.get(inst), cls.name)
    return out


# ---- state views ----------------------------------------------------------------------------


def make_view(state: Mapping, keys, batched: bool) -> dict:
    """Read exactly ``keys`` from a plain-data state into the flat form closures use."""
    if type(state) is not dict and not isinstance(state, Mapping):
        raise StateError(f"expected a state mapping, found {type(state).__name__}")
    view: dict = {}
    if not batched:
        for key in keys:
            # the per-step hot path: plain dicts of plain numbers, no numpy, no ABC checks
            try:
                table = state[key[0]]
                raw = table[key[1]] if len(key) == 2 else table[key[1]][key[2]]
            except (KeyError, TypeError, IndexError):
                raw = None
            fast = None if raw is None else _read_scalar_fast(key[0], raw)
            view[key] = fast if fast is not None else _read_key(state, key, False)
        return view
    for key in keys:
        view[key] = _read_key(state, key, batched)
    return view


def _lookup(state: Mapping, channel: str, *names: str):
    table = state.get(channel)
    if not isinstance(table, Mapping):
        raise StateError(f"expected channel '{channel}' in the state, found none")
    if len(names) == 1:
        if names[0] not in table:
            raise StateError(f"expected '{channel}' of entity '{names[0]}' in the state, found none")
        return table[names[0]]
    a, b = names
    for x, y in ((a, b), (b, a)) if channel == "contact" else ((a, b),):
        inner = table.get(x)
        if isinstance(inner, Mapping) and y in inner:
            return inner[y]
    raise StateError(f"expected '{channel}' of ({a}, {b}) in the state, found none")


def _read_key(state: Mapping, key: Key, batched: bool):
    channel = key[0]
    raw = _lookup(state, channel, *key[1:])
    if not batched:
        fast = _read_scalar_fast(channel, raw)
        if fast is not None:
            return fast
    try:
        if channel == "pos":
            arr = np.asarray(raw, dtype=np.float64)
            if arr.shape[-1:] != (3,) or arr.ndim != (2 if batched else 1):
                raise StateError(
                    f"expected pos of '{key[1]}' of shape {'(N, 3)' if batched else '(3,)'}, "
                    f"found shape {arr.shape}"
                )
            if batched:
                return (arr[:, 0], arr[:, 1], arr[:, 2])
            return (float(arr[0]), float(arr[1]), float(arr[2]))
        dtype = np.bool_ if channel == "contact" else np.float64
        arr = np.asarray(raw, dtype=dtype)
        if arr.ndim != (1 if batched else 0):
            raise StateError(
                f"expected {channel} of {', '.join(key[1:])} as {'an (N,) array' if batched else 'a scalar'}, "
                f"found shape {arr.shape}"
            )
        if batched:
            return arr
        return bool(arr) if dtype is np.bool_ else float(arr)
    except (TypeError, ValueError) as exc:
        raise StateError(f"expected numbers for {channel} of {', '.join(key[1:])}, found {exc}") from None


_FLOATS = (float, int)


def _is_array(x) -> bool:
    return type(x).__name__ == "ndarray" and type(x).__module__ == "numpy"


def _read_scalar_fast(channel: str, raw):
    """The common per-step cases without numpy: lists/tuples/1-D arrays of plain numbers."""
    if channel == "pos":
        if _is_array(raw) and raw.shape == (3,) and raw.dtype.kind in "fiu":
            x, y, z = raw.tolist()
            return (float(x), float(y), float(z))
        if isinstance(raw, (list, tuple)) and len(raw) == 3:
            x, y, z = raw
            if type(x) in _FLOATS and type(y) in _FLOATS and type(z) in _FLOATS:
                return (float(x), float(y), float(z))
        return None
    if channel == "contact":
        if type(raw) is bool:
            return raw
        return None
    if type(raw) in _FLOATS:
        return float(raw)
    return None


def is_batched(state: Mapping) -> bool:
    """A state is a batch when its values have a leading dimension (positions: (N, 3))."""
    if not isinstance(state, Mapping):
        return False
    for channel, per_entity in (("pos", 2), ("angle", 1), ("grasp", 1), ("contact", 1)):
        table = state.get(channel)
        if not isinstance(table, Mapping):
            continue
        for value in table.values():
            if isinstance(value, Mapping):
                for inner in value.values():
                    return _ndim(inner) == per_entity
                continue
            return _ndim(value) == per_entity
    return False


def _ndim(value) -> int:
    if type(value) in (list, tuple):
        return 1 + (_ndim(value[0]) if value else 0)
    if type(value) in (float, int, bool):
        return 0
    return int(getattr(value, "ndim", 0)) if hasattr(value, "ndim") else np.ndim(value)


def batch_size(view: dict) -> int | None:
    for value in view.values():
        if isinstance(value, tuple):
            return len(value[0])
        if _is_array(value):
            return len(value)
    return None
