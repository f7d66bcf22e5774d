"""Where at_trigger may appear."""

from __future__ import annotations

from .cases import codes, vary


def test_at_trigger_is_allowed_in_gate_rules_and_function_bodies():
    text = vary("gate reach: holding(obj)", "gate reach: pos(obj).z > at_trigger(pos(obj).z)")
    assert codes(text) == []  # and stdlib's components use it in their bodies


def test_at_trigger_through_a_call_in_a_filter_is_misplaced():
    text = vary("where not inside(obj, goal(obj))", "where place(obj, bin) < 0.5")
    assert codes(text) == ["misplaced-at-trigger"]
