"""recospec check / explain / eval on the command line: exit codes, inputs, output shapes."""

from __future__ import annotations

import io
import json
import subprocess
import sys

import numpy as np
import pytest
from states import ROOT

from recospec.cli import main
from recospec.reward.trajectory import TrajectoryError, read_trajectory

EXAMPLE = ROOT / "examples/descriptors/sorting_vegetables/accepted_wrong_broccoli_receptacle.json"
TRACE = ROOT / "examples/traces/fallen_can_recovery.jsonl"
TRACE_DESC = ROOT / "examples/traces/fallen_can_descriptor.json"
GOOD = json.loads(EXAMPLE.read_text())


def run(capsys, *argv, stdin: str | None = None, monkeypatch=None):
    if stdin is not None:
        monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(stdin.encode())))
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_check_accepts_and_prints_the_trace(capsys):
    code, out, _ = run(capsys, "check", str(EXAMPLE))
    assert code == 0
    assert "accepted" in out and "middle_red_dish" in out and "R = " in out


def test_check_json_lines_and_exit_one_when_any_is_rejected(tmp_path, capsys):
    bad = dict(GOOD, confidence=0.1)
    f = tmp_path / "many.jsonl"
    f.write_text(json.dumps(GOOD) + "\n" + json.dumps(bad) + "\n")
    code, out, _ = run(capsys, "check", "--json", str(f))
    assert code == 1
    rows = [json.loads(line) for line in out.splitlines()]
    assert [r["accepted"] for r in rows] == [True, False]
    assert rows[1]["reasons"][0]["code"] == "low_confidence"
    assert rows[1]["line"] == 2


def test_check_reads_stdin(capsys, monkeypatch):
    code, out, _ = run(capsys, "check", "-", stdin=json.dumps(GOOD), monkeypatch=monkeypatch)
    assert code == 0 and "accepted" in out


def test_check_usage_errors_exit_two(capsys, tmp_path):
    assert run(capsys, "check")[0] == 2
    assert run(capsys, "check", str(tmp_path / "missing.json"))[0] == 2
    assert run(capsys, "check", "--spec", str(tmp_path / "missing.reco"), str(EXAMPLE))[0] == 2


def test_check_with_a_broken_spec_exits_two_and_shows_the_diagnostic(tmp_path, capsys):
    spec = tmp_path / "broken.reco"
    spec.write_text('task sorting_vegetables { instruction 3 }')
    code, _, err = run(capsys, "check", "--spec", str(spec), str(EXAMPLE))
    assert code == 2
    assert "broken.reco:1:" in err and "expected a string" in err


def test_check_unknown_task_is_a_rejection_not_a_crash(tmp_path, capsys):
    f = tmp_path / "d.json"
    f.write_text(json.dumps(dict(GOOD, task="make_coffee")))
    code, out, _ = run(capsys, "check", "--json", str(f))
    assert code == 1
    assert json.loads(out)["reasons"][0]["code"] == "unknown_task"


def test_check_with_a_trigger_state_reports_the_bindings(tmp_path, capsys):
    trigger = tmp_path / "trigger.json"
    first = json.loads(TRACE.read_text().splitlines()[0])
    first.pop("action")
    trigger.write_text(json.dumps(first))
    code, out, _ = run(capsys, "check", "--json", "--trigger", str(trigger), str(TRACE_DESC))
    assert code == 0
    assert json.loads(out)["bindings"] == [{"gripper": "gripper", "obj": "can_1", "target": "trash_can"}]


def test_explain_prints_filters_gates_and_reads(capsys):
    code, out, _ = run(capsys, "explain", str(TRACE_DESC))
    assert code == 0
    assert "where not inside(obj, trash_can)" in out
    assert "grasp_before_place(obj)" in out
    assert "reads" in out


def test_eval_on_a_recorded_recovery(capsys):
    code, out, _ = run(capsys, "eval", "--json", "-d", str(TRACE_DESC), "-t", str(TRACE))
    assert code == 0
    report = json.loads(out)
    assert len(report["steps"]) == len(TRACE.read_text().splitlines()) - 1
    assert report["totals"]["total"] > 0  # a scripted recovery earns a positive return
    assert report["totals"]["place"] > 0.9


def test_eval_reads_npz_the_same_as_json_lines(tmp_path, capsys):
    traj = read_trajectory(TRACE)
    arrays = {}
    for channel in ("pos", "grasp"):
        for name, value in traj.states[0][channel].items():
            if isinstance(value, dict):
                for other in value:
                    arrays[f"{channel}/{name}/{other}"] = np.array(
                        [s[channel][name][other] for s in traj.states])
            else:
                arrays[f"{channel}/{name}"] = np.array([s[channel][name] for s in traj.states])
    arrays["action"] = np.stack(traj.actions)
    path = tmp_path / "t.npz"
    np.savez(path, **arrays)
    _, from_npz, _ = run(capsys, "eval", "--json", "-d", str(TRACE_DESC), "-t", str(path))
    _, from_jsonl, _ = run(capsys, "eval", "--json", "-d", str(TRACE_DESC), "-t", str(TRACE))
    assert json.loads(from_npz)["totals"] == json.loads(from_jsonl)["totals"]


@pytest.mark.parametrize("content", ["not json\n", '{"pos": 3}\n{"pos": 4}\n', '[1]\n', "{}\n"])
def test_eval_bad_traces_are_our_errors(tmp_path, capsys, content):
    path = tmp_path / "t.jsonl"
    path.write_text(content)
    code, _, err = run(capsys, "eval", "-d", str(TRACE_DESC), "-t", str(path))
    assert code == 2 and "recospec: error:" in err


def test_read_trajectory_rejects_non_finite_numbers(tmp_path):
    path = tmp_path / "t.jsonl"
    path.write_text('{"pos": {"gripper": [NaN, 0, 0]}}\n{"pos": {"gripper": [0, 0, 0]}}\n')
    with pytest.raises(TrajectoryError, match="non-finite"):
        read_trajectory(path)


def test_check_never_imports_the_simulator_or_the_trainer():
    code = (
        "import sys; from recospec.cli import main; "
        f"rc = main(['check', '-q', {str(EXAMPLE)!r}]); "
        "heavy = [m for m in ('torch', 'mujoco', 'gymnasium', 'stable_baselines3') if m in sys.modules]; "
        "print(rc, heavy)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == "0 []"


def test_the_compile_trace_does_not_import_the_formatter():
    # the trace prints gate expressions with recospec.lang.fmt.expr; the printer behind
    # `recospec fmt` (and what it imports) would only lengthen every check's cold start
    code = (
        "import sys; from recospec.cli import main; "
        f"rc = main(['check', {str(EXAMPLE)!r}]); "
        "print(rc, 'recospec.lang.fmt.printer' in sys.modules, 'recospec.lang.fmt.expr' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == "0 False True"


def test_python_dash_m_recospec_runs(tmp_path):
    out = subprocess.run([sys.executable, "-m", "recospec", "check", "-q", str(EXAMPLE)],
                         capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stderr
