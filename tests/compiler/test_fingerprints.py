"""Fingerprints are stable: the policy library refuses entries whose fingerprints changed.

An accidental change of the hashing (not of a spec) would orphan every trained policy, so the
shipped specs' fingerprints are golden. Regenerate with RECOSPEC_UPDATE_GOLDEN=1 only when a
spec really changed, and say so in the commit: trained library entries for it go stale.
"""

from __future__ import annotations

import json
import os

from states import ROOT, plan_of, spec_of

from recospec.compiler.fingerprint import spec_fingerprint

GOLDEN = ROOT / "tests/golden/fingerprints.json"
DESCRIPTORS = {
    "soda_can_disposal": {"task": "soda_can_disposal", "failure": "can_held_not_released",
                          "stage": "transport", "entities": ["gripper", "can", "trash can"],
                          "confidence": 1.0, "reward_mask": [0, 0, 1, 0]},
    "sorting_vegetables": {"task": "sorting_vegetables", "failure": "wrong_broccoli_receptacle",
                           "stage": "grasp", "entities": ["gripper", "broccoli", "red dish"],
                           "confidence": 0.9, "reward_mask": [0, 1, 1, 0]},
    "toolbox_organization": {"task": "toolbox_organization", "failure": "unclosed_lid",
                             "stage": "close", "entities": ["gripper", "lid"],
                             "confidence": 0.9, "reward_mask": [1, 0, 0, 1]},
}


def current() -> dict:
    out = {}
    for task, desc in DESCRIPTORS.items():
        spec = spec_of(task)
        out[task] = {"spec": spec_fingerprint(spec),
                     **{v: plan_of(spec, desc, variant=v).fingerprint
                        for v in ("M2", "M3", "M4", "potential")}}
    return out


def test_fingerprints_match_the_golden_record():
    now = current()
    if os.environ.get("RECOSPEC_UPDATE_GOLDEN"):
        GOLDEN.write_text(json.dumps(now, indent=2, sort_keys=True) + "\n")
    assert json.loads(GOLDEN.read_text()) == now


def test_spliced_plan_fingerprint_equals_the_whole_dump():
    """The plan fingerprint splices each expression's JSON in: the same hash as dumping the
    payload at once, also when a name holds the placeholder's mark (then it dumps at once)."""
    import dataclasses
    import hashlib

    from recospec.compiler.fingerprint import _MARK, _payload, plan_fingerprint
    from recospec.lang import ir

    def whole(spec, plan) -> str:
        text = json.dumps(_payload(spec, plan, ir.strip_spans), sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:32]

    for task, desc in DESCRIPTORS.items():
        spec = spec_of(task)
        for v in ("M2", "M4", "potential"):
            plan = plan_of(spec, desc, variant=v)
            assert plan_fingerprint(spec, plan) == whole(spec, plan) == plan.fingerprint
            odd = dataclasses.replace(plan, pool=(*plan.pool, f"{_MARK}0"), task=f"{_MARK}1")
            assert plan_fingerprint(spec, odd) == whole(spec, odd)
