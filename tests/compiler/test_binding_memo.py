"""The remembered binding steps give what a fresh compilation gives, reasons and notes included."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from recospec.compiler import binding_memo
from recospec.compiler.algorithm import check
from recospec.lang.specindex import spec_for

ROOT = Path(__file__).resolve().parents[2]
TASKS = ("sorting_vegetables", "soda_can_disposal", "toolbox_organization")
EXAMPLES = [p for t in TASKS for p in sorted((ROOT / "examples" / "descriptors" / t).glob("*.json"))]


def outcome(result):
    plan = result.plan
    reasons = None if result.rejection is None else [
        (r.code, r.field, repr(r.value), r.message, r.hint) for r in result.rejection.reasons]
    return (None if plan is None else (plan.fingerprint, plan.roles, plan.terms, plan.notes,
                                       plan.confidence, plan.stages, plan.pays), reasons)


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: f"{p.parent.name}/{p.name}")
@pytest.mark.parametrize("variant", ["M2", "M3", "M4", "potential"])
def test_a_repeat_equals_a_fresh_compilation(path, variant):
    spec = spec_for(path.parent.name)
    text = path.read_bytes().decode("utf-8", "replace")
    binding_memo.BINDINGS.clear()
    fresh = outcome(check(spec, text, variant=variant))
    again = [outcome(check(spec, text, variant=variant)) for _ in range(2)]
    assert again == [fresh, fresh]


@settings(max_examples=60, deadline=None)
@given(confidence=st.floats(0, 1), shuffle=st.randoms(use_true_random=False),
       mask_as_bools=st.booleans())
def test_only_the_confidence_may_differ_between_a_memo_hit_and_its_source(
        confidence, shuffle, mask_as_bools):
    """A repeat with another confidence, entity order or mask spelling is compiled as if
    fresh: the memo's key holds everything but the confidence."""
    path = ROOT / "examples" / "descriptors" / "soda_can_disposal" / "accepted_fallen_can_on_table.json"
    spec = spec_for("soda_can_disposal")
    desc = json.loads(path.read_text(encoding="utf-8"))
    check(spec, json.dumps(desc))  # fill the memo
    desc["confidence"] = confidence
    shuffle.shuffle(desc["entities"])
    if mask_as_bools:
        desc["reward_mask"] = [bool(v) for v in desc["reward_mask"]]
    text = json.dumps(desc)
    hit = outcome(check(spec, text))
    binding_memo.BINDINGS.clear()
    assert hit == outcome(check(spec, text))


def test_the_memo_holds_a_bounded_number_of_specs():
    path = ROOT / "examples" / "descriptors" / "soda_can_disposal" / "accepted_fallen_can_on_table.json"
    text = path.read_text(encoding="utf-8")
    from recospec.lang.loader import load_spec

    binding_memo.BINDINGS.clear()
    for _ in range(binding_memo.MAX_SPECS + 5):
        check(load_spec(ROOT / "specs" / "soda_can_disposal.reco"), text)  # a new spec each time
    assert len(binding_memo.BINDINGS._specs) <= binding_memo.MAX_SPECS


def test_a_reason_shows_the_mask_as_written_even_after_an_equal_mask():
    spec = spec_for("soda_can_disposal")
    path = ROOT / "examples" / "descriptors" / "soda_can_disposal" / "accepted_fallen_can_on_table.json"
    desc = json.loads(path.read_text(encoding="utf-8"))
    shown = []
    for zero in (0.0, -0.0):
        desc["reward_mask"] = [zero] * 4
        result = check(spec, json.dumps(desc))
        shown.append([r.value for r in result.rejection.reasons if r.code == "empty_reward"])
    assert repr(shown[0]) == "[[0.0, 0.0, 0.0, 0.0]]" and repr(shown[1]) == "[[-0.0, -0.0, -0.0, -0.0]]"
