"""Success and Q-score from the spec's own predicate and rubric (the paper's Q-score criteria)."""

from __future__ import annotations

import pytest
from states import spec_of

from recospec.errors import UsageError
from recospec.reward.metrics import TaskMetrics

BIN = [0.9, 1.2, 0.25]


def soda_state(in_bin: int) -> dict:
    pos = {"trash_can": BIN, "gripper": [1.0, 0.6, 0.6]}
    for i in range(1, 4):
        pos[f"can_{i}"] = [0.9, 1.2, 0.3] if i <= in_bin else [1.2 + 0.1 * i, 0.6, 0.46]
    # placed = inside and let go: the gripper holds none of them
    return {"pos": pos, "grasp": {"gripper": {f"can_{i}": 0.0 for i in range(1, 4)}}}


def test_a_can_held_inside_the_bin_is_not_placed():
    m = TaskMetrics(spec_of("soda_can_disposal"), "soda_can_disposal")
    state = soda_state(3)
    assert m.success(state)
    state["grasp"]["gripper"]["can_1"] = 1.0
    assert not m.success(state) and m.qscore(state) == pytest.approx(0.6)


@pytest.mark.parametrize("in_bin, q", [(0, 0.0), (1, 0.3), (2, 0.6), (3, 1.0)])
def test_soda_can_rubric(in_bin, q):
    m = TaskMetrics(spec_of("soda_can_disposal"), "soda_can_disposal")
    assert m.qscore(soda_state(in_bin)) == pytest.approx(q)
    assert m.success(soda_state(in_bin)) is (in_bin == 3)


def test_toolbox_rubric_credits_once_each():
    m = TaskMetrics(spec_of("toolbox_organization"), "toolbox_organization")
    box = [1.3, 0.75, 0.45]
    state = {"pos": {"cable": [1.3, 0.78, 0.45], "camera_box": [0.8, 0.2, 0.03], "toolbox": box,
                     "toolbox_lid": [1.3, 0.7, 0.55]},
             "angle": {"toolbox_lid": 1.0},
             "grasp": {"gripper": {"cable": 0.0, "camera_box": 0.0}}}
    assert m.qscore(state) == pytest.approx(0.30)
    assert m.credits(state) == {"placed(cable, toolbox)": 0.3}
    state["angle"]["toolbox_lid"] = 0.0
    assert m.qscore(state) == pytest.approx(0.70)
    assert not m.success(state)


def test_unknown_task_is_our_error():
    with pytest.raises(UsageError):
        TaskMetrics(spec_of("soda_can_disposal"), "nope")
