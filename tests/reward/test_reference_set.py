"""The shipped ranking reference set (examples/ranking/): M4 ranks every recovery first.

examples/ranking/<failure>/ holds Fetch rollouts recorded with ``recospec rank --record`` on two
scene seeds: the base alone, the hand-written recovery, and the reward hacks of
recospec/fetch/behaviours.py. The rule checked is the issue's, not a number: on every one of the
12 paper failures every recovering rollout outranks every other under M4, with the spec's action
penalties and without. M2, M3 and the potential variant are reported in docs/results/ranking.md as
they come out and are not asserted.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from recospec.compiler.canonical import canonical_descriptor
from recospec.lang.specindex import load_task_spec
from recospec.reward.ranking import rank
from recospec.reward.trajectory import read_trajectory

ROOT = Path(__file__).resolve().parents[2] / "examples" / "ranking"
FAILURES = {
    "soda_can_disposal": ["fallen_can_on_table", "dropped_can_on_ground", "can_held_not_released"],
    "toolbox_organization": ["dropped_box", "dropped_cable", "object_grasped_not_inserted",
                             "unclosed_lid"],
    "sorting_vegetables": ["wrong_broccoli_receptacle", "wrong_corn_receptacle",
                           "wrong_pumpkin_receptacle", "dropped_vegetable_on_table",
                           "dropped_vegetable_on_ground"],
}
CASES = [(task, f) for task, failures in FAILURES.items() for f in failures]


def load(failure):
    paths = sorted(p for p in (ROOT / failure).iterdir() if p.suffix == ".npz")
    return paths, [read_trajectory(p) for p in paths]


def test_the_set_covers_every_failure_of_the_three_paper_specs():
    for task, failures in FAILURES.items():
        assert set(failures) == {f.name for f in load_task_spec(task).task(task).failures}
    assert sorted(p.name for p in ROOT.iterdir() if p.is_dir()) == sorted(f for _, f in CASES)


@pytest.mark.parametrize(("task", "failure"), CASES)
def test_each_failure_has_recoveries_the_base_alone_and_hacks(task, failure):
    _, trajectories = load(failure)
    behaviours = [t.meta["behaviour"] for t in trajectories]
    # Labels are outcomes: a hack that happens to finish the task (opening over the bin) recovers.
    assert all(t.meta["recovering"] for t in trajectories if t.meta["behaviour"] == "recovery")
    assert not any(t.meta["recovering"] for t in trajectories if t.meta["behaviour"] == "base")
    assert not all(t.meta["recovering"] for t in trajectories)
    assert behaviours.count("recovery") >= 2 and behaviours.count("base") >= 2
    hacks = {b for b in behaviours if b not in ("recovery", "base")}
    assert len(hacks) >= (5 if failure == "unclosed_lid" else 8)


@pytest.mark.parametrize("penalties", [True, False], ids=["penalties", "no-penalties"])
@pytest.mark.parametrize(("task", "failure"), CASES)
def test_m4_ranks_every_recovery_first(task, failure, penalties):
    paths, trajectories = load(failure)
    spec = load_task_spec(task)
    report = rank(spec, canonical_descriptor(spec, task, failure), trajectories,
                  [p.name for p in paths], variants=["M4"], penalties=penalties)
    assert report.variant("M4").ranks, report.to_json()
