"""Duplicate names and colliding labels: what is allowed as well as what is not."""

from __future__ import annotations

from .cases import codes, diagnose, vary


def test_stage_and_failure_labels_are_separate_vocabularies():
    text = vary("failure dropped {", 'failure dropped {\n    aliases "reach", "Grasp"')
    assert codes(text) == []


def test_an_alias_equal_to_its_own_name_is_not_a_collision():
    assert codes(vary("stage reach\n", 'stage reach { aliases "Reach", "REACH!" }\n')) == []


def test_an_alias_colliding_after_normalization_is():
    text = vary("stage grasp\n", 'stage grasp { aliases "re grasp" }\n  stage re_grasp\n')
    assert codes(text) == ["duplicate-label"]


def test_a_class_goal_and_an_instance_goal_conflict():
    (d,) = diagnose(vary("goal can -> bin\n", "goal can -> bin\n  goal can_2 -> bin\n"))
    assert d.code == "duplicate-name" and "goal for an entity named 'can_2'" in d.message


def test_task_level_binds_of_one_component_may_differ_in_their_arguments():
    text = vary("goal can -> bin\n",
                "goal can -> bin\n  bind place(can_1, bin)\n  bind place(can_2, bin)\n")
    assert codes(text) == []


def test_the_same_task_level_bind_twice_is_a_duplicate():
    text = vary("goal can -> bin\n",
                "goal can -> bin\n  bind place(can, bin)\n  bind place(can, bin)\n")
    (d,) = diagnose(text)
    assert d.code == "duplicate-name" and "place(can, bin)" in d.message
