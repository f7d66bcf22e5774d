"""A small LSP client for the tests: a real ``recospec lsp`` process, framed JSON-RPC."""

from __future__ import annotations

import json
import os
import queue
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any

TIMEOUT_S = 30


class Client:
    """Starts ``python -m recospec lsp``; sends requests and notifications, reads messages."""

    def __init__(self, *args: str, cwd: Path | None = None, env: dict | None = None):
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "recospec", "lsp", *args],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
            cwd=cwd, env={**os.environ, **(env or {})},
        )
        self.inbox: queue.Queue = queue.Queue()
        self.next_id = 0
        self.pending: list[dict] = []
        threading.Thread(target=self._read, daemon=True).start()

    # ---- framing --------------------------------------------------------------------------

    def write_raw(self, data: bytes) -> None:
        self.proc.stdin.write(data)
        self.proc.stdin.flush()

    def send(self, message: dict) -> None:
        body = json.dumps(message).encode("utf-8")
        self.write_raw(b"Content-Length: %d\r\n\r\n" % len(body) + body)

    def _read(self) -> None:
        out = self.proc.stdout
        while True:
            headers = {}
            while True:
                line = out.readline()
                if not line:
                    self.inbox.put(None)
                    return
                line = line.decode("ascii").strip()
                if not line:
                    break
                name, _, value = line.partition(":")
                headers[name.lower()] = value.strip()
            body = out.read(int(headers["content-length"]))
            self.inbox.put(json.loads(body))

    def receive(self, timeout: float = TIMEOUT_S) -> dict | None:
        return self.inbox.get(timeout=timeout)

    # ---- requests -------------------------------------------------------------------------

    def request(self, method: str, params: Any = None) -> dict:
        """Send a request and return its response (other messages meanwhile are kept)."""
        self.next_id += 1
        message = {"jsonrpc": "2.0", "id": self.next_id, "method": method}
        if params is not None:
            message["params"] = params
        self.send(message)
        return self.response(self.next_id)

    def response(self, request_id) -> dict:
        for i, m in enumerate(self.pending):
            if "method" not in m and m.get("id") == request_id:
                return self.pending.pop(i)
        while True:
            m = self.receive()
            assert m is not None, "the server closed its output"
            if "method" not in m and m.get("id") == request_id:
                return m
            self.pending.append(m)

    def notify(self, method: str, params: Any = None) -> None:
        message = {"jsonrpc": "2.0", "method": method}
        if params is not None:
            message["params"] = params
        self.send(message)

    def notification(self, method: str, uri: str | None = None) -> dict:
        """The next notification of ``method`` (for ``uri``), kept messages first."""
        def wanted(m):
            return m.get("method") == method and (uri is None or m["params"].get("uri") == uri)
        for i, m in enumerate(self.pending):
            if wanted(m):
                return self.pending.pop(i)
        while True:
            m = self.receive()
            assert m is not None, "the server closed its output"
            if wanted(m):
                return m
            self.pending.append(m)

    def initialize(self, **params) -> dict:
        response = self.request("initialize", {"processId": None, "rootUri": None,
                                               "capabilities": {}, **params})
        self.notify("initialized", {})
        return response

    def open(self, uri: str, text: str, version: int = 1) -> list[dict]:
        self.notify("textDocument/didOpen", {"textDocument": {
            "uri": uri, "languageId": "reco", "version": version, "text": text}})
        return self.notification("textDocument/publishDiagnostics", uri)["params"]["diagnostics"]

    def close(self) -> int:
        """shutdown, exit, and the exit status."""
        if self.proc.poll() is None:
            try:
                self.request("shutdown")
                self.notify("exit")
            except (BrokenPipeError, OSError):
                pass
        try:
            return self.proc.wait(timeout=TIMEOUT_S)
        finally:
            for stream in (self.proc.stdin, self.proc.stdout, self.proc.stderr):
                try:
                    stream.close()
                except OSError:
                    pass


def position(text: str, needle: str, offset: int = 0, nth: int = 0) -> dict:
    """The LSP position (UTF-16) of the ``nth`` occurrence of ``needle`` in ``text``, plus
    ``offset`` characters."""
    at = -1
    for _ in range(nth + 1):
        at = text.index(needle, at + 1)
    at += offset
    line = text.count("\n", 0, at)
    start = text.rfind("\n", 0, at) + 1
    return {"line": line, "character": len(text[start:at].encode("utf-16-le")) // 2}
