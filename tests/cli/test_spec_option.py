"""``--spec`` on the simulator commands (recospec/cli/commands/_specs.py): every one takes it,
says which file the task came from, warns when a user spec shadows a shipped task, and a
failure with no start state ends in our error (exit 2) that says so and how to declare one."""

from __future__ import annotations

import io
from pathlib import Path

import pytest

from recospec.cli import build_parser, main
from recospec.cli.commands._specs import announce

ROOT = Path(__file__).resolve().parents[2]
TUTORIAL = ROOT / "examples" / "tutorial" / "fetch" / "soda_beside_bin.reco"
SIM_COMMANDS = ("demo", "train", "evaluate", "detect", "baseline", "rank")


@pytest.mark.parametrize("command", SIM_COMMANDS)
def test_every_simulator_command_takes_spec(command):
    parser = build_parser(only=command)
    sub = next(a for a in parser._actions if a.dest == "command").choices[command]
    option = next(a for a in sub._actions if "--spec" in a.option_strings)
    assert option.default == [] and "start blocks" in option.help


def test_a_user_copy_of_a_shipped_task_is_named_and_warned_about():
    out = io.StringIO()
    announce("soda_can_disposal", [str(TUTORIAL)], out)
    lines = out.getvalue().splitlines()
    assert lines[0] == f"recospec: task soda_can_disposal from {TUTORIAL}"
    assert lines[1].startswith(f"recospec: warning: {TUTORIAL} defines task soda_can_disposal, "
                               "shadowing the shipped spec ")
    assert lines[1].endswith("specs/soda_can_disposal.reco (not used)")


def test_a_new_task_name_is_named_without_a_warning(tmp_path):
    spec = tmp_path / "mine.reco"
    spec.write_text(TUTORIAL.read_text(encoding="utf-8").replace(
        "task soda_can_disposal {", "task my_cans {"), encoding="utf-8")
    out = io.StringIO()
    announce("my_cans", [str(spec)], out)
    assert out.getvalue() == f"recospec: task my_cans from {spec}\n"


def test_a_failure_with_no_start_state_is_our_error_with_the_fix(tmp_path, capsys):
    pytest.importorskip("mujoco")
    code = main(["demo", "--task", "soda_can_disposal", "--spec", str(TUTORIAL),
                 "--failure", "can_crushed", "--out", str(tmp_path / "demo")])
    err = capsys.readouterr().err
    assert code == 2
    assert "expected a start state for failure 'can_crushed'" in err
    assert "no start block, no hook and no built-in initializer" in err
    assert "start { entity can  on floor }" in err and "recospec.start_states" in err
    assert not (tmp_path / "demo").exists()  # refused before anything was written


def test_train_refuses_it_too_before_any_folder_is_made(tmp_path, capsys):
    pytest.importorskip("stable_baselines3")
    code = main(["train", "--task", "soda_can_disposal", "--spec", str(TUTORIAL),
                 "--failure", "can_crushed", "--steps", "64", "--library", str(tmp_path / "lib")])
    assert code == 2 and "no start block" in capsys.readouterr().err


def test_the_sim_detector_refuses_a_failure_of_the_spec_alone_and_names_the_fix(capsys):
    """It knows the shipped failures' evidence only: a spec-only failure would never be seen."""
    pytest.importorskip("mujoco")
    code = main(["detect", "--env", "soda_can_disposal", "--spec", str(TUTORIAL),
                 "--failure", "can_lying_beside_bin", "--detector", "sim"])
    err = capsys.readouterr().err
    assert code == 2
    assert "found 'can_lying_beside_bin'" in err and "--detector declared" in err


def test_the_declared_detector_reports_the_spec_only_failure_and_the_compiler_accepts_it(capsys):
    pytest.importorskip("mujoco")
    code = main(["detect", "--env", "soda_can_disposal", "--spec", str(TUTORIAL),
                 "--failure", "can_lying_beside_bin", "--detector", "declared"])
    out = capsys.readouterr().out
    assert code == 0 and "accepted" in out and "can_lying_beside_bin" in out


def test_evaluate_refuses_the_default_detector_for_it_before_any_trial(tmp_path, capsys):
    pytest.importorskip("stable_baselines3")
    code = main(["evaluate", "--task", "soda_can_disposal", "--spec", str(TUTORIAL),
                 "--failure", "can_lying_beside_bin", "--method", "M1", "--trials", "1",
                 "--library", str(tmp_path / "lib"), "--out", str(tmp_path / "eval")])
    assert code == 2 and "--detector declared" in capsys.readouterr().err
    assert not (tmp_path / "eval").exists()
