"""Quantifiers in task-level expressions."""

from __future__ import annotations

from .cases import codes, vary


def test_quantifiers_are_allowed_in_filters_and_gates():
    text = vary(
        "where target == goal(obj)",
        "where target == goal(obj) and count(c in can: inside(c, target)) < 2",
    ).replace("gate reach: holding(obj)", "gate reach: any(c in can: holding(c))")
    assert codes(text) == []
