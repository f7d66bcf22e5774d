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
