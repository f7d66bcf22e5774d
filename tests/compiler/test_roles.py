"""Role filters split into conjuncts (compiler/roles.py), on a filter of any length."""

from __future__ import annotations

from recospec.compiler.roles import _refs, split_and
from recospec.lang import ir
from recospec.lang.lower import parse_module


def _expr(text: str) -> ir.Expr:
    module, _ = parse_module(f"gate g() = {text}\n")
    return module.functions[0].body


def test_a_filter_of_thousands_of_conjuncts_splits_in_source_order():
    parts = split_and(_expr(" and ".join(f"x{i} > {i}" for i in range(5000))))
    assert [p.left.name for p in parts] == [f"x{i}" for i in range(5000)]
    assert split_and(None) == []


def test_the_names_a_long_filter_mentions():
    assert _refs(_expr(" or ".join(f"x{i % 7} > 0" for i in range(5000)))) == {
        f"x{i}" for i in range(7)}
