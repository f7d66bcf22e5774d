"""Names outside expressions: bind arguments, 'from' labels, goals."""

from __future__ import annotations

from .cases import codes, diagnose, vary


def test_task_level_binds_take_entities_not_roles():
    assert codes(vary("  success all", "  bind place(can_1, bin)\n  success all")) == []
    assert codes(vary("  success all", "  bind place(obj, bin)\n  success all")) == [
        "undefined-name"
    ]


def test_failure_binds_take_roles_not_entities():
    text = vary("bind place(obj, target)", "bind place(obj, bin)")
    assert sorted(codes(text)) == ["undefined-name", "unused-role"]


def test_from_accepts_aliases_after_normalization():
    assert codes(vary("role obj: object from can", "role obj: object from Soda_Can")) == []


def test_a_task_level_bind_may_expand_over_one_class():
    assert codes(vary("goal can -> bin\n", "goal can -> bin\n  bind place(can, bin)\n")) == []


def test_a_task_level_bind_over_two_classes_is_refused():
    text = vary("goal can -> bin\n",
                "goal can -> bin\n  class cup[2]: object\n  bind dist(can, cup)\n")
    found = [d for d in diagnose(text) if d.code == "class-as-value"]
    assert len(found) == 1 and "'can' and 'cup'" in found[0].message
