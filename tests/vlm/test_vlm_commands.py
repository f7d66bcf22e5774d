"""``recospec detect`` and ``recospec detector-eval`` end to end, the VLM on a loopback server."""

from __future__ import annotations

import csv
import importlib.util
import json

import numpy as np
import pytest
from vlm_helpers import MODEL, TASK, VALID
from vlm_server import ScriptedServer, closed_port, reply

from recospec.cli import main
from recospec.descriptor.schema import task_output_schema
from recospec.vlm.frames import encode_png

SIM_MISSING = importlib.util.find_spec("recospec.fetch.detector") is None
SIM_FACTORY = not SIM_MISSING and hasattr(
    importlib.import_module("recospec.fetch.detector"), "make_detector")
FAST = ["--retries", "0", "--timeout", "5"]


@pytest.fixture
def frames_dir(tmp_path):
    rng = np.random.default_rng(1)
    for i in range(6):
        frame = rng.integers(0, 256, size=(12, 12, 3), dtype=np.uint8)
        (tmp_path / f"{i:03d}.png").write_bytes(encode_png(frame))
    return tmp_path


def server_for(task, script, frames=5):
    return ScriptedServer(script, model=MODEL, schema=task_output_schema(task), frames=frames)


def test_detect_from_a_folder(frames_dir, task, capsys):
    with server_for(task, [reply(VALID)]) as server:
        rc = main(["detect", str(frames_dir), "--task", TASK, "--base-url", server.base_url,
                   *FAST])
    out = capsys.readouterr().out
    assert server.problems == []
    assert rc == 0
    assert json.loads(out[: out.index("}") + 1]) == VALID
    assert "accepted" in out and "fallen_can_on_table" in out


def test_detect_json_shows_every_try(frames_dir, task, capsys):
    wrong = {**VALID, "stage": "close"}  # a stage the failure does not allow
    with server_for(task, [reply(wrong), reply(VALID)]) as server:
        rc = main(["detect", str(frames_dir), "--task", TASK, "--base-url", server.base_url,
                   "--json", *FAST])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert out["descriptor"] == VALID and out["result"]["accepted"]
    assert [a["status"] for a in out["attempts"]] == ["rejected", "accepted"]
    assert out["attempts"][0]["reasons"][0]["code"] == "unknown_stage"


def test_detect_from_a_live_env(task, capsys):
    pytest.importorskip("mujoco")
    with server_for(task, [reply(VALID)], frames=3) as server:
        rc = main(["detect", "--env", "recospec/SodaCanDisposal-v0", "--failure",
                   "fallen_can_on_table", "--seed", "2", "--frames", "3", "--interval", "2",
                   "--width", "32", "--height", "24", "--base-url", server.base_url, *FAST])
    assert server.problems == []
    assert rc == 0
    user = server.requests[0]["messages"][1]["content"]
    assert "2 s apart" not in user[0]["text"] and "0.08 s apart" in user[0]["text"]
    assert "accepted" in capsys.readouterr().out


def test_detect_without_a_server_reports_no_descriptor(frames_dir, capsys):
    rc = main(["detect", str(frames_dir), "--task", TASK,
               "--base-url", f"http://127.0.0.1:{closed_port()}/v1", *FAST])
    captured = capsys.readouterr()
    assert rc == 1
    assert "no descriptor" in captured.out
    assert "try 1: error" in captured.err and "found none" in captured.err


@pytest.mark.parametrize(("argv", "message"), [
    ([], "neither"),
    (["DIR"], "--task"),
    (["DIR", "--task", TASK, "--env", "soda_can_disposal"], "both"),
    (["--env", "soda_can_disposal"], "--failure"),
    (["DIR", "--task", TASK, "--detector", "no.such.module:f"], "no module"),
    (["DIR", "--task", "no_such_task"], "no_such_task"),
])
def test_detect_usage_errors(frames_dir, argv, message, capsys):
    argv = [str(frames_dir) if a == "DIR" else a for a in argv]
    assert main(["detect", *argv, *FAST]) == 2
    assert message in capsys.readouterr().err


@pytest.mark.skipif(not SIM_MISSING, reason="the simulator-state detector is installed")
def test_sim_detector_missing_is_a_clear_error(capsys):
    assert main(["detect", "--env", "soda_can_disposal", "--failure", "fallen_can_on_table",
                 "--detector", "sim"]) == 2
    assert "simulator-state detector" in capsys.readouterr().err


@pytest.mark.skipif(not SIM_FACTORY, reason="recospec.fetch.detector:make_detector not there")
def test_detect_and_detector_eval_with_the_sim_detector(tmp_path, capsys):
    rc = main(["detect", "--env", "soda_can_disposal", "--failure", "can_held_not_released",
               "--detector", "sim", "--confusion", "off", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["result"]["accepted"]
    assert out["result"]["plan"]["failure"] == "can_held_not_released"
    rc = main(["detector-eval", "--env", "soda_can_disposal", "--detector", "sim",
               "--confusion", "off", "--resets", "1", "--out", str(tmp_path), "-q"])
    assert rc == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["overall"]["aggregate_accuracy"] == 1.0


def test_detector_eval_with_the_vlm(task, tmp_path, capsys):
    pytest.importorskip("mujoco")
    from PIL import Image

    out = tmp_path / "eval"
    with server_for(task, [reply(VALID)], frames=2) as server:
        rc = main(["detector-eval", "--env", "recospec/SodaCanDisposal-v0", "--resets", "2",
                   "--frames", "2", "--interval", "1", "--width", "16", "--height", "16",
                   "--base-url", server.base_url, "--out", str(out), "-q", *FAST])
    assert server.problems == []
    assert rc == 0
    assert len(server.requests) == 6  # 3 failures x 2 resets
    rows = list(csv.DictReader((out / "confusion.csv").open()))
    assert [r["true_failure"] for r in rows] == [f.name for f in task.failures]
    for r in rows:  # the scripted model always answers "fallen can on the table"
        assert float(r["fallen_can_on_table"]) == 1.0 and r["support"] == "2"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["overall"]["detections"] == 6 and summary["overall"]["correct"] == 2
    lines = (out / "detections.jsonl").read_text().splitlines()
    assert len(lines) == 6 and json.loads(lines[0])["descriptor"] == VALID
    with Image.open(out / "confusion.png") as image:
        assert image.format == "PNG"
    assert "aggregate 33.3%" in capsys.readouterr().out


def test_detector_eval_usage_errors(tmp_path, capsys):
    assert main(["detector-eval", "--env", "CartPole-v1", "--out", str(tmp_path)]) == 2
    assert "expected a Fetch env" in capsys.readouterr().err


def test_the_vlm_modules_import_no_simulator_or_trainer():
    import subprocess
    import sys

    code = ("import sys, recospec.vlm, recospec.vlm.detector, recospec.vlm.client, "
            "recospec.vlm.prompt, recospec.vlm.confusion, recospec.vlm.options, "
            "recospec.cli.commands.detect, recospec.cli.commands.detector_eval; "
            "print(sorted(m for m in ('torch', 'mujoco', 'gymnasium', 'stable_baselines3', "
            "'matplotlib', 'PIL') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
