"""specs/planar.reco: point goals and planar placement, compiled and evaluated on plain data.

A push task whose target is a point (``point_goal``: a radius, no height) rather than a
receptacle; its predicates and potentials are checked on hand-made states through the task
metrics, the compiled reward, and ``recospec eval`` (the standalone interpreter).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from recospec.cli import main
from recospec.lang.loader import load, load_spec
from recospec.reward.metrics import TaskMetrics
from recospec.reward.settle import compile_descriptor

SPEC = """
import "planar.reco"

task push_to_spot {
  instruction "Push the block onto the spot."
  components dist, place_xy, place_point
  entity gripper: gripper
  entity block: object
  entity spot: point_goal { radius = 0.05 }
  entity bin: receptacle { radius = 0.1 height = 0.2 }
  goal block -> spot
  stage reach
  stage push
  success at_point(block, spot)
  rubric {
    credit 0.1 when at_xy(block, spot)
    credit 0.2 when at_xy(block, bin)
    credit 0.3 when placed_at(block, spot)
  }
  failure pushed_short {
    stages reach, push
    complete push when at_xy(obj, target)
    role gripper: gripper
    role obj: object
    role target: point_goal where target == goal(obj)
    mask dist = 0, place_xy = 1, place_point = 1
    bind dist(gripper, obj)
    bind place_xy(obj, target) { gate push: touched(obj) }
    bind place_point(obj, target)
  }
}
"""
DESCRIPTOR = {"task": "push_to_spot", "failure": "pushed_short", "stage": "push",
              "entities": ["gripper", "block", "spot"], "confidence": 0.9,
              "reward_mask": [0, 1, 1]}


def state(block, *, touching=True, held=0.0):
    return {"pos": {"gripper": [0.0, 0.0, 0.45], "block": list(block), "spot": [0.5, 0.0, 0.4],
                    "bin": [0.0, 1.0, 0.3]},
            "grasp": {"gripper": {"block": held}},
            "contact": {"gripper": {"block": touching}}}


@pytest.fixture(scope="module")
def spec_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("planar") / "push_to_spot.reco"
    path.write_text(SPEC, encoding="utf-8")
    return path


def test_the_planar_library_and_a_spec_using_it_load_without_diagnostics(spec_path):
    shipped = Path(__file__).resolve().parents[2] / "specs" / "planar.reco"
    for path in (spec_path, shipped):
        result = load(path)
        assert result.ok and not result.diagnostics, [d.render() for d in result.diagnostics]


def test_at_xy_ignores_height_and_at_point_does_not(spec_path):
    metrics = TaskMetrics(load_spec(spec_path), "push_to_spot")
    above = state([0.5, 0.02, 0.9])  # over the spot, half a metre up
    assert metrics.credits(above) == {"at_xy(block, spot)": 0.1}
    assert not metrics.success(above)
    on_spot = state([0.5, 0.02, 0.41])
    assert metrics.success(on_spot) and metrics.qscore(on_spot) == 1.0
    assert "placed_at(block, spot)" in metrics.credits(on_spot)
    assert "placed_at(block, spot)" not in metrics.credits(state([0.5, 0.02, 0.41], held=1.0))
    # the receptacle fits the same planar predicate through its radius
    assert metrics.credits(state([0.05, 0.95, 1.5])) == {"at_xy(block, bin)": 0.2}


def test_place_xy_and_place_point_potentials_on_plain_states(spec_path):
    reward = compile_descriptor(load_spec(spec_path), DESCRIPTOR)
    trigger = state([0.2, 0.0, 0.4])
    reward.reset(trigger)
    out = reward(trigger, [0.0, 0.0, 0.0, 0.0], state([0.35, 0.0, 0.9]))
    assert out.terms["place_xy"].contribution == pytest.approx(1 - 0.15 / 0.3)
    assert out.terms["place_point"].contribution == pytest.approx(1 - math.hypot(0.15, 0.5) / 0.3)
    # the contact gate shuts planar progress on a step that begins without contact
    shut = reward(state([0.35, 0.0, 0.9], touching=False), [0.0] * 4, state([0.4, 0.0, 0.9]))
    assert shut.terms["place_xy"].gate == 0 and shut.terms["place_xy"].contribution == 0


def test_the_standalone_interpreter_evaluates_a_trajectory(spec_path, tmp_path, capsys):
    trace = tmp_path / "push.jsonl"
    rows = [state([0.2, 0.0, 0.4]), state([0.35, 0.0, 0.4]), state([0.5, 0.0, 0.4])]
    trace.write_text("".join(json.dumps({**s, "action": [0, 0, 0, 0]}) + "\n" for s in rows))
    descriptor = tmp_path / "d.json"
    descriptor.write_text(json.dumps(DESCRIPTOR))
    code = main(["eval", "--descriptor", str(descriptor), "--trace", str(trace),
                 "--spec", str(spec_path), "--json"])
    report = json.loads(capsys.readouterr().out)
    assert code == 0
    assert report["totals"]["place_xy"] == pytest.approx(1.0)
    assert report["totals"]["place_point"] == pytest.approx(1.0)
    assert report["steps"][-1]["next_stage"] == "done"  # at_xy completed the push
