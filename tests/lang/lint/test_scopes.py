"""Name resolution by context: which names each kind of expression may use."""

from __future__ import annotations

from recospec.lang.lint.scopes import (
    credit_scope,
    function_scope,
    gate_scope,
    resolve_label,
    role_scope,
    task_scope,
)
from recospec.lang.loader import load

from .cases import BASE, codes, vary

SPEC = load("case.reco", text=BASE).spec
TASK = SPEC.task("pick")
FAILURE = TASK.failure("dropped")


def test_a_function_sees_only_its_parameters():
    scope = function_scope(SPEC.functions["inside"])
    assert set(scope.symbols) == {"o", "r"}
    assert scope.function == "inside" and scope.at_trigger_allowed


def test_task_scope_has_entities_instances_and_classes():
    scope = task_scope(TASK, "x")
    origins = {name: s.origin for name, s in scope.symbols.items()}
    assert origins == {
        "gripper": "entity", "table": "entity", "bin": "entity",
        "can": "class", "can_1": "instance", "can_2": "instance",
    }
    assert not scope.at_trigger_allowed


def test_per_makes_the_class_name_an_instance():
    credit = vary("  success all", "  rubric { credit 0.5 per can when inside(can, bin) }\n"
                  "  success all")
    task = load("case.reco", text=credit).spec.task("pick")
    assert credit_scope(task, task.rubric.credits[0]).lookup("can").origin == "instance"


def test_role_filters_see_earlier_roles_which_shadow_entities():
    first = role_scope(TASK, FAILURE, 0, "where")  # role gripper
    assert first.lookup("gripper").origin == "role"
    assert first.lookup("obj") is None and "obj" in first.hidden
    assert role_scope(TASK, FAILURE, 2, "where").lookup("obj").origin == "role"


def test_gate_rules_see_bound_roles_and_task_entities():
    place = FAILURE.bind_for("place")
    scope = gate_scope(TASK, FAILURE, place)
    assert scope.lookup("obj").origin == "role" and scope.lookup("target").origin == "role"
    # 'gripper' is a role this bind does not pass, but also a task entity: it names the entity
    assert scope.lookup("gripper").origin == "entity"
    assert scope.at_trigger_allowed


def test_an_unbound_role_in_a_gate_is_an_error_unless_an_entity_has_its_name():
    # place(obj, target) does not bind the role 'gripper', but the task has an entity 'gripper'
    assert codes(vary("gate reach: holding(obj)", "gate reach: contact(gripper, obj)")) == []
    renamed = (
        vary("gate reach: holding(obj)", "gate reach: contact(hand, obj)")
        .replace("role gripper: gripper", "role hand: gripper")
        .replace("(gripper, obj)", "(hand, obj)")
    )
    assert codes(renamed) == ["gate-unbound-role"]


def test_resolve_label_by_name_class_alias_and_instance():
    assert resolve_label(TASK, "bin") == ("bin",)
    assert resolve_label(TASK, "can") == ("can_1", "can_2")
    assert resolve_label(TASK, "Soda-Can") == ("can_1", "can_2")
    assert resolve_label(TASK, "trash_bin") == ("bin",)
    assert resolve_label(TASK, "can_2") == ("can_2",)
    assert resolve_label(TASK, "shelf") == ()
