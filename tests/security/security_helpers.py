"""Shared helpers of the hostile-input tests (issue 14): run the CLI, in process or not.

(A module of its own, not ``conftest``: ``from conftest import`` could find another test folder's.)

Every test here feeds recospec input a hostile user or server could write and checks that the
answer is ours: an exit code in {0, 1, 2}, at most one error line of ours, never a traceback,
never a hang, never a byte of a file we were not meant to read.
"""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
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
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:  # argparse's usage errors (exit 2), as the command line ends
        code = exc.code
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


def fake_entry(root: Path, meta: dict | str | None = None, *, task: str = "soda_can_disposal",
               failure: str = "fallen_can_on_table", variant: str = "M4", seed: int = 0) -> Path:
    """A policy-library entry folder holding only ``meta.json`` (no policy: nothing to train or
    load), in recospec/train/library.py's layout; ``meta`` given as a str is written verbatim."""
    folder = root / task / failure / variant / f"seed-{seed}"
    folder.mkdir(parents=True, exist_ok=True)
    if isinstance(meta, str):
        text = meta
    else:
        text = json.dumps({"task": task, "failure": failure, "variant": variant, "seed": seed,
                           "learner": "ppo", "steps": 32, **(meta or {})})
    (folder / "meta.json").write_text(text, encoding="utf-8")
    return folder


def trace_lines() -> list[str]:
    """The shipped trajectory's JSON Lines (states s_0 .. s_T), to mutate."""
    return TRACE.read_text(encoding="utf-8").splitlines()


# ---- a VLM server on the loopback (OpenAI-compatible chat completions) ------------------


def completion(text: str) -> bytes:
    return json.dumps({"choices": [{"message": {"role": "assistant", "content": text},
                                    "finish_reason": "stop"}]}).encode()


class VLMServer:
    """A loopback HTTP server running ``handle(handler)`` for every request; records them."""

    def __init__(self, handle):
        self.requests: list[dict] = []
        outer = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args):  # quiet
                pass

            def _any(self):
                length = int(self.headers.get("Content-Length") or 0)
                body = self.rfile.read(length) if length else b""
                outer.requests.append({"method": self.command, "path": self.path,
                                       "headers": dict(self.headers), "body": body})
                handle(self)

            do_GET = do_POST = do_PUT = do_HEAD = _any

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.httpd.daemon_threads = True
        self.thread = threading.Thread(target=self.httpd.serve_forever, daemon=True)

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.httpd.server_address[1]}/v1"

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self.httpd.shutdown()
        self.httpd.server_close()


def reply(handler, body: bytes, code: int = 200, headers: dict | None = None):
    handler.send_response(code)
    for k, v in (headers or {}).items():
        handler.send_header(k, v)
    handler.send_header("Content-Type", "application/json")
    handler.send_header("Content-Length", str(len(body)))
    handler.end_headers()
    handler.wfile.write(body)
