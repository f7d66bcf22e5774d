"""Algorithm 1: one negative test per rejection code, and the rules stated for all inputs."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from states import ROOT, plan_of, spec_of

from recospec.compiler.algorithm import VARIANTS, check
from recospec.compiler.stages import select_gate
from recospec.descriptor.rejection import REJECTION_CODES
from recospec.errors import DescriptorError, UsageError
from recospec.lang.labels import normalize_label
from recospec.lang.loader import load_spec
from recospec.reward.settle import compile_descriptor

BROCCOLI = {
    "task": "sorting_vegetables",
    "failure": "wrong_broccoli_receptacle",
    "stage": "grasp",
    "entities": ["gripper", "broccoli", "yellow bowl", "red_dish"],
    "confidence": 0.91,
    "reward_mask": [0, 1, 1, 0],
}
CAN = {
    "task": "soda_can_disposal",
    "failure": "fallen_can_on_table",
    "stage": "reach",
    "entities": ["gripper", "soda can", "trash can"],
    "confidence": 0.8,
    "reward_mask": [1, 1, 1, 0],
}


def veg():
    return spec_of("sorting_vegetables")


def codes(spec, desc, **kw):
    result = check(spec, desc, **kw)
    return set(result.rejection.codes) if result.rejection else set()


def with_(base, **changes):
    d = dict(base)
    for k, v in changes.items():
        if v is ...:
            d.pop(k)
        else:
            d[k] = v
    return d


# ---- accepted ---------------------------------------------------------------------------------


def test_paper_example_is_accepted_with_the_papers_bindings():
    plan = plan_of(veg(), BROCCOLI)
    assert plan.failure == "wrong_broccoli_receptacle" and plan.stage == "grasp"
    assert plan.roles["gripper"].value == "gripper"
    assert plan.roles["target"].value == "middle_red_dish"
    # which broccoli is misplaced is a state question: deferred, not guessed
    assert plan.roles["obj"].status == "deferred"
    assert plan.roles["obj"].candidates == ("broccoli_1", "broccoli_2", "broccoli_3")
    terms = {t.component: t for t in plan.terms}
    assert set(terms) == {"grasp", "place"}
    start = plan.start
    assert terms["grasp"].args == ("gripper", "obj")
    assert terms["grasp"].stage_gates[start].expr is None and not terms["grasp"].stage_gates[start].off
    assert terms["place"].args == ("obj", "target") and terms["place"].stage_gates[start].expr is not None


@pytest.mark.parametrize(
    "label", ["Wrong-Broccoli-Receptacle", "wrong broccoli receptacle", "WRONG_BROCCOLI_RECEPTACLE",
              "  wrong--broccoli  receptacle!", "misplaced broccoli"],
)
def test_failure_labels_normalize_case_separators_and_aliases(label):
    assert check(veg(), with_(BROCCOLI, failure=label)).accepted


def test_normalization_is_nothing_fuzzier():
    assert codes(veg(), with_(BROCCOLI, failure="wrong brocoli receptacle")) == {"unknown_failure"}
    assert codes(veg(), with_(BROCCOLI, stage="grasps")) == {"unknown_stage"}


def test_stage_aliases_and_task_may_be_left_out_for_a_single_task_spec():
    assert check(veg(), with_(BROCCOLI, stage="Re-Grasp", task=...)).accepted


def test_confidence_equal_to_the_minimum_passes():
    assert check(veg(), with_(BROCCOLI, confidence=0.5)).accepted
    assert codes(veg(), with_(BROCCOLI, confidence=0.4999)) == {"low_confidence"}


def test_json_booleans_are_accepted_in_the_mask():
    assert check(veg(), with_(BROCCOLI, reward_mask=[False, True, True, False])).accepted


def test_extra_entities_are_a_candidate_pool_not_an_argument_list():
    extra = with_(BROCCOLI, entities=BROCCOLI["entities"] + ["table", "corn", "floor", "pumpkin"])
    a, b = plan_of(veg(), BROCCOLI), plan_of(veg(), extra)
    assert {n: (r.status, r.value, r.candidates) for n, r in a.roles.items()} == {
        n: (r.status, r.value, r.candidates) for n, r in b.roles.items()
    }
    assert a.fingerprint == b.fingerprint


def test_every_variant_compiles_from_the_same_descriptor():
    plans = {v: plan_of(veg(), BROCCOLI, variant=v) for v in VARIANTS}
    assert all(not t.stage_gates for t in plans["M3"].terms) and not plans["M3"].stages
    assert any(t.gated for t in plans["M4"].terms) and plans["M4"].stages
    # M2 uses the task-level mask (dist, grasp, place) and binds, over every vegetable (E_l)
    m2 = plans["M2"].terms
    assert [t.component for t in m2] == ["dist"] * 7 + ["grasp"] * 7 + ["place"] * 7
    assert not any(t.from_roles for t in m2)
    assert len({t.name for t in m2}) == len(m2)
    assert "place[corn_2,right_red_dish]" in {t.name for t in m2}
    assert len({p.fingerprint for p in plans.values()}) == len(VARIANTS)


def test_unknown_variant_is_a_usage_error():
    with pytest.raises(UsageError):
        check(veg(), BROCCOLI, variant="M9")


def test_gate_selection_by_stage():
    spec = spec_of("soda_can_disposal")
    bind = spec.tasks["soda_can_disposal"].failure("fallen_can_on_table").bind_for("place")
    assert select_gate(bind, "grasp")[1] == "reach, grasp, transport"
    assert select_gate(bind, "release")[1] == "release"
    assert select_gate(bind, "close") == (None, None)  # no rule for the stage: gate open


def test_each_tracked_stage_has_its_gate_and_off_stages_are_off():
    plan = plan_of(spec_of("soda_can_disposal"), _soda("fallen_can_on_table"), variant="M4")
    assert plan.stages == ("reach", "grasp", "transport", "release")
    gates = {t.component: t.stage_gates for t in plan.terms}
    assert [g.off for g in gates["dist"]] == [False, False, True, True]
    assert [g.off for g in gates["grasp"]] == [False, False, False, True]
    assert [g.rule for g in gates["place"]] == ["reach, grasp, transport"] * 3 + ["release"]
    assert plan.pays == (0.0, 0.0, 0.0, 1.0) and plan.completions[-1] is not None


# ---- one negative test per code ---------------------------------------------------------------


def test_invalid_json():
    assert codes(veg(), b"{not json") == {"invalid_json"}
    assert codes(veg(), b"\xff\xfe") == {"invalid_json"}
    assert codes(veg(), "[1, 2]") == {"invalid_json"}


def test_too_large():
    assert codes(veg(), b" " * (1024 * 1024 + 1)) == {"too_large"}


def test_schema():
    assert codes(veg(), with_(BROCCOLI, confidence="high")) == {"schema"}
    assert codes(veg(), with_(BROCCOLI, extra=1)) == {"schema"}
    assert codes(veg(), json.dumps(BROCCOLI).replace("0.91", "NaN")) == {"schema"}


def test_unknown_task():
    assert codes(veg(), with_(BROCCOLI, task="make_coffee")) == {"unknown_task"}


def test_unknown_failure():
    assert codes(veg(), with_(BROCCOLI, failure="robot_on_fire")) == {"unknown_failure"}


def test_unknown_stage_outside_vocabulary_and_not_allowed_for_the_failure():
    assert codes(veg(), with_(BROCCOLI, stage="dance")) == {"unknown_stage"}
    result = check(veg(), with_(BROCCOLI, stage="close"))
    assert result.rejection.codes == ("unknown_stage",)
    assert "allowed for failure" in result.rejection.reasons[0].message


def test_low_confidence():
    assert codes(veg(), with_(BROCCOLI, confidence=0.1)) == {"low_confidence"}


def test_mask_length():
    assert codes(veg(), with_(BROCCOLI, reward_mask=[0, 1, 1])) == {"mask_length"}


def test_mask_not_binary_reports_each_index():
    result = check(veg(), with_(BROCCOLI, reward_mask=[0, 2, 0.5, 1]))
    assert [r.field for r in result.rejection.reasons] == ["$.reward_mask[1]", "$.reward_mask[2]"]
    assert set(result.rejection.codes) == {"mask_not_binary"}


def test_unresolved_entity():
    result = check(veg(), with_(BROCCOLI, entities=BROCCOLI["entities"] + ["unicorn"]))
    assert result.rejection.codes == ("unresolved_entity",)
    assert result.rejection.reasons[0].field == "$.entities[4]"


def test_ambiguous_entity(tmp_path):
    src = tmp_path / "amb.reco"
    src.write_text(
        'import "stdlib.reco"\n'
        "task pick {\n  instruction \"pick a cup\"\n  components grasp\n  min_confidence 0.5\n"
        "  entity hand: gripper\n  class cup[2]: object { aliases \"cup\" }\n"
        "  stage grasp\n"
        "  failure dropped {\n    stages grasp\n    role g: gripper\n    role o: object from cup\n"
        "    mask grasp = 1\n    bind grasp(g, o)\n  }\n}\n"
    )
    spec = load_spec(src)
    desc = {"failure": "dropped", "stage": "grasp", "entities": ["hand", "cup"],
            "confidence": 0.9, "reward_mask": [1]}
    assert codes(spec, desc) == {"ambiguous_entity"}
    assert check(spec, with_(desc, entities=["hand", "cup_2"])).accepted


def test_missing_role():
    assert codes(veg(), with_(BROCCOLI, entities=["broccoli", "red dish"])) == {"missing_role"}


def test_missing_role_for_a_component_the_failure_does_not_bind():
    result = check(veg(), with_(BROCCOLI, reward_mask=[0, 1, 1, 1]))
    assert result.rejection.codes == ("missing_role",)
    assert result.rejection.reasons[0].field == "$.reward_mask[3]"


def test_empty_reward():
    assert codes(veg(), with_(BROCCOLI, reward_mask=[0, 0, 0, 0])) == {"empty_reward"}


def test_every_reason_is_collected_at_once():
    bad = with_(BROCCOLI, failure="nope", stage="dance", confidence=0.1, entities=["zzz"])
    assert codes(veg(), bad) == {"unknown_failure", "unknown_stage", "low_confidence",
                                  "unresolved_entity"}


def test_compile_descriptor_raises_our_error_with_the_rejection():
    with pytest.raises(DescriptorError) as info:
        compile_descriptor(veg(), with_(BROCCOLI, confidence=0.0))
    assert info.value.rejection.codes == ("low_confidence",)


def test_the_codes_tested_here_are_all_the_codes():
    tested = {name.removeprefix("test_") for name in globals() if name.startswith("test_")}
    for code in REJECTION_CODES:
        assert any(t.startswith(code) for t in tested), code


# ---- properties -----------------------------------------------------------------------------

FIELDS = ["task", "failure", "stage", "confidence", "mask_length", "mask_value", "entity"]


@settings(max_examples=60, deadline=None)
@given(st.sets(st.sampled_from(FIELDS)))
def test_every_rule_rejects_exactly_when_violated(broken):
    d = dict(CAN)
    expected = set()
    if "task" in broken:
        d["task"], expected = "no_such_task", {"unknown_task"}
    else:
        if "failure" in broken:
            d["failure"] = "no_such_failure"
            expected.add("unknown_failure")
        if "stage" in broken:
            d["stage"] = "no_such_stage"
            expected.add("unknown_stage")
        if "confidence" in broken:
            d["confidence"] = 0.25
            expected.add("low_confidence")
        if "mask_length" in broken:
            d["reward_mask"] = [1, 1, 1]
            expected.add("mask_length")
        if "mask_value" in broken:
            d["reward_mask"] = list(d["reward_mask"][:-1]) + [3]
            expected.add("mask_not_binary")
        if "entity" in broken:
            d["entities"] = d["entities"] + ["flying saucer"]
            expected.add("unresolved_entity")
    assert codes(spec_of("soda_can_disposal"), d) == expected


@settings(max_examples=40, deadline=None)
@given(st.permutations(["gripper", "soda can", "trash can", "table", "ground", "can_2"]))
def test_permuting_the_pool_never_changes_bindings(pool):
    spec = spec_of("soda_can_disposal")
    ref = plan_of(spec, with_(CAN, entities=["gripper", "soda can", "trash can"]))
    plan = plan_of(spec, with_(CAN, entities=list(pool)))
    assert {n: (r.value, r.candidates) for n, r in plan.roles.items()} == {
        n: (r.value, r.candidates) for n, r in ref.roles.items()
    }
    assert [(t.component, t.args) for t in plan.terms] == [(t.component, t.args) for t in ref.terms]


@settings(max_examples=50, deadline=None)
@given(st.binary(max_size=300))
def test_random_bytes_only_ever_give_input_codes(data):
    result = check(veg(), data)
    assert not result.accepted
    assert set(result.rejection.codes) <= {"invalid_json", "schema", "too_large"}


@settings(max_examples=50, deadline=None)
@given(st.text(max_size=40))
def test_random_labels_never_raise(label):
    for key in ("failure", "stage"):
        result = check(veg(), with_(BROCCOLI, **{key: label}))
        assert result.accepted or result.rejection.reasons
    result = check(veg(), with_(BROCCOLI, entities=[label]))
    assert result.accepted or result.rejection.reasons


def test_label_normalization_rule():
    assert normalize_label("Red-Dish") == normalize_label("red dish") == "red_dish"


def test_fingerprint_is_identical_across_processes():
    code = (
        "from recospec.lang.loader import load_spec; from recospec.compiler import check;"
        f"import json; d = json.loads({json.dumps(json.dumps(BROCCOLI))});"
        f"print(check(load_spec({str(ROOT / 'specs' / 'sorting_vegetables.reco')!r}), d).plan.fingerprint)"
    )
    runs = {
        subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                       env={"PYTHONHASHSEED": str(seed), "PATH": ""}).stdout.strip()
        for seed in (1, 2)
    }
    assert runs == {plan_of(veg(), BROCCOLI).fingerprint}


def test_a_schema_error_does_not_hide_the_other_reasons():
    bad = with_(BROCCOLI, confidence="high", failure="nope", reward_mask=[0, 1])
    assert codes(veg(), bad) == {"schema", "unknown_failure", "mask_length"}
    # and never accepted, even when nothing else is wrong
    assert codes(veg(), with_(BROCCOLI, confidence="high")) == {"schema"}


def test_fingerprint_of_a_very_deep_spec(tmp_path):
    src = tmp_path / "deep.reco"
    src.write_text('import "stdlib.reco"\ngate deep(o: object) = ' + " + ".join(["1"] * 3000) + " > 0\n")
    from recospec.compiler.fingerprint import spec_fingerprint

    assert len(spec_fingerprint(load_spec(src))) == 64


def test_a_huge_class_is_refused_before_it_is_expanded(tmp_path):
    from recospec.lang.loader import load

    src = tmp_path / "big.reco"
    src.write_text('kind object\ntask t { instruction "x" class c[1000000000000]: object }\n')
    result = load(src)
    assert "out-of-range" in {d.code for d in result.diagnostics}


SODA_FAILURES = {"fallen_can_on_table": [1, 1, 1, 0], "dropped_can_on_ground": [1, 1, 1, 0],
                 "can_held_not_released": [0, 0, 1, 0]}


def _soda(failure: str) -> dict:
    return {"task": "soda_can_disposal", "failure": failure, "stage": "transport",
            "entities": ["gripper", "soda can", "trash can"], "confidence": 0.9,
            "reward_mask": SODA_FAILURES[failure]}


def test_m2_is_the_same_task_level_reward_for_every_failure():
    spec = spec_of("soda_can_disposal")
    seen = {
        tuple((t.name, t.args, t.from_roles, t.stage_gates)
              for t in plan_of(spec, _soda(f), variant="M2").terms)
        for f in SODA_FAILURES
    }
    assert len(seen) == 1
    (terms,) = seen
    assert len(terms) == 9 and not any(from_roles or gate for _, _, from_roles, gate in terms)


@pytest.mark.parametrize("failure", sorted(SODA_FAILURES))
def test_m2_and_m3_are_different_rewards(failure):
    spec = spec_of("soda_can_disposal")
    m2, m3 = (plan_of(spec, _soda(failure), variant=v) for v in ("M2", "M3"))
    assert [t.name for t in m2.terms] != [t.name for t in m3.terms]
    assert all(t.from_roles for t in m3.terms)


def test_m2_falls_back_to_the_failure_binding_and_says_so():
    text = (ROOT / "specs/soda_can_disposal.reco").read_text().replace(
        "  bind grasp(gripper, can)\n", "")
    spec = load_spec(ROOT / "specs/soda_can_disposal.reco", text=text)
    plan = plan_of(spec, _soda("fallen_can_on_table"), variant="M2")
    assert [t.name for t in plan.terms if t.component == "grasp"] == ["grasp"]
    assert any("no task-level bind for 'grasp'" in n for n in plan.notes)
