"""The compiled reward: R = sum m_k g_k (phi_k(s') - phi_k(s)) - Omega, on plain-data states."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from states import any_finite, spec_of, stack, states

from recospec.errors import DescriptorError, StateError
from recospec.reward.settle import compile_descriptor

CAN = {
    "task": "soda_can_disposal",
    "failure": "fallen_can_on_table",
    "stage": "grasp",
    "entities": ["gripper", "soda can", "trash can"],
    "confidence": 0.8,
    "reward_mask": [1, 1, 1, 0],
}
LID = {
    "task": "toolbox_organization",
    "failure": "unclosed_lid",
    "stage": "close",
    "entities": ["gripper", "lid"],
    "confidence": 0.9,
    "reward_mask": [1, 0, 0, 1],
}


def can_state(gripper=(1.0, 0.6, 0.6), cans=None, grasp=0.0, trash=(0.9, 1.2, 0.25)):
    cans = cans or {1: (1.2, 0.6, 0.43), 2: (1.3, 0.8, 0.43), 3: (1.4, 0.7, 0.43)}
    pos = {"gripper": list(gripper), "trash_can": list(trash)}
    pos.update({f"can_{i}": list(p) for i, p in cans.items()})
    return {
        "pos": pos,
        "grasp": {"gripper": {f"can_{i}": grasp for i in (1, 2, 3)}},
    }


def soda():
    return spec_of("soda_can_disposal")


def test_reset_settles_deferred_roles_by_the_trigger_state():
    reward = compile_descriptor(soda(), CAN)
    reward.reset(can_state(gripper=(1.29, 0.8, 0.5)))  # nearest can to the gripper: can_2
    assert reward.bindings == [{"gripper": "gripper", "obj": "can_2", "target": "trash_can"}]


def test_progress_towards_the_can_is_rewarded_and_normalized_at_trigger():
    reward = compile_descriptor(soda(), CAN, variant="M3")
    s0 = can_state(gripper=(1.2, 0.6, 0.63))  # 20 cm above can_1
    reward.reset(s0)
    s1 = can_state(gripper=(1.2, 0.6, 0.53))  # halfway down
    out = reward(s0, None, s1)
    assert out.terms["dist"].delta == pytest.approx(0.5)
    assert out.total == pytest.approx(0.5)


def test_grasp_before_place_gate_blocks_placement_until_held():
    reward = compile_descriptor(soda(), CAN)  # M4, stage grasp: place is gated
    s0 = can_state(gripper=(1.2, 0.6, 0.45))
    reward.reset(s0)
    moved = can_state(gripper=(1.2, 0.6, 0.45), cans={1: (1.1, 0.8, 0.43), 2: (1.3, 0.8, 0.43),
                                                      3: (1.4, 0.7, 0.43)})
    out = reward(s0, None, moved)
    assert out.terms["place"].gate == 0.0 and out.terms["place"].contribution == 0.0
    held = can_state(gripper=(1.2, 0.6, 0.45), grasp=1.0)
    out = reward(held, None, moved)
    assert out.terms["place"].gate == 1.0 and out.terms["place"].contribution > 0


def test_penalties_follow_the_spec_coefficients():
    reward = compile_descriptor(soda(), CAN)
    s0 = can_state()
    reward.reset(s0)
    a1 = np.array([0.5, -0.5, 0.0, 1.0])
    out = reward(s0, a1, s0)
    assert out.penalties["residual"] == pytest.approx(0.01 * 1.5)
    assert out.penalties["smoothness"] == pytest.approx(0.01 * 1.5)
    assert out.penalties["action_delta"] == pytest.approx(0.005 * 2.0)
    assert out.penalties["sign_flip"] == 0.0
    out = reward(s0, -a1, s0)  # three dimensions flip sign
    assert out.penalties["sign_flip"] == pytest.approx(0.01 * 3)
    assert out.penalties["action_delta"] == pytest.approx(0.005 * 4.0)
    reward.reset(s0)  # the history is cleared
    assert reward(s0, a1, s0).penalties["sign_flip"] == 0.0


def test_zero_normalizer_at_trigger_stays_finite():
    reward = compile_descriptor(soda(), CAN, variant="M3")
    on_can = can_state(gripper=(1.2, 0.6, 0.43))  # gripper exactly at can_1: d_init = 0
    reward.reset(on_can)
    away = can_state(gripper=(1.2, 0.6, 0.53))
    for a, b in ((on_can, on_can), (on_can, away), (away, on_can)):
        out = reward(a, None, b)
        assert math.isfinite(out.total)


def test_close_component_on_the_lid():
    spec = spec_of("toolbox_organization")
    reward = compile_descriptor(spec, LID)
    def lid(angle, touching):
        return {"pos": {"gripper": [1.0, 0.7, 0.6], "toolbox_lid": [1.2, 0.7, 0.55]},
                "angle": {"toolbox_lid": angle},
                "contact": {"gripper": {"toolbox_lid": touching}}}
    reward.reset(lid(1.2, False))
    assert reward(lid(1.2, False), None, lid(0.6, False)).terms["close"].contribution == 0.0
    out = reward(lid(1.2, True), None, lid(0.6, True))
    assert out.terms["close"].contribution == pytest.approx(0.5)


def test_missing_state_values_name_the_channel_and_entity():
    reward = compile_descriptor(soda(), CAN)
    s = can_state()
    reward.reset(s)
    broken = {"pos": dict(s["pos"]), "grasp": s["grasp"]}
    del broken["pos"]["trash_can"]
    with pytest.raises(StateError, match="trash_can"):
        reward(s, None, broken)


def test_reward_before_reset_is_our_error():
    reward = compile_descriptor(soda(), CAN)
    with pytest.raises(StateError, match="reset"):
        reward(can_state(), None, can_state())


def test_a_trigger_state_that_contradicts_the_descriptor_rejects():
    reward = compile_descriptor(soda(), CAN)
    all_in_bin = can_state(cans={i: (0.9, 1.2, 0.25) for i in (1, 2, 3)})
    with pytest.raises(DescriptorError) as info:
        reward.reset(all_in_bin)
    assert info.value.rejection.codes == ("missing_role",)


# ---- properties -------------------------------------------------------------------------------

def _triggered(variant, trigger):
    reward = compile_descriptor(soda(), CAN, variant=variant)
    try:
        reward.reset(trigger)
    except DescriptorError:
        return None  # a random scene may not show this failure at all
    return reward


@settings(max_examples=60, deadline=None)
@given(states("soda_can_disposal", coords=any_finite()), states("soda_can_disposal", coords=any_finite()),
       st.lists(any_finite(), min_size=4, max_size=4))
def test_rewards_are_finite_for_every_finite_state(s0, s1, action):
    for variant in ("M2", "M3", "M4", "potential"):
        reward = _triggered(variant, s0)
        if reward is None:
            continue
        out = reward(s0, np.asarray(action), s1)
        assert math.isfinite(out.total)
        assert all(math.isfinite(t.contribution) for t in out.terms.values())


@settings(max_examples=40, deadline=None)
@given(st.lists(states("soda_can_disposal"), min_size=3, max_size=3), st.data())
def test_batched_equals_per_step(trajectory, data):
    n = 3
    triggers = [data.draw(states("soda_can_disposal")) for _ in range(n)]
    singles = []
    for trig in triggers:
        r = _triggered("M4", trig)
        if r is None:
            return
        singles.append(r)
    batch = compile_descriptor(soda(), CAN)
    batch.reset(stack(triggers))
    actions = [np.asarray(data.draw(st.lists(st.floats(-1, 1), min_size=4, max_size=4)))
               for _ in range(n)]
    for step in range(len(trajectory) - 1):
        s, s1 = trajectory[step], trajectory[step + 1]
        expected = [r(s, actions[i], s1).total for i, r in enumerate(singles)]
        got = batch(stack([s] * n), np.stack(actions), stack([s1] * n)).total
        assert got.tolist() == expected  # bit-identical, not approximately equal


@settings(max_examples=40, deadline=None)
@given(states("soda_can_disposal"), states("soda_can_disposal"))
def test_m4_with_every_gate_open_equals_m3(s0, s1):
    m3, m4 = _triggered("M3", s0), _triggered("M4", s0)
    if m3 is None:
        return
    for s in (s0, s1):
        for e in ("can_1", "can_2", "can_3"):
            s["grasp"]["gripper"][e] = 1.0  # held: grasp_before_place open
    out3 = m3(s0, None, s1)
    out4 = m4(s0, None, s1)
    if all(t.gate == 1.0 for t in out4.terms.values()):
        assert out3.total == out4.total


@settings(max_examples=30, deadline=None)
@given(states("soda_can_disposal"), states("soda_can_disposal"))
def test_compiling_twice_gives_identical_rewards(s0, s1):
    a, b = _triggered("M4", s0), _triggered("M4", s0)
    if a is None:
        return
    assert a.fingerprint == b.fingerprint
    assert a(s0, np.ones(4), s1).to_json() == b(s0, np.ones(4), s1).to_json()


@settings(max_examples=30, deadline=None)
@given(st.lists(states("soda_can_disposal"), min_size=2, max_size=5))
def test_potential_mode_telescopes(trajectory):
    """Sum of gamma^t F_t = gamma^T Phi(s_T) - Phi(s_0): shaping that preserves optimal policies."""
    gamma = 0.9
    reward = compile_descriptor(soda(), CAN, variant="potential", gamma=gamma)
    try:
        reward.reset(trajectory[0])
    except DescriptorError:
        return
    total = 0.0
    outs = []
    for t in range(len(trajectory) - 1):
        out = reward(trajectory[t], None, trajectory[t + 1])
        total += gamma**t * out.total
        outs.append(out)
    for before, after in itertools.pairwise(outs):  # Phi(s', u') of a step is Phi(s, u) of the next
        assert after.potential[0] == pytest.approx(before.potential[1], abs=1e-9)
    T = len(trajectory) - 1
    phi_0, phi_T = outs[0].potential[0], outs[-1].potential[1]
    assert total == pytest.approx(gamma**T * phi_T - phi_0, abs=1e-6)


def test_reset_rows_leaves_the_other_rows_alone():
    reward = compile_descriptor(soda(), dict(CAN, entities=["gripper", "can_1", "trash can"]),
                                variant="M3")
    far, near = can_state(gripper=(1.2, 0.6, 0.83)), can_state(gripper=(1.2, 0.6, 0.53))
    reward.reset(stack([far, far]))
    a = np.ones((2, 4))
    reward(stack([far, far]), a, stack([far, far]))
    reward.reset_rows([1], stack([near, near]))  # row 1 re-triggers closer to the can
    out = reward(stack([near, near]), a, stack([near, near]))
    assert out.penalties["action_delta"].tolist() == [0.0, 0.005 * 4]  # row 0 kept its history
    moved = can_state(gripper=(1.2, 0.6, 0.48))
    d = reward(stack([near, near]), None, stack([moved, moved])).terms["dist"].delta
    assert d[0] == pytest.approx(0.05 / 0.4)  # row 0 still normalized by its own d_init (0.4)
    assert d[1] == pytest.approx(0.05 / 0.1)


def test_a_state_filter_is_checked_on_the_trigger_even_for_a_single_candidate():
    held = {"task": "soda_can_disposal", "failure": "can_held_not_released", "stage": "release",
            "entities": ["can_2", "trash can"], "confidence": 0.9, "reward_mask": [0, 0, 1, 0]}
    reward = compile_descriptor(soda(), held)
    assert reward.plan.roles["obj"].status == "resolved"
    with pytest.raises(DescriptorError) as info:
        reward.reset(can_state(grasp=0.0))  # nothing is held: the scene contradicts it
    assert info.value.rejection.codes == ("missing_role",)
    reward.reset(can_state(grasp=1.0))
    assert reward.bindings == [{"obj": "can_2", "target": "trash_can"}]


@settings(max_examples=30, deadline=None)
@given(st.lists(states("soda_can_disposal"), min_size=2, max_size=5), st.sampled_from(["M3", "M4", "potential"]))
def test_streaming_step_equals_calling_on_pairs(trajectory, variant):
    a, b = _triggered(variant, trajectory[0]), _triggered(variant, trajectory[0])
    if a is None:
        return
    for t in range(len(trajectory) - 1):
        action = np.full(4, 0.1 * t)
        assert a.step(action, trajectory[t + 1]).to_json() == b(trajectory[t], action,
                                                                 trajectory[t + 1]).to_json()


def test_a_batched_trigger_checks_the_filter_on_every_row():
    held = {"task": "soda_can_disposal", "failure": "can_held_not_released", "stage": "release",
            "entities": ["can_2", "trash can"], "confidence": 0.9, "reward_mask": [0, 0, 1, 0]}
    reward = compile_descriptor(soda(), held)
    reward.reset(stack([can_state(grasp=1.0)] * 3))
    with pytest.raises(DescriptorError) as info:
        reward.reset(stack([can_state(grasp=1.0), can_state(grasp=0.0), can_state(grasp=1.0)]))
    assert info.value.rejection.codes == ("missing_role",)


@settings(max_examples=60, deadline=None)
@given(states("soda_can_disposal"), states("soda_can_disposal"), states("soda_can_disposal"),
       st.sampled_from(["fallen_can_on_table", "dropped_can_on_ground", "can_held_not_released"]))
def test_m2_sums_every_component_over_every_can_whatever_failed(trigger, s0, s1, failure):
    """The paper's R_M2: sum over the task mask and the task-level entities E_l, no gates."""
    def norm(s, a, b):
        return float(np.linalg.norm(np.subtract(s["pos"][a], s["pos"][b])))

    cans = ("can_1", "can_2", "can_3")
    pairs = [("gripper", c) for c in cans] + [(c, "trash_can") for c in cans]
    assume(all(norm(trigger, a, b) > 1e-6 for a, b in pairs))

    def progress(s, a, b):
        return max(-1.0, 1.0 - norm(s, a, b) / norm(trigger, a, b))

    expected = sum(
        progress(s1, a, b) - progress(s0, a, b) for a, b in pairs
    ) + sum(s1["grasp"]["gripper"][c] - s0["grasp"]["gripper"][c] for c in cans)
    desc = {**CAN, "failure": failure, "stage": "transport"}
    reward = compile_descriptor(soda(), desc, variant="M2")
    reward.reset(trigger)
    out = reward(s0, None, s1)
    assert sorted(out.terms) == sorted(
        [f"dist[gripper,{c}]" for c in cans] + [f"grasp[gripper,{c}]" for c in cans]
        + [f"place[{c},trash_can]" for c in cans]
    )
    assert out.total == pytest.approx(expected, rel=1e-9, abs=1e-9)
