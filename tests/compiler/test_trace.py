"""The compile trace: what check and explain say about roles the trigger state decides."""

from __future__ import annotations

import json

from states import ROOT

from recospec.compiler.trace import accepted_lines
from recospec.lang.loader import load_spec
from recospec.reward.settle import check

TUTORIAL = ROOT / "examples" / "tutorial"
SPEC = load_spec(TUTORIAL / "mug_stowing.reco")
DESCRIPTOR = json.loads((TUTORIAL / "door_closed_on_mug.json").read_text(encoding="utf-8"))
TRIGGER = json.loads((TUTORIAL / "door_closed_on_mug_trigger.json").read_text(encoding="utf-8"))


def _line(lines: list[str], needle: str) -> str:
    found = [line for line in lines if needle in line]
    assert len(found) == 1, (needle, lines)
    return found[0]


def test_a_single_candidate_whose_filter_reads_state_is_not_shown_as_settled():
    lines = accepted_lines(check(SPEC, DESCRIPTOR), spec=SPEC)
    assert "to be confirmed" in _line(lines, "door = cabinet_door  (")
    assert _line(lines, "target = cabinet").strip().endswith("target = cabinet")  # a static filter


def test_the_trigger_state_confirms_it_and_the_reward_line_names_the_settled_entity():
    lines = accepted_lines(check(SPEC, DESCRIPTOR, trigger_state=TRIGGER), spec=SPEC)
    assert "confirmed by the trigger state" in _line(lines, "door = cabinet_door  (")
    reward = _line(lines, "reward      R =")
    assert "mug_2" in reward and "mug_1" not in reward and "{" not in reward


def test_without_a_trigger_the_reward_line_shows_the_pool():
    reward = _line(accepted_lines(check(SPEC, DESCRIPTOR), spec=SPEC), "reward      R =")
    assert "{mug_1|mug_2}" in reward
