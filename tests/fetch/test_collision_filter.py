"""The robot collision filter: what it switches off, and that reference rollouts end alike.

Exact equality with the unfiltered physics is impossible (the arm does rub the head and torso,
and contact dynamics amplify any difference), so the rollouts compare outcomes: the reset info,
where the objects settled (within a centimetre), and success and Q-score at the end. Both sides
run the same code and base policy, so the check holds whatever the base does;
``benchmarks/check_collision_filter.py`` runs it over every failure and ten seeds, beside the
simulator's own sensitivity to a 5-micrometre nudge.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import recospec.fetch
from recospec.fetch.base_policy import ScriptedBasePolicy
from recospec.fetch.collisions import ARM, BODY, EXCLUDED, UNTOUCHED, filter_robot_collisions
from recospec.fetch.scenes import SCENES
from recospec.fetch.tasks import TASKS


def may_collide(model) -> set[tuple[str, str]]:
    """Body pairs with at least one geom pair that the bits and exclusions let collide."""
    excluded = {(s >> 16, s & 0xFFFF) for s in model.exclude_signature}
    out = set()
    live = [g for g in range(model.ngeom) if model.geom_contype[g] or model.geom_conaffinity[g]]
    for i in live:
        for j in live:
            b1, b2 = int(model.geom_bodyid[i]), int(model.geom_bodyid[j])
            if b1 >= b2 or (b1, b2) in excluded:
                continue
            if (model.geom_contype[i] & model.geom_conaffinity[j]
                    or model.geom_contype[j] & model.geom_conaffinity[i]):
                out.add((model.body(b1).name, model.body(b2).name))
    return out


@pytest.mark.parametrize("task", sorted(SCENES))
def test_only_the_robot_body_against_itself_and_the_arm_and_the_base_on_the_floor_go(task):
    before = may_collide(SCENES[task]().compile())
    after = may_collide(filter_robot_collisions(SCENES[task]()).compile())
    assert after <= before
    gone = before - after
    body_arm = {frozenset((b, a)) for b in BODY for a in ARM}
    body_body = {frozenset((a, b)) for a in BODY for b in BODY if a != b}
    allowed = body_arm | body_body | {frozenset(p) for p in EXCLUDED}
    assert {frozenset(p) for p in gone} <= allowed
    assert frozenset(("robot0:base_link", "floor")) in {frozenset(p) for p in gone}
    assert frozenset(("robot0:head_pan_link", "robot0:forearm_roll_link")) in {
        frozenset(p) for p in gone}
    for pair in before:  # every pair of the gripper, the fingers, objects and scenery stays
        if not set(pair) & set(BODY):
            assert pair in after, pair
        if set(pair) & set(UNTOUCHED):
            assert pair in after, pair
    kept = {frozenset(p) for p in after}
    for obj in TASKS[task].objects:  # a can that rolls to the robot still stops at its base
        assert frozenset(("robot0:base_link", obj)) in kept
        assert frozenset(("robot0:forearm_roll_link", obj)) in kept
    assert frozenset(("robot0:forearm_roll_link", "table")) in kept


@pytest.mark.parametrize("task", sorted(SCENES))
def test_the_gripper_and_fingers_are_not_touched(task):
    before = SCENES[task]().compile()
    after = filter_robot_collisions(SCENES[task]()).compile()
    for name in UNTOUCHED:
        for model in (before, after):
            geoms = np.nonzero(model.geom_bodyid == model.body(name).id)[0]
            assert geoms.size
        g_before = np.nonzero(before.geom_bodyid == before.body(name).id)[0]
        g_after = np.nonzero(after.geom_bodyid == after.body(name).id)[0]
        np.testing.assert_array_equal(before.geom_contype[g_before], after.geom_contype[g_after])
        np.testing.assert_array_equal(before.geom_conaffinity[g_before],
                                      after.geom_conaffinity[g_after])


REFERENCE = [("soda_can_disposal", "fallen_can_on_table", 0),
             ("soda_can_disposal", "fallen_can_on_table", 1),
             ("soda_can_disposal", "can_held_not_released", 0),
             ("sorting_vegetables", "wrong_broccoli_receptacle", 0),
             ("toolbox_organization", "dropped_box", 0),
             ("toolbox_organization", "unclosed_lid", 1)]


def run(task: str, failure: str, seed: int, collision_filter: bool, steps: int = 100):
    env = gym.make(recospec.fetch.ENV_IDS[task], reset_cache=None,
                   collision_filter=collision_filter).unwrapped
    obs, info = env.reset(seed=seed, options={"failure": failure})
    settled = np.array([env.data.qpos[a:a + 3] for a in env._object_qpos])
    base = ScriptedBasePolicy(task, rates={})
    base.reset(seed=seed, info=info)
    for _ in range(steps):
        obs, *_, end = env.step(base.act(obs)[0])
    env.close()
    return info, settled, end


@pytest.mark.parametrize(("task", "failure", "seed"), REFERENCE)
def test_reference_rollouts_end_alike_with_and_without_the_filter(task, failure, seed):
    info_off, settled_off, end_off = run(task, failure, seed, False)
    info_on, settled_on, end_on = run(task, failure, seed, True)
    assert info_on == info_off
    np.testing.assert_allclose(settled_on, settled_off, atol=0.01)
    assert end_on["success"] == end_off["success"]
    assert end_on["qscore"] == pytest.approx(end_off["qscore"], abs=1e-6)
