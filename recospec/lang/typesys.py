"""The static types of `.reco` expressions, and the builtins' signatures.

Four value shapes exist: ``number``, ``bool``, ``vector`` and ``entity``. An entity type carries
the set of kinds the entity may have (``None`` when it cannot be known statically, as for
``goal(e)``); an argument is accepted where each kind it may have is in the parameter's kind
union. ``UNKNOWN`` is the type of an expression that already failed to check: it is accepted
everywhere, so one mistake is reported once, not again by every enclosing expression.

docs/diagnostics.md ("The type system") is the prose version of this module.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

Shape = Literal["number", "bool", "vector", "entity", "unknown"]


@dataclass(frozen=True)
class Type:
    shape: Shape
    kinds: frozenset[str] | None = None  # entity types only; None: any kind

    @property
    def is_entity(self) -> bool:
        return self.shape == "entity"

    @property
    def is_unknown(self) -> bool:
        return self.shape == "unknown"

    def describe(self) -> str:
        """The type as it reads in a message: 'a number', 'an entity of kind object | surface'."""
        if self.shape == "entity":
            if self.kinds is None:
                return "an entity"
            return f"an entity of kind {' | '.join(sorted(self.kinds))}"
        if self.shape == "unknown":
            return "a value that failed to check"
        return f"a {self.shape}"


NUMBER = Type("number")
BOOL = Type("bool")
VECTOR = Type("vector")
UNKNOWN = Type("unknown")
ANY_ENTITY = Type("entity")
VALUE_TYPES = {"number": NUMBER, "bool": BOOL, "vector": VECTOR}


def entity(kinds) -> Type:
    return Type("entity", frozenset(kinds))


def value_type(name: str) -> Type:
    """The type of a declared result or attribute type name (``number``, ``bool``, ``vector``)."""
    return VALUE_TYPES[name]


def accepts(expected: Type, found: Type) -> bool:
    """Whether a value of ``found`` may stand where ``expected`` is required (shape only)."""
    return found.is_unknown or expected.is_unknown or expected.shape == found.shape


# ---- builtins ----------------------------------------------------------------------------------

# An argument slot: one of these shapes. "value" is number | bool | vector.
Slot = Literal["entity", "number", "bool", "vector", "value", "same"]


@dataclass(frozen=True)
class Builtin:
    """A builtin's signature. ``result`` None means "the type of the first 'same'/value arg"."""

    name: str
    slots: tuple[Slot, ...]
    result: Type | None
    variadic: bool = False  # the last slot repeats; len(slots) is then the minimum count
    doc: str = ""

    def arity_text(self) -> str:
        n = len(self.slots)
        plural = "s" if n != 1 else ""
        return f"at least {n} argument{plural}" if self.variadic else f"{n} argument{plural}"


BUILTINS: dict[str, Builtin] = {
    b.name: b
    for b in (
        Builtin("pos", ("entity",), VECTOR, doc="position of an entity"),
        Builtin("angle", ("entity",), NUMBER, doc="articulation angle"),
        Builtin("q_grasp", ("entity", "entity"), NUMBER, doc="grasp quality in [0, 1]"),
        Builtin("contact", ("entity", "entity"), BOOL, doc="the two entities touch"),
        Builtin("touched", ("entity",), BOOL, doc="the robot's gripper touches the entity"),
        Builtin("held", ("entity",), NUMBER, doc="the task's gripper's grasp quality on it"),
        Builtin("goal", ("entity",), ANY_ENTITY, doc="the goal entity of an entity"),
        Builtin("norm", ("vector",), NUMBER, doc="Euclidean length"),
        Builtin("abs", ("number",), NUMBER),
        Builtin("sqrt", ("number",), NUMBER),
        Builtin("min", ("number", "number"), NUMBER, variadic=True),
        Builtin("max", ("number", "number"), NUMBER, variadic=True),
        Builtin("clip", ("number", "number", "number"), NUMBER, doc="clip(x, lo, hi)"),
        Builtin("select", ("bool", "same", "same"), None, doc="select(cond, a, b)"),
        Builtin("at_trigger", ("value",), None, doc="the value at the recovery trigger"),
    )
}

SLOT_WORDS = {
    "entity": "an entity",
    "number": "a number",
    "bool": "a bool",
    "vector": "a vector",
    "value": "a number, bool or vector",
    "same": "a number, bool or vector",
}


def slot_accepts(slot: Slot, found: Type) -> bool:
    if found.is_unknown:
        return True
    if slot in ("value", "same"):
        return found.shape in VALUE_TYPES
    return found.shape == slot


VECTOR_MEMBERS = ("x", "y", "z")


def arithmetic_result(op: str, left: Type, right: Type) -> Type | None:
    """The result of ``left op right`` for + - * /, or None when the shapes do not combine."""
    pair = (left.shape, right.shape)
    if op in "+-":
        table = {("number", "number"): NUMBER, ("vector", "vector"): VECTOR}
    elif op == "*":
        table = {
            ("number", "number"): NUMBER,
            ("number", "vector"): VECTOR,
            ("vector", "number"): VECTOR,
        }
    else:
        table = {("number", "number"): NUMBER, ("vector", "number"): VECTOR}
    return table.get(pair)
