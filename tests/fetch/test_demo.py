"""``recospec demo``: a failure detected, compiled and recovered, written as frames, trace, CSV."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import pytest

pytest.importorskip("mujoco")
pytest.importorskip("gymnasium_robotics")
Image = pytest.importorskip("PIL.Image")

from recospec.cli import main


def test_demo_writes_a_frame_strip_the_trace_and_the_rewards(tmp_path, capsys):
    code = main(["demo", "--task", "soda_can_disposal", "--failure", "can_held_not_released",
                 "--steps", "30", "--frames", "3", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert code == 0, out
    # The closed-loop recovery lets go within about 25 steps, then hands back to the base.
    assert str(tmp_path / "frames.png") in out and "Q-score 0.3 -> 0.6" in out
    with Image.open(tmp_path / "frames.png") as strip:
        assert strip.size == (3 * 320, 240)
        grey = strip.convert("L")
        assert len(grey.getcolors(maxcolors=256) or range(257)) > 10  # a scene, not a blank
    trace = json.loads((tmp_path / "trace.json").read_text())
    assert trace["check"]["accepted"] and trace["bindings"][0]["target"] == "trash_can"
    text = (tmp_path / "trace.txt").read_text()
    assert "can_held_not_released" in text and "R = " in text and "at trigger" in text
    with open(tmp_path / "rewards.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 30 and set(rows[0]) >= {"step", "reward", "place", "qscore"}
    assert float(rows[-1]["qscore"]) == pytest.approx(0.6)


def test_demo_can_run_the_base_policy_alone(tmp_path, capsys):
    code = main(["demo", "--task", "toolbox_organization", "--failure", "unclosed_lid",
                 "--policy", "base", "--steps", "5", "--frames", "2", "--out", str(tmp_path)])
    assert code == 0
    assert "base: 5 steps" in capsys.readouterr().out
    assert (tmp_path / "frames.png").stat().st_size > 0


def test_an_unknown_failure_is_a_usage_error(tmp_path, capsys):
    code = main(["demo", "--failure", "spilled_soda", "--out", str(tmp_path)])
    assert code == 2
    assert "can_held_not_released" in capsys.readouterr().err  # the valid names are listed


def test_the_command_module_imports_no_simulator():
    probe = "import sys, recospec.cli.commands.demo; print(sorted({'mujoco', 'gymnasium'} & set(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_save_trigger_writes_a_trigger_file_that_check_and_explain_read(tmp_path, capsys):
    """The round trip from the simulator: demo saves the trigger state, the state reader reads
    it back, and the reward settled on the file equals the one settled on the live state."""
    from recospec.cli.commands._common import load_state_file
    from recospec.fetch.spec import task_spec
    from recospec.reward.settle import compile_descriptor

    trigger = tmp_path / "trigger.json"
    code = main(["demo", "--task", "soda_can_disposal", "--failure", "can_held_not_released",
                 "--steps", "2", "--frames", "1", "--out", str(tmp_path / "demo"),
                 "--save-trigger", str(trigger)])
    out = capsys.readouterr().out
    assert code == 0 and str(trigger) in out
    back = load_state_file(str(trigger))
    live = json.loads((tmp_path / "demo" / "trace.json").read_text())
    assert back["pos"] == live["trigger_state"]["pos"]  # every float bit for bit
    descriptor = tmp_path / "descriptor.json"
    descriptor.write_text(json.dumps(live["descriptor"]))
    assert main(["check", "--trigger", str(trigger), str(descriptor)]) == 0
    assert main(["explain", "--trigger", str(trigger), str(descriptor)]) == 0
    assert "at trigger" in capsys.readouterr().out
    spec = task_spec("soda_can_disposal")
    rewards = [compile_descriptor(spec, live["descriptor"], trigger_state=s)
               for s in (back, live["trigger_state"])]
    assert rewards[0].bindings == rewards[1].bindings
    moved = {**back, "pos": {e: [x + 0.01, y, z - 0.02] for e, (x, y, z) in back["pos"].items()
                             if e != "trash_can"} | {"trash_can": back["pos"]["trash_can"]}}
    outs = [r(back, [0.0, 0.0, 0.0, 0.0], moved) for r in rewards]
    assert outs[0].total == outs[1].total != 0.0
