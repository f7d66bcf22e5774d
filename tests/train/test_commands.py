"""recospec train / library / evaluate on the command line (tiny budgets)."""

import json
import sys

import pytest

from recospec.cli import main

HERE = str(__import__("pathlib").Path(__file__).parent)


@pytest.fixture(autouse=True)
def _helpers_importable(monkeypatch):
    monkeypatch.syspath_prepend(HERE)


def test_train_library_evaluate(tmp_path, capsys):
    lib, out = tmp_path / "lib", tmp_path / "out"
    args = ["train", "--task", "soda_can_disposal", "--failure", "can_held_not_released",
            "--variant", "M3", "--steps", "64", "--episode-steps", "16", "--library", str(lib),
            "--base", "train_helpers:make_hover", "--no-tensorboard", "--checkpoint-every", "32",
            "--set", "n_envs=1", "--set", "n_steps=32", "--set", "batch_size=32",
            "--set", "n_epochs=1"]
    assert main(args) == 0
    assert "trained soda_can_disposal/can_held_not_released/M3/seed 0" in capsys.readouterr().out

    assert main(["library", "ls", "--library", str(lib), "--json"]) == 0
    listing = json.loads(capsys.readouterr().out)
    assert [e["variant"] for e in listing["entries"]] == ["M3"]
    assert main(["library", "show", "soda_can_disposal", "can_held_not_released", "M3", "0",
                 "--library", str(lib)]) == 0
    assert json.loads(capsys.readouterr().out)["learner"] == "ppo"
    assert main(["library", "show", "soda_can_disposal", "can_held_not_released", "M4", "0",
                 "--library", str(lib)]) == 1

    assert main(["evaluate", "--task", "soda_can_disposal", "--failure", "can_held_not_released",
                 "--method", "M1", "M3", "--trials", "2", "--horizon", "5", "--workers", "1",
                 "--library", str(lib), "--out", str(out), "--base", "train_helpers:make_hover",
                 "--detector", "train_helpers:make_oracle"]) == 0
    for name in ("soda_can_disposal.csv", "soda_can_disposal.md", "soda_can_disposal.png",
                 "soda_can_disposal_trials.csv"):
        assert (out / name).is_file()
    evaluation = json.loads((lib / "soda_can_disposal/can_held_not_released/M3/seed-0/meta.json")
                            .read_text())["evaluation"]
    assert evaluation["soda_can_disposal"]["trials"] == 2


def test_evaluate_refuses_missing_entries_before_any_trial(tmp_path, capsys):
    code = main(["evaluate", "--task", "soda_can_disposal", "--failure", "fallen_can_on_table",
                 "--method", "M4", "--library", str(tmp_path), "--out", str(tmp_path / "o")])
    assert code == 2
    assert "expected library entries" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_bad_train_arguments_are_usage_errors(tmp_path, capsys):
    code = main(["train", "--task", "soda_can_disposal", "--failure", "fallen_can_on_table",
                 "--steps", "0", "--library", str(tmp_path)])
    assert code == 2 and "--steps > 0" in capsys.readouterr().err
    code = main(["train", "--task", "soda_can_disposal", "--failure", "fallen_can_on_table",
                 "--steps", "8", "--library", str(tmp_path), "--set", "n_stepz=3"])
    assert code == 2 and "expected overrides among" in capsys.readouterr().err


def test_train_imports_nothing_heavy_at_cli_build():
    import subprocess

    code = ("import sys; from recospec.cli import build_parser; build_parser(); "
            "print([m for m in ('torch', 'stable_baselines3', 'gymnasium', 'mujoco') "
            "if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_evaluate_names_unknown_failures_before_anything_runs(tmp_path, capsys):
    code = main(["evaluate", "--task", "soda_can_disposal", "--failure", "nope", "--method", "M4",
                 "--library", str(tmp_path), "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and "expected failures of task soda_can_disposal" in err and "'nope'" in err
    assert not any(tmp_path.iterdir())


def test_library_ls_shows_an_unreadable_entry(tmp_path, capsys):
    folder = tmp_path / "soda_can_disposal" / "fallen_can_on_table" / "M4" / "seed-0"
    folder.mkdir(parents=True)
    (folder / "meta.json").write_text("{not json")
    assert main(["library", "ls", "--library", str(tmp_path), "--json"]) == 0
    listing = json.loads(capsys.readouterr().out)
    assert listing["entries"] == [] and len(listing["unreadable"]) == 1
    assert "expected a readable meta.json" in listing["unreadable"][0]["error"]


@pytest.mark.parametrize("extra, words", [
    (["--seed", "0", "0"], "--seed values given once each"),
    (["--method", "M1", "M1"], "--method values given once each"),
    (["--detector", "no_such_module_xyz:make"], "expected an importable callable"),
])
def test_evaluate_refuses_repeats_and_bad_detectors_before_anything_runs(tmp_path, capsys,
                                                                          extra, words):
    argv = ["evaluate", "--task", "soda_can_disposal", "--failure", "fallen_can_on_table",
            "--library", str(tmp_path), "--out", str(tmp_path)]
    if "--method" not in extra:
        argv += ["--method", "M1"]
    code = main(argv + extra)
    assert code == 2 and words in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


def test_the_plot_title_names_the_detector_that_ran():
    from argparse import Namespace

    from recospec.cli.commands.evaluate import plot_title
    from recospec.train import evaluation

    args = Namespace(task="soda_can_disposal", trials=100, confusion="on")
    assert plot_title(args, evaluation.DEFAULT_DETECTOR).endswith("detector confusion on")
    declared = plot_title(args, evaluation.DECLARED_DETECTOR)
    assert declared.endswith("perfect detector (declared)") and "confusion" not in declared
    assert plot_title(args, "mypkg.det:make").endswith("detector mypkg.det:make")
