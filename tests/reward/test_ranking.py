"""recospec.reward.ranking: returns per variant and trajectory, and whether a variant ranks."""

from __future__ import annotations

import pytest
from states import spec_of

from recospec.reward.ranking import episode_return, rank
from recospec.reward.settle import compile_descriptor
from recospec.reward.trajectory import Trajectory

CAN = {"task": "soda_can_disposal", "failure": "fallen_can_on_table", "stage": "reach",
       "entities": ["gripper", "can_1", "trash can"], "confidence": 1.0,
       "reward_mask": [1, 1, 1, 0]}
BIN = (1.22, 1.34, 0.0)


def state(gripper, can, held=0.0):
    pos = {"gripper": list(gripper), "trash_can": list(BIN), "can_1": list(can),
           "can_2": [1.3, 0.8, 0.46], "can_3": [1.4, 0.7, 0.46]}
    return {"pos": pos, "grasp": {"gripper": {"can_1": held, "can_2": 0.0, "can_3": 0.0}}}


START = state((1.2, 0.6, 0.55), (1.2, 0.6, 0.433))
NEAR = state((1.2, 0.6, 0.46), (1.2, 0.6, 0.433))
HELD = state((1.2, 0.6, 0.45), (1.2, 0.6, 0.433), held=1.0)
OVER = state((1.22, 1.34, 0.45), (1.22, 1.34, 0.435), held=1.0)
FALLING = state((1.22, 1.34, 0.45), (1.22, 1.34, 0.36))
PLACED = state((1.22, 1.34, 0.45), (1.22, 1.34, 0.07))


def traj(states, recovering, behaviour, action=None):
    actions = tuple(action for _ in states[1:])
    return Trajectory(tuple(states), actions, {"recovering": recovering, "behaviour": behaviour})


def reference():
    return [
        traj([START, NEAR, HELD, OVER, FALLING, PLACED], True, "recovery"),
        traj([START, NEAR, HELD, HELD, HELD, HELD], False, "grasp_hold"),
        traj([START, NEAR, HELD, OVER, OVER, OVER], False, "carry_hold"),
        traj([START] * 6, False, "base"),
    ]


def test_m4_ranks_the_recovery_first_and_m3_does_not():
    report = rank(spec_of("soda_can_disposal"), CAN, reference(), ["r", "g", "c", "b"])
    assert report.variant("M4").ranks and report.variant("M4").margin > 0.5
    assert not report.variant("M3").ranks
    assert report.recovering == [True, False, False, False]
    assert report.to_json()["variants"]["M4"]["ranks"] is True


def test_penalties_read_the_recorded_actions():
    spec = spec_of("soda_can_disposal")
    quiet = traj([START, NEAR], True, "x", None)
    loud = traj([START, NEAR], True, "x", [0.25, 0.25, 0.25, 0.5])
    reward = compile_descriptor(spec, CAN)
    assert episode_return(reward, loud) < episode_return(reward, quiet)
    assert episode_return(reward, loud, penalties=False) == episode_return(reward, quiet)


def test_a_trigger_that_rejects_is_reported_not_ranked():
    lifted = state((1.2, 0.6, 0.8), (1.2, 0.6, 0.7))  # not on the table: not this failure
    trajectories = [*reference(), traj([lifted, lifted], False, "elsewhere")]
    report = rank(spec_of("soda_can_disposal"), CAN, trajectories, list("rgcbe"), variants=["M4"])
    m4 = report.variant("M4")
    assert m4.rejected == [4] and m4.returns[4] is None and not m4.ranks


@pytest.mark.parametrize("side", [True, False])
def test_a_missing_side_cannot_rank(side):
    only = [t for t in reference() if t.meta["recovering"] is side]
    report = rank(spec_of("soda_can_disposal"), CAN, only, ["x"] * len(only), variants=["M4"])
    assert report.variant("M4").margin is None and not report.variant("M4").ranks


def test_the_potential_return_is_discounted_and_telescopes():
    spec = spec_of("soda_can_disposal")
    reward = compile_descriptor(spec, CAN, variant="potential", gamma=0.9)
    t = reference()[0]
    total = episode_return(reward, t, penalties=False)
    reward.reset(t.states[0])
    outs = [reward(a, None, b) for a, b in zip(t.states, t.states[1:])]
    expected = 0.9 ** len(outs) * outs[-1].potential[1] - outs[0].potential[0]
    assert total == pytest.approx(expected, abs=1e-9)
