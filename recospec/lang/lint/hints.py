"""Hints for the type walk's diagnostics: how to turn the value found into the one expected.

Every ``type-mismatch`` gets one (docs/diagnostics.md): the words depend on the shape that was
expected, the shape that was found and, for a function body, the kind of function.
"""

from __future__ import annotations

from recospec.lang.typesys import Type

_SELECT = "use select(condition, 1, 0) for 1 where it holds and 0 elsewhere"
_VECTOR_TO_NUMBER = "use norm(v) for a vector's length, or v.x, v.y, v.z for one coordinate"
_TO_BOOL = "compare it to make a bool, e.g. `{what} > 0.5`"
_ENTITY_VALUE = ("an entity is not a value: read one through a builtin, e.g. pos(e), or an "
                 "attribute, e.g. e.radius")


def _wanted(expected: str) -> str:
    """The shape a mismatch's expected words name: entity, number, bool, vector or value."""
    if expected.startswith("an entity"):
        return "entity"
    shapes = [s for s in ("number", "bool", "vector") if s in expected]
    return shapes[0] if len(shapes) == 1 else "value"


def mismatch_hint(expected: str, where: str, found: Type) -> str:
    """A hint for ``expected {expected} {where}, found {found}``."""
    wanted, shape = _wanted(expected), found.shape
    if "the body of component" in where:
        if shape == "bool":
            return ("a component is a potential, a number: declare a condition as a gate, or "
                    + _SELECT)
        return "a component's body is a number, e.g. -norm(pos(a) - pos(b))"
    if "the body of def" in where:
        return (f"the def is declared `-> {_declared(expected)}`: change the declared type to "
                f"`-> {shape}`, or make the body {expected}")
    if "the body of gate" in where and shape == "number":
        return ("a gate is a condition, a bool: compare the number, e.g. `pos(o).z > 0.5`; a "
                "number-valued term is a component")
    if wanted == "entity":
        return ("pass an entity: a parameter, a role, an entity or a quantifier variable, not a "
                "computed value")
    if shape == "entity":
        return _ENTITY_VALUE
    if wanted == "bool":
        if shape == "vector":
            return "compare a length or a coordinate, e.g. `norm(v) < 0.05` or `v.z > 0.4`"
        return _TO_BOOL.format(what="x")
    if shape == "bool":
        return "a bool is not a number: " + _SELECT
    if shape == "vector":
        return _VECTOR_TO_NUMBER
    if wanted == "vector":
        return "build a vector with [x, y, z], or use pos(e)"
    return "see the type rules in docs/diagnostics.md"


def _declared(expected: str) -> str:
    return next((s for s in ("number", "bool", "vector") if s in expected), expected)
