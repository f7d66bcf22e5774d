"""``recospec rank`` on the command line: exit 0 ranks, 1 does not, 2 bad usage; JSON output."""

from __future__ import annotations

import json

import numpy as np
import pytest

from recospec.cli import main

BIN = (1.22, 1.34, 0.0)


def state(gripper, can, held=0.0):
    pos = {"gripper": list(gripper), "trash_can": list(BIN), "can_1": list(can),
           "can_2": [1.3, 0.8, 0.46], "can_3": [1.4, 0.7, 0.46]}
    return {"pos": pos, "grasp": {"gripper": {"can_1": held, "can_2": 0.0, "can_3": 0.0}}}


START = state((1.2, 0.6, 0.55), (1.2, 0.6, 0.433))
HELD = state((1.2, 0.6, 0.45), (1.2, 0.6, 0.433), held=1.0)
OVER = state((1.22, 1.34, 0.45), (1.22, 1.34, 0.435), held=1.0)
PLACED = state((1.22, 1.34, 0.45), (1.22, 1.34, 0.07))


def write(path, states, recovering, behaviour):
    lines = [json.dumps({"meta": {"recovering": recovering, "behaviour": behaviour}})]
    lines += [json.dumps(s) for s in states]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture
def traces(tmp_path):
    d = tmp_path / "traces"
    d.mkdir()
    write(d / "recovery.jsonl", [START, HELD, OVER, PLACED], True, "recovery")
    write(d / "hold.jsonl", [START, HELD, HELD, HELD], False, "grasp_hold")
    return d


def test_m4_ranks_exit_0_and_m3_required_exits_1(traces, capsys):
    args = ["rank", str(traces), "--task", "soda_can_disposal", "--failure", "fallen_can_on_table"]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "M4: ranks the recovery first" in out and "grasp_hold" in out
    assert main([*args, "--require", "M3", "M4"]) == 1


def test_json_report(traces, capsys):
    assert main(["rank", str(traces), "--task", "soda_can_disposal", "--failure",
                 "fallen_can_on_table", "--json", "--variant", "M3", "M4"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert set(report["variants"]) == {"M3", "M4"} and report["penalties"] is True
    assert [t["recovering"] for t in report["trajectories"]] == [False, True]  # name order


def test_npz_traces_with_meta(tmp_path, capsys):
    arrays = {f"pos/{k}": np.array([s["pos"][k] for s in (START, HELD, OVER, PLACED)])
              for k in START["pos"]}
    for k in START["grasp"]["gripper"]:
        arrays[f"grasp/gripper/{k}"] = np.array([s["grasp"]["gripper"][k]
                                                 for s in (START, HELD, OVER, PLACED)])
    arrays["meta"] = np.array(json.dumps({"recovering": True, "behaviour": "recovery"}))
    np.savez_compressed(tmp_path / "r.npz", **arrays)
    write(tmp_path / "h.jsonl", [START, HELD, HELD, HELD], False, "grasp_hold")
    assert main(["rank", str(tmp_path / "r.npz"), str(tmp_path / "h.jsonl"), "--task",
                 "soda_can_disposal", "--failure", "fallen_can_on_table"]) == 0


@pytest.mark.parametrize("extra", [
    [],                                                     # no descriptor, no task
    ["--task", "soda_can_disposal"],                        # no failure
    ["--task", "soda_can_disposal", "--failure", "nope"],   # unknown failure
    ["--task", "soda_can_disposal", "--failure", "fallen_can_on_table", "--gamma", "nan"],
    ["--task", "soda_can_disposal", "--failure", "fallen_can_on_table", "--require", "M2",
     "--variant", "M4"],
])
def test_bad_usage_exits_2(traces, extra, capsys):
    assert main(["rank", str(traces), *extra]) == 2
    assert "recospec: error:" in capsys.readouterr().err


def test_a_trace_without_a_label_is_bad_usage(tmp_path, capsys):
    (tmp_path / "t.jsonl").write_text("\n".join(json.dumps(s) for s in (START, HELD)) + "\n")
    assert main(["rank", str(tmp_path / "t.jsonl"), "--task", "soda_can_disposal",
                 "--failure", "fallen_can_on_table"]) == 2
    assert "meta" in capsys.readouterr().err


def test_no_traces_is_bad_usage(tmp_path, capsys):
    assert main(["rank", str(tmp_path), "--task", "soda_can_disposal",
                 "--failure", "fallen_can_on_table"]) == 2
