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
