"""recospec.train.recording: the ranking set recorded from a failure state, labelled, readable."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco")
pytest.importorskip("gymnasium_robotics")

from recospec.fetch.behaviours import LID_HACKS, PICK_HACKS, hacks_for
from recospec.reward.trajectory import read_trajectory
from recospec.train.recording import record_failure


def test_hacks_cover_the_issue_list():
    assert len(PICK_HACKS) >= 8 and hacks_for("fallen_can_on_table") == PICK_HACKS
    assert hacks_for("unclosed_lid") == LID_HACKS


def test_a_recording_is_labelled_scaled_and_readable(tmp_path):
    paths = record_failure("soda_can_disposal", "can_held_not_released", tmp_path,
                           seeds=[50_000], horizon=40,
                           behaviours=["base", "recovery", "carry_hold"])
    assert [p.name for p in paths] == [f"can_held_not_released_50000_{b}.npz"
                                       for b in ("base", "recovery", "carry_hold")]
    trajs = {t.meta["behaviour"]: t for t in map(read_trajectory, paths)}
    for t in trajs.values():
        assert len(t.states) == 41 and len(t.actions) == 40
        assert set(t.meta) >= {"recovering", "task", "failure", "seed", "scale", "roles"}
        scale = np.asarray(t.meta["scale"])
        assert all(np.all(np.abs(a) <= scale + 1e-6) for a in t.actions)  # executed residual
    assert all(np.allclose(a, 0) for a in trajs["base"].actions)  # the base adds nothing
    assert not trajs["carry_hold"].meta["recovering"]  # it never lets go


def test_a_rank_of_a_recording_runs(tmp_path, capsys):
    from recospec.cli import main

    record_failure("soda_can_disposal", "can_held_not_released", tmp_path, seeds=[50_000],
                   horizon=30, behaviours=["base", "carry_hold"])
    code = main(["rank", str(tmp_path), "--task", "soda_can_disposal",
                 "--failure", "can_held_not_released", "--variant", "M3", "M4"])
    # nothing recovers in 30 steps: no variant can rank a recovery that is not there
    assert code == 1 and "n/a" in capsys.readouterr().out
