"""Failure initializers: every failure of every spec resets into a settled state that shows it."""

from __future__ import annotations

import numpy as np
import pytest
from fetch_geometry import (
    grasp,
    in_any_receptacle,
    inside,
    lid_angle,
    lying,
    on_floor,
    on_table,
    pos,
    speeds,
)

from recospec.errors import UsageError
from recospec.fetch import layout as L
from recospec.fetch.failures import FAILURES, UnknownFailureError
from recospec.lang.loader import load_spec, shipped_specs_dir

SEEDS = (0, 1)


def _spec_failures(task: str) -> set[str]:
    spec = load_spec(shipped_specs_dir() / f"{task}.reco")
    return {f.name for f in spec.task(task).failures}


@pytest.mark.parametrize("task", sorted(FAILURES))
def test_every_failure_of_the_spec_has_exactly_one_initializer(task):
    assert set(FAILURES[task]) == _spec_failures(task)


def _wrong_receptacle(env, info):
    obj, where = info["object"], info["receptacle"]
    kind = env.task.objects[obj].name
    assert where != env.task.goals[obj]
    assert info["failure"] == f"wrong_{kind}_receptacle"
    assert inside(env, obj, where) and not inside(env, obj, env.task.goals[obj])


def _on_table(env, info):
    assert on_table(env, info["object"])


def _on_ground(env, info):
    assert on_floor(env, info["object"])


def _fallen_can(env, info):
    assert on_table(env, info["object"]) and lying(env, info["object"])


def _can_near_bin(env, info):
    obj = info["object"]
    assert on_floor(env, obj) and not inside(env, obj, "trash_can")
    assert np.hypot(*(pos(env, obj)[:2] - L.BIN_CENTRE)) < 0.5


def _can_held(env, info):
    obj = info["object"]
    assert grasp(env, obj) == 1.0
    assert pos(env, obj)[2] > L.BIN_HEIGHT  # above the rim, not in the bin
    assert np.hypot(*(pos(env, obj)[:2] - L.BIN_CENTRE)) < 0.2


def _dropped_on_ground_lid_open(env, info):
    assert on_floor(env, info["object"]) and lid_angle(env) > 0.1


def _held_not_inserted(env, info):
    obj = info["object"]
    assert grasp(env, obj) == 1.0 and not inside(env, obj, "toolbox")
    assert pos(env, obj)[2] > L.TABLE_TOP + 0.05


def _lid_open_objects_in(env, info):
    assert lid_angle(env) > 0.1 + 0.05  # the spec's closed_tolerance, with margin
    assert all(inside(env, o, "toolbox") for o in env.task.objects)


CONDITIONS = {
    "wrong_broccoli_receptacle": _wrong_receptacle,
    "wrong_corn_receptacle": _wrong_receptacle,
    "wrong_pumpkin_receptacle": _wrong_receptacle,
    "dropped_vegetable_on_table": _on_table,
    "dropped_vegetable_on_ground": _on_ground,
    "fallen_can_on_table": _fallen_can,
    "dropped_can_on_ground": _can_near_bin,
    "can_held_not_released": _can_held,
    "dropped_box": _dropped_on_ground_lid_open,
    "dropped_cable": _dropped_on_ground_lid_open,
    "object_grasped_not_inserted": _held_not_inserted,
    "unclosed_lid": _lid_open_objects_in,
}
#: Failures whose spec role picks the object nearest the gripper among objects on the table
#: or in receptacles, so the initializer must leave the failed object nearest.
NEAREST = {"wrong_broccoli_receptacle", "wrong_corn_receptacle", "wrong_pumpkin_receptacle",
           "dropped_vegetable_on_table", "fallen_can_on_table"}
CASES = [(task, name) for task in sorted(FAILURES) for name in sorted(FAILURES[task])]


def test_the_conditions_cover_every_failure():
    assert {name for _, name in CASES} == set(CONDITIONS)


@pytest.mark.parametrize(("task", "failure"), CASES)
def test_reset_into_failure_reproduces_it_settled(envs, task, failure):
    env = envs[task]
    for seed in SEEDS:
        _, info = env.reset(seed=seed, options={"failure": failure})
        assert info["failure"] == failure
        CONDITIONS[failure](env, info)
        assert max(speeds(env).values()) < 0.05, speeds(env)
        for obj in env.task.objects:  # nothing sank through a surface or flew off
            p = pos(env, obj)
            assert p[2] > -0.002 and np.abs(p[:2] - (1.0, 0.75)).max() < 1.0, (obj, p)
            held = grasp(env, obj) == 1.0
            assert held or in_any_receptacle(env, obj) or on_table(env, obj) or on_floor(
                env, obj), (obj, p)
        if failure in NEAREST:
            grip = env.task_state()["pos"]["gripper"]
            obj = info["object"]
            same = [o for o in env.task.objects if env.task.objects[o] is env.task.objects[obj]
                    and not inside(env, o, env.task.goals[o])]
            nearest = min(same, key=lambda o: np.linalg.norm(pos(env, o) - grip))
            assert nearest == obj


@pytest.mark.parametrize(("task", "failure"), [
    ("sorting_vegetables", "dropped_vegetable_on_table"),
    ("soda_can_disposal", "fallen_can_on_table"),
    ("toolbox_organization", "object_grasped_not_inserted"),
])
def test_the_seed_draws_which_object_fails_and_where(envs, task, failure):
    env = envs[task]
    objects, places = set(), []
    for seed in range(6):
        obj = env.reset(seed=seed, options={"failure": failure})[1]["object"]
        objects.add(obj)
        places.append(pos(env, obj))
    assert len(objects) > 1
    assert np.ptp(np.array(places)[:, :2], axis=0).min() > 0.02


def test_an_unknown_failure_is_a_usage_error_listing_the_valid_names(envs):
    env = envs["soda_can_disposal"]
    with pytest.raises(UnknownFailureError) as caught:
        env.reset(seed=0, options={"failure": "can_exploded"})
    assert isinstance(caught.value, UsageError) and isinstance(caught.value, ValueError)
    message = str(caught.value)
    assert "can_exploded" in message
    assert all(name in message for name in FAILURES["soda_can_disposal"])
