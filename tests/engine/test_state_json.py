"""States written as docs/state.md's JSON: plain, finite, checked, and read back to the same reward."""

from __future__ import annotations

import json

import numpy as np
import pytest
from states import ROOT, spec_of

import recospec
from recospec.cli.commands._common import load_state_file
from recospec.engine.state_json import save_state, state_to_json
from recospec.errors import RecoError, StateError, UsageError
from recospec.reward.settle import compile_descriptor

TRACE = ROOT / "examples" / "traces"


def adapter_like(state: dict) -> dict:
    """A state as an adapter returns it: numpy arrays and scalars, numpy booleans, touched."""
    return {
        "pos": {e: np.asarray(v, dtype=np.float64) for e, v in state["pos"].items()},
        "grasp": {g: {o: np.float32(q) for o, q in row.items()} for g, row in state["grasp"].items()},
        "contact": {"gripper": {"can_1": np.bool_(False), "table": True}},
        "angle": {},
        "touched": {"can_1": np.bool_(False)},
    }


def recorded(n: int = 2) -> list[dict]:
    lines = (TRACE / "fallen_can_recovery.jsonl").read_text().splitlines()[:n]
    return [{k: v for k, v in json.loads(line).items() if k != "action"} for line in lines]


def test_numpy_values_become_plain_json_and_empty_or_touched_channels_are_left_out():
    out = state_to_json(adapter_like(recorded(1)[0]))
    assert set(out) == {"pos", "grasp", "contact"}
    assert out["pos"]["gripper"] == [1.0, 0.6, 0.7] and type(out["pos"]["gripper"][0]) is float
    assert out["contact"] == {"gripper": {"can_1": False, "table": True}}
    assert type(out["grasp"]["gripper"]["can_1"]) is float
    json.dumps(out, allow_nan=False)


@pytest.mark.parametrize("state, fragment", [
    ({"pos": {"a": [0.0, float("nan"), 0.0]}}, "pos.a: expected a finite number, found nan"),
    ({"angle": {"lid": np.float64("inf")}}, "angle.lid: expected a finite number"),
    ({"pos": {"a": np.zeros((4, 3))}}, "batched state"),
    ({"grasp": {"g": {"o": np.ones(4)}}}, "batched state"),
    ({"grasp": {"g": {"o": True}}}, "grasp.g.o: expected a number"),
    ({"contact": {"g": {"o": 0.5}}}, "expected true or false"),
    ({"pos": {"a": [0, 1]}}, "expected [x, y, z]"),
    ({"velocity": {}}, "expected channels among"),
    ({"pos": {3: [0, 0, 0]}}, "entity names as strings"),
    ([1, 2], "expected a state mapping"),
])
def test_what_is_not_a_finite_single_state_is_a_state_error(state, fragment, tmp_path):
    with pytest.raises(StateError, match=fragment.replace("[", r"\[").replace("]", r"\]")):
        state_to_json(state)
    with pytest.raises(StateError):
        save_state(state, tmp_path / "bad.json")
    assert not (tmp_path / "bad.json").exists()  # nothing half-written


def test_an_unwritable_path_is_our_error(tmp_path):
    with pytest.raises(UsageError, match="cannot write"):
        save_state({"pos": {"a": [0, 0, 0]}}, tmp_path / "no_such_dir" / "s.json")


def test_saved_then_read_back_with_the_state_reader_gives_the_same_reward(tmp_path):
    """The round trip: adapter-like trigger state -> file -> recospec's trigger reader."""
    first, second = recorded(2)
    trigger = adapter_like(first)
    path = save_state(trigger, tmp_path / "trigger.json")
    back = load_state_file(str(path))
    assert back == state_to_json(trigger)
    descriptor = json.loads((TRACE / "fallen_can_descriptor.json").read_text())
    spec = spec_of("soda_can_disposal")
    action = [0.2, 0.0, -0.27, 1.0]
    rewards = []
    for start in (trigger, back):
        reward = compile_descriptor(spec, descriptor, trigger_state=start)
        rewards.append(reward(start, action, second))
    assert rewards[0].total == rewards[1].total  # bit for bit, not approximately
    assert {k: t.contribution for k, t in rewards[0].terms.items()} == \
        {k: t.contribution for k, t in rewards[1].terms.items()}


def test_the_helpers_are_public_and_import_recospec_stays_light():
    assert recospec.save_state is save_state and recospec.state_to_json is state_to_json
    assert issubclass(recospec.BindWarning, recospec.RecoWarning)
    assert issubclass(StateError, RecoError)
