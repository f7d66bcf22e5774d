"""The type system's tables: shapes, words in messages, operator results, builtin slots."""

from __future__ import annotations

import pytest

from recospec.lang.builtins import BUILTINS
from recospec.lang.typesys import (
    ANY_ENTITY,
    BOOL,
    NUMBER,
    UNKNOWN,
    VECTOR,
    accepts,
    arithmetic_result,
    entity,
    slot_accepts,
)


def test_describe_reads_as_words():
    assert NUMBER.describe() == "a number"
    assert entity({"object", "gripper"}).describe() == "an entity of kind gripper | object"
    assert ANY_ENTITY.describe() == "an entity"


def test_unknown_is_accepted_everywhere_so_errors_do_not_cascade():
    for t in (NUMBER, BOOL, VECTOR, ANY_ENTITY):
        assert accepts(t, UNKNOWN) and accepts(UNKNOWN, t)
        assert slot_accepts("number", UNKNOWN)
    assert not accepts(NUMBER, BOOL)


@pytest.mark.parametrize(
    "op, left, right, result",
    [
        ("+", NUMBER, NUMBER, NUMBER),
        ("-", VECTOR, VECTOR, VECTOR),
        ("+", NUMBER, VECTOR, None),
        ("*", NUMBER, VECTOR, VECTOR),
        ("*", VECTOR, VECTOR, None),
        ("/", VECTOR, NUMBER, VECTOR),
        ("/", NUMBER, VECTOR, None),
        ("*", BOOL, NUMBER, None),
    ],
)
def test_arithmetic(op, left, right, result):
    assert arithmetic_result(op, left, right) == result


def test_builtin_signatures():
    assert BUILTINS["min"].variadic and BUILTINS["min"].arity_text() == "at least 2 arguments"
    assert BUILTINS["pos"].arity_text() == "1 argument"
    assert BUILTINS["goal"].result == ANY_ENTITY
    assert BUILTINS["at_trigger"].result is None  # the type of its argument
    assert slot_accepts("value", VECTOR) and not slot_accepts("value", ANY_ENTITY)
