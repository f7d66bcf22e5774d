"""Shared helpers of the hostile-input tests (issue 14): run the CLI, in process or not.

(A module of its own, not ``conftest``: ``from conftest import`` could find another test folder's.)

Every test here feeds recospec input a hostile user or server could write and checks that the
answer is ours: an exit code in {0, 1, 2}, at most one error line of ours, never a traceback,
never a hang, never a byte of a file we were not meant to read.
"""

from __future__ import annotations

import io
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SPECS = ROOT / "specs"
TRACE = ROOT / "examples/traces/fallen_can_recovery.jsonl"
TRACE_DESC = ROOT / "examples/traces/fallen_can_descriptor.json"
GOOD_DESC = ROOT / "examples/descriptors/sorting_vegetables/accepted_wrong_broccoli_receptacle.json"


def cli(capsys, *argv, stdin: bytes | None = None, monkeypatch=None):
    """``recospec ARGV`` in this process: (exit code, stdout, stderr); no exception escapes."""
    from recospec.cli import main

    if stdin is not None:
        monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(stdin)))
    code = main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def cli_proc(*argv, timeout: float = 60, env: dict | None = None, cwd=None):
    """``recospec ARGV`` in a subprocess (for inputs that could hang it): CompletedProcess.

    A hang is a failure: ``subprocess.TimeoutExpired`` propagates and fails the test.
    """
    full_env = {**os.environ, **(env or {})}
    return subprocess.run([sys.executable, "-m", "recospec", *map(str, argv)], capture_output=True,
                          text=True, timeout=timeout, env=full_env, cwd=cwd, check=False)


def one_error_line(err: str) -> str:
    """The single ``recospec: error:`` line of ``err`` (asserting there is one, no traceback)."""
    assert "Traceback" not in err, err
    lines = [ln for ln in err.splitlines() if ln.startswith("recospec: error:")]
    assert len(lines) == 1, err
    return lines[0]
