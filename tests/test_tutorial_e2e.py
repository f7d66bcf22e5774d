"""docs/tutorial.md, Part 2, end to end on a tiny budget: a failure written only in a spec
(examples/tutorial/fetch/soda_beside_bin.reco) is linted, demoed, ranked, trained and
evaluated through the command line, with no Python edit.

What is asserted is what a user sees: exit codes, the files each command writes, a frame strip
that is not blank, an M4 reward that ranks the recovery first, a library entry with the steps
it was asked for, and an evaluation table with the trials it was asked for. Budget: 256 training
steps and 2 evaluation trials (about a minute on two cores).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")
pytest.importorskip("stable_baselines3")

from recospec.cli import main

ROOT = Path(__file__).resolve().parent
SPEC = str(ROOT.parent / "examples" / "tutorial" / "fetch" / "soda_beside_bin.reco")
TASK, FAILURE = "soda_can_disposal", "can_lying_beside_bin"
COMMON = ["--task", TASK, "--failure", FAILURE, "--spec", SPEC]


def test_a_new_failure_from_spec_to_evaluation(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["lint", SPEC]) == 0

    # step 12: the demo picture
    assert main(["demo", *COMMON, "--steps", "100", "--frames", "4", "--out", "demo"]) == 0
    out = capsys.readouterr()
    assert f"task {TASK} from {SPEC}" in out.err and "shadowing the shipped spec" in out.err
    from PIL import Image

    frames = np.asarray(Image.open("demo/frames.png").convert("RGB"), dtype=float)
    assert frames.shape[0] >= 200 and frames.std() > 10  # a rendered scene, not a blank sheet
    trace = json.loads(Path("demo/trace.json").read_text())
    assert trace["failure_reset"] == FAILURE and trace["check"]["accepted"]
    assert trace["bindings"][0]["target"] == "trash_can"
    rows = list(csv.DictReader(Path("demo/rewards.csv").read_text().splitlines()))
    assert len(rows) == 100 and float(rows[-1]["qscore"]) > float(rows[0]["qscore"]) - 1e-9

    # step 13: the reward ranks the recovery first (exit 0 means M4 ranks)
    assert main(["rank", "--record", *COMMON, "--out", "traces", "--seeds", "1",
                 "--horizon", "100", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["variants"]["M4"]["ranks"] and report["variants"]["M4"]["margin"] > 0
    assert len(list(Path("traces").glob(f"{FAILURE}_*_recovery.npz"))) == 1

    # step 14: a short training run and its evaluation
    assert main(["train", *COMMON, "--variant", "M4", "--seed", "0", "--steps", "256",
                 "--episode-steps", "64", "--library", "lib", "--no-tensorboard",
                 "--set", "n_steps=64", "--set", "batch_size=64"]) == 0
    entry = Path("lib") / TASK / FAILURE / "M4" / "seed-0"
    meta = json.loads((entry / "meta.json").read_text())
    assert meta["steps"] >= 256
    assert main(["evaluate", *COMMON, "--method", "M4", "--seed", "0", "--trials", "2",
                 "--horizon", "40", "--library", "lib", "--out", "eval", "--workers", "1",
                 "--detector", "declared"]) == 0
    trials = list(csv.DictReader(Path(f"eval/{TASK}_trials.csv").read_text().splitlines()))
    assert len(trials) == 2 and {t["failure"] for t in trials} == {FAILURE}
    assert all(Path(f"eval/{TASK}{ext}").is_file() for ext in (".csv", ".md", ".png"))
