"""The stage machine of M4 and the potential variant: stages advance, never back; terms switch
off; completions pay; latched memories; batched rows equal single evaluations."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from states import spec_of, stack, states

from recospec.errors import DescriptorError
from recospec.reward.settle import compile_descriptor

CAN = {
    "task": "soda_can_disposal",
    "failure": "fallen_can_on_table",
    "stage": "reach",
    "entities": ["gripper", "can_1", "trash can"],
    "confidence": 1.0,
    "reward_mask": [1, 1, 1, 0],
}
BIN = (1.22, 1.34, 0.0)


def can_state(gripper, can, held=0.0):
    pos = {"gripper": list(gripper), "trash_can": list(BIN), "can_1": list(can),
           "can_2": [1.3, 0.8, 0.46], "can_3": [1.4, 0.7, 0.46]}
    return {"pos": pos, "grasp": {"gripper": {"can_1": held, "can_2": 0.0, "can_3": 0.0}}}


def recovery():
    """Reach the lying can, grasp it, carry it over the bin, let go, withdraw."""
    return [
        can_state((1.2, 0.6, 0.55), (1.2, 0.6, 0.433)),            # trigger: 12 cm above
        can_state((1.2, 0.6, 0.47), (1.2, 0.6, 0.433)),            # within 4 cm: reach done
        can_state((1.2, 0.6, 0.45), (1.2, 0.6, 0.433), held=1.0),  # held: grasp done
        can_state((1.2, 1.0, 0.60), (1.2, 1.0, 0.585), held=1.0),  # carried
        can_state((1.22, 1.34, 0.45), (1.22, 1.34, 0.435), held=1.0),  # over the opening
        can_state((1.22, 1.34, 0.45), (1.22, 1.34, 0.36)),         # let go: falling, above the rim
        can_state((1.22, 1.34, 0.45), (1.22, 1.34, 0.07)),         # at rest inside: placed
        can_state((1.0, 1.0, 0.70), (1.22, 1.34, 0.07)),           # the gripper withdraws
    ]


def run(variant, traj):
    reward = compile_descriptor(spec_of("soda_can_disposal"), CAN, variant=variant)
    reward.reset(traj[0])
    return reward, [reward(a, None, b) for a, b in itertools.pairwise(traj)]


def test_a_recovery_moves_through_every_stage_and_ends_done():
    _, outs = run("M4", recovery())
    assert [o.next_stage for o in outs] == [
        "grasp", "transport", "transport", "release", "release", "done", "done"]
    assert [o.stage for o in outs[1:]] == [o.next_stage for o in outs[:-1]]


def test_terms_switch_off_and_the_release_pays():
    _, outs = run("M4", recovery())
    withdraw = outs[-1]
    assert withdraw.total == 0.0 and all(t.gate == 0.0 for t in withdraw.terms.values())
    carry = outs[2]  # in transport: reaching is over, the grasp is kept, placing counts
    assert carry.terms["dist"].gate == 0.0 and carry.terms["grasp"].gate == 1.0
    assert carry.terms["place"].gate == 1.0 and carry.terms["place"].contribution > 0
    fall = outs[4]  # released over the bin: the latched precondition keeps placing on
    assert fall.stage == "release" and fall.terms["place"].contribution > 0
    assert fall.terms["grasp"].gate == 0.0  # letting go costs nothing
    assert [o.stage_reward for o in outs] == [0, 0, 0, 0, 0, 1.0, 0]


def test_m3_tracks_no_stage_and_carrying_the_can_away_costs_it():
    reward, outs = run("M3", recovery())
    assert reward.stage is None and all(o.stage is None for o in outs)
    m3_dist = sum(o.terms["dist"].contribution for o in outs)
    m4_dist = sum(o.terms["dist"].contribution for o in run("M4", recovery())[1])
    assert m3_dist < m4_dist  # ungated terms telescope; M4's dist is off once the can is held


def test_the_recovery_outranks_grasp_and_hold_in_m4_but_not_in_m3():
    hold = recovery()[:3] + [recovery()[2]] * 5
    m4 = sum(o.total for o in run("M4", recovery())[1])
    m4_hold = sum(o.total for o in run("M4", hold)[1])
    assert m4 > m4_hold
    m3 = sum(o.total for o in run("M3", recovery())[1])
    m3_hold = sum(o.total for o in run("M3", hold)[1])
    assert m3 < m3_hold  # the telescoping problem M4 fixes (docs/rewards.md)


def test_a_trigger_state_that_completes_the_start_stage_starts_further_on():
    reward = compile_descriptor(spec_of("soda_can_disposal"), CAN)
    reward.reset(recovery()[2])  # already held at the trigger
    assert reward.stage == "transport"


def test_latched_remembers_the_grasp_after_the_release():
    traj = recovery()
    held = {"task": "soda_can_disposal", "failure": "can_held_not_released", "stage": "transport",
            "entities": ["soda can", "trash can"], "confidence": 1.0, "reward_mask": [0, 0, 1, 0]}
    reward = compile_descriptor(spec_of("soda_can_disposal"), held)
    reward.reset(traj[3])
    outs = [reward(a, None, b) for a, b in itertools.pairwise(traj[3:])]
    assert [o.stage for o in outs[:3]] == ["transport", "release", "release"]
    falling = outs[2]  # not held at s any more, held since the trigger: placing still counts
    assert falling.terms["place"].gate == 1.0 and falling.terms["place"].contribution > 0


def test_reset_rows_keeps_the_other_rows_stage():
    traj = recovery()
    reward = compile_descriptor(spec_of("soda_can_disposal"), CAN)
    reward.reset(stack([traj[0], traj[0]]))
    for a, b in itertools.pairwise(traj[:5]):
        reward(stack([a, a]), None, stack([b, b]))
    assert reward.stage.tolist() == [3, 3]  # release
    reward.reset_rows([1], stack([traj[4], traj[0]]))
    assert reward.stage.tolist() == [3, 0]


@settings(max_examples=40, deadline=None)
@given(st.lists(states("soda_can_disposal"), min_size=2, max_size=6),
       st.sampled_from(["M4", "potential"]))
def test_the_tracked_stage_never_decreases(trajectory, variant):
    reward = compile_descriptor(spec_of("soda_can_disposal"), CAN, variant=variant)
    try:
        reward.reset(trajectory[0])
    except DescriptorError:
        return
    order = reward.stage_names
    seen = [order.index(reward.stage)]
    for a, b in itertools.pairwise(trajectory):
        out = reward(a, None, b)
        assert order.index(out.stage) == seen[-1]
        seen.append(order.index(out.next_stage))
    assert seen == sorted(seen)


@settings(max_examples=30, deadline=None)
@given(st.data(), st.integers(2, 4), st.sampled_from(["M4", "potential"]))
def test_batched_stage_tracking_equals_single_row_by_row(data, n, variant):
    spec = spec_of("soda_can_disposal")
    desc = dict(CAN, entities=["gripper", "soda can", "trash can"])  # rows may bind other cans
    rows = [data.draw(st.lists(states("soda_can_disposal"), min_size=4, max_size=4))
            for _ in range(n)]
    singles = []
    for traj in rows:
        r = compile_descriptor(spec, desc, variant=variant)
        try:
            r.reset(traj[0])
        except DescriptorError:
            return
        singles.append(r)
    batch = compile_descriptor(spec, desc, variant=variant)
    batch.reset(stack([traj[0] for traj in rows]))
    for t in range(3):
        out = batch(stack([traj[t] for traj in rows]), None, stack([traj[t + 1] for traj in rows]))
        for i, (r, traj) in enumerate(zip(singles, rows)):
            one = r(traj[t], None, traj[t + 1])
            assert out.total[i] == one.total
            assert batch.stage_names[out.next_stage[i]] == one.next_stage


def test_streaming_steps_equal_calls():
    traj = recovery()
    a = compile_descriptor(spec_of("soda_can_disposal"), CAN)
    b = compile_descriptor(spec_of("soda_can_disposal"), CAN)
    a.reset(traj[0])
    b.reset(traj[0])
    for s, s1 in itertools.pairwise(traj):
        x, y = a(s, np.zeros(4), s1), b.step(np.zeros(4), s1)
        assert x.to_json() == y.to_json()


@pytest.mark.parametrize("variant", ["M4", "potential"])
def test_info_shows_the_stage(variant):
    _, outs = run(variant, recovery())
    assert outs[0].as_info()["reco/stage"] == "grasp"
