"""A deep copy of a compiled reward is the same reward, with its own trigger measurements."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np

from recospec.lang.specindex import spec_for
from recospec.reward.settle import compile_descriptor

ROOT = Path(__file__).resolve().parents[2]


def can_state(rng) -> dict:
    pos = {e: rng.uniform(-1, 1, 3) for e in ("gripper", "can_1", "can_2", "can_3", "trash_can", "table")}
    for e in ("can_1", "can_2", "can_3"):
        pos[e][2] = 0.43
    return {"pos": pos, "grasp": {"gripper": {c: float(rng.uniform()) for c in ("can_1", "can_2", "can_3")}}}


def test_a_copy_measures_its_own_trigger_and_leaves_the_original_alone():
    desc = json.loads((ROOT / "examples" / "descriptors" / "soda_can_disposal"
                       / "accepted_fallen_can_on_table.json").read_text())
    spec = spec_for("soda_can_disposal")
    rng = np.random.default_rng(0)
    t1, t2, s1, s2 = (can_state(rng) for _ in range(4))
    original = compile_descriptor(spec, desc)
    twin = copy.deepcopy(original)  # before any reset (as env.spec.make() copies a reward)
    original.reset(t1)
    twin.reset(t2)
    fresh = compile_descriptor(spec, desc)
    fresh.reset(t2)
    assert twin(s1, None, s2).total == fresh(s1, None, s2).total
    alone = compile_descriptor(spec, desc)
    alone.reset(t1)
    assert original(s1, None, s2).total == alone(s1, None, s2).total
    later = copy.deepcopy(original)  # a copy of a reset reward is not yet reset either
    later.reset(t1)
    again = compile_descriptor(spec, desc)
    again.reset(t1)
    assert later(s1, None, s2).total == again(s1, None, s2).total
