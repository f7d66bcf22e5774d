"""held/touched and the task's single gripper."""

from __future__ import annotations

from .cases import BASE, codes, diagnose, vary


def test_held_needs_exactly_one_gripper_entity():
    assert "implicit-gripper" not in codes(BASE)  # holding() uses held(); one gripper
    none = (
        vary("  entity gripper: gripper\n", "")
        .replace("role gripper: gripper", "role g: gripper")
        .replace("(gripper, obj)", "(g, obj)")
    )
    found = diagnose(none)
    assert [d.code for d in found] == ["implicit-gripper"]
    assert "found 0 (none)" in found[0].message


def test_a_task_without_held_or_touched_needs_no_single_gripper():
    text = vary("gate reach: holding(obj)", "gate reach: contact(gripper, obj)").replace(
        "  entity gripper: gripper\n", "  entity hand: gripper\n  entity arm: gripper\n"
    )
    assert "implicit-gripper" not in codes(text)
