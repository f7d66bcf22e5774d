"""Static analysis before grounding (lang/analysis.py): reads_state, on any length of chain."""

from __future__ import annotations

from states import spec_of

from recospec.lang import ir
from recospec.lang.analysis import reads_state
from recospec.lang.lower import parse_module


def _expr(text: str) -> ir.Expr:
    module, _ = parse_module(f"gate g() = {text}\n")
    return module.functions[0].body


def test_reads_state_walks_a_chain_of_thousands_without_recursion():
    spec = spec_of("soda_can_disposal")
    static = " and ".join(["can_1 == can_1"] * 5000)
    assert not reads_state(spec, _expr(static))
    assert reads_state(spec, _expr(static + " and held(can_1) > 0.5"))


def test_reads_state_follows_calls_into_function_bodies():
    spec = spec_of("soda_can_disposal")
    assert reads_state(spec, _expr("holding(can_1)"))  # a gate whose body reads grasp
    assert not reads_state(spec, _expr("can_1 == goal(can_1) or not true"))
