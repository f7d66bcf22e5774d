"""One WebSocket to an openpi-protocol policy server, bounded in every way it can fail.

The protocol (openpi's ``WebsocketPolicyServer`` / ``WebsocketClientPolicy``): the client opens
a WebSocket; the server sends its metadata (a msgpack map) first; then each binary message the
client sends (a packed observation dict) gets one binary reply (a packed dict with
``actions``). A server that fails sends a text frame (openpi sends its traceback) and closes.

What this client guarantees, each tested against loopback servers (tests/vla/):

- **Connect**: TCP, handshake and metadata within ``connect_timeout_s`` in total; refused,
  reset or timed-out tries and HTTP 5xx answers are retried with a doubling pause (0.1 s to
  2 s) until that deadline. No proxy is used; the socket is opened here and handed to
  websockets, which therefore never follows a redirect: a 3xx is an error naming the location,
  so an ``api_key_env`` key is sent to the configured host only.
- **Requests**: each round trip has a deadline of ``request_timeout_s``, send included: it runs
  on a worker thread and, past the deadline, the socket is shut down under it (a server that
  stops reading, answers slowly or drips a fragmented message cannot hang the trainer).
  :meth:`submit` starts a round trip and returns at once (pipelining); :meth:`wait` collects it.
- **Drops**: a connection that closes under a request (no error frame) is reopened, within
  the connect deadline, and the request sent once more; the metadata must not have changed.
- **Sizes**: no message larger than ``max_message_bytes`` is read (websockets stops at the cap
  and closes with 1009); the metadata is a map of plain values; see :mod:`.packing`.

Messages are packed and unpacked by the caller (:mod:`.remote_base`); this module moves bytes.
"""

from __future__ import annotations

import socket
import time
import urllib.parse
from concurrent.futures import Future, ThreadPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout
from dataclasses import dataclass
from typing import Any

from recospec.vla.config import ServerConfig
from recospec.vla.errors import (
    VLAConfigError,
    VLAConnectionError,
    VLAProtocolError,
    VLAServerError,
    VLATimeoutError,
    excerpt,
)
from recospec.vla.packing import unpack

FIRST_PAUSE, MAX_PAUSE = 0.1, 2.0
CLOSE_TOO_BIG = 1009
USER_AGENT = "recospec-openpi-client"


def _websockets():
    try:
        from websockets import exceptions
        from websockets.sync.client import connect
    except ModuleNotFoundError:
        raise VLAConfigError("the openpi client needs the vla extra (websockets, msgpack): "
                             "pip install 'recospec[vla]'") from None
    return connect, exceptions


def _same(a: Any, b: Any) -> bool:
    """Equal metadata, arrays included (``==`` on a dict holding arrays would raise)."""
    from recospec.vla.packing import pack

    try:
        return pack(a) == pack(b)
    except (TypeError, ValueError):
        return False


@dataclass
class Pending:
    """A round trip in flight: its future and when it was sent."""

    future: Future
    sent_at: float
    payload: bytes


class _Retry(Exception):
    """A try that may succeed if repeated (refused, reset, timed out, HTTP 5xx)."""


class Connection:
    """A connection to ``config.url``; :meth:`open` it, then :meth:`submit` / :meth:`wait`."""

    def __init__(self, config: ServerConfig, *, clock=time.monotonic, sleep=time.sleep):
        self.config = config
        self.metadata: dict[str, Any] | None = None
        self.opens = 0  # successful connects, reconnects included
        self._clock, self._sleep = clock, sleep
        self._ws = None
        self._last: Future | None = None
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="recospec-openpi")

    # ---- connecting ------------------------------------------------------------------------

    def open(self) -> dict[str, Any]:
        """Connect (retrying until the deadline) and read the metadata; returns the metadata."""
        cfg = self.config
        deadline = self._clock() + cfg.connect_timeout_s
        pause, tries, last = FIRST_PAUSE, 0, "no try"
        while True:
            tries += 1
            try:
                ws = self._handshake(deadline)
            except _Retry as exc:
                last = str(exc)
            else:
                metadata = self._read_metadata(ws, deadline)
                if self.metadata is not None and not _same(metadata, self.metadata):
                    self._drop(ws)
                    raise VLAProtocolError(f"expected the same metadata from {cfg.url} after "
                                           "reconnecting, found different metadata")
                self._ws, self.metadata = ws, metadata
                self.opens += 1
                return metadata
            left = deadline - self._clock()
            if left <= 0:
                raise VLAConnectionError(f"expected a policy server at {cfg.url}, found none in "
                                         f"{cfg.connect_timeout_s:g} s ({tries} tries; last: "
                                         f"{last})")
            self._sleep(min(pause, left))
            pause = min(2 * pause, MAX_PAUSE)

    def _handshake(self, deadline: float):
        connect, exc_mod = _websockets()
        cfg = self.config
        left = deadline - self._clock()
        if left <= 0:
            raise _Retry("deadline passed")
        parts = urllib.parse.urlsplit(cfg.url)
        try:
            sock = socket.create_connection((parts.hostname, parts.port), timeout=left)
        except TimeoutError:
            raise _Retry("TCP connect timed out") from None
        except OSError as exc:
            raise _Retry(f"{type(exc).__name__}: {excerpt(exc.strerror or exc, 120)}") from None
        key = cfg.api_key()
        headers = {"Authorization": f"Api-Key {key}"} if key else None
        try:
            ws = connect(cfg.url, sock=sock, open_timeout=max(0.001, deadline - self._clock()),
                         max_size=cfg.max_message_bytes, max_queue=4, compression=None,
                         additional_headers=headers, user_agent_header=USER_AGENT,
                         ping_interval=None, close_timeout=1.0)
            # websockets >= 16 warns that a bare connect() will become a context manager one
            # day; this connection lives as long as the base policy, so it opts out (what
            # connect(..., legacy=True) does, which older releases do not accept)
            if hasattr(ws, "pending_legacy_warning"):
                ws.pending_legacy_warning = False
            return ws
        except Exception as exc:  # noqa: BLE001  (websockets' handshake errors, sorted below)
            sock.close()
            status = next((e for e in (exc, exc.__cause__) if isinstance(e, exc_mod.InvalidStatus)),
                          None)
            if status is not None:
                code = status.response.status_code
                if 300 <= code < 400:
                    where = status.response.headers.get("Location", "(no Location)")
                    raise VLAConnectionError(f"expected a WebSocket handshake from {cfg.url}, "
                                             f"found a redirect (HTTP {code}) to "
                                             f"{excerpt(where, 200)}: redirects are not followed; "
                                             "point --base at the server itself") from None
                if code >= 500:
                    raise _Retry(f"HTTP {code}") from None
                raise VLAConnectionError(f"expected a WebSocket handshake from {cfg.url}, found "
                                         f"HTTP {code}") from None
            if isinstance(exc, (TimeoutError, OSError, EOFError, exc_mod.InvalidHandshake,
                                exc_mod.ConnectionClosed)):
                raise _Retry(f"{type(exc).__name__}: {excerpt(exc, 120)}") from None
            raise VLAConnectionError(f"expected a WebSocket handshake from {cfg.url}, found "
                                     f"{type(exc).__name__}: {excerpt(exc, 160)}") from None

    def _read_metadata(self, ws, deadline: float) -> dict[str, Any]:
        _, exc_mod = _websockets()
        url = self.config.url
        try:
            raw = ws.recv(timeout=max(0.001, deadline - self._clock()))
        except TimeoutError:
            self._drop(ws)
            raise VLATimeoutError(f"expected metadata from {url} on connect, found none in "
                                  f"{self.config.connect_timeout_s:g} s") from None
        except exc_mod.ConnectionClosed as exc:
            self._drop(ws)
            raise self._closed_error(exc, "metadata") from None
        if isinstance(raw, str):
            self._drop(ws)
            raise VLAServerError(f"expected metadata from {url}, found an error from the server: "
                                 f"{excerpt(raw)}")
        try:
            metadata = unpack(raw, "metadata map")
        except VLAProtocolError:
            self._drop(ws)
            raise
        if not isinstance(metadata, dict) or not all(isinstance(k, str) for k in metadata):
            self._drop(ws)
            raise VLAProtocolError(f"expected the metadata from {url} to be a map with string "
                                   f"keys, found {type(metadata).__name__}")
        return metadata

    # ---- round trips -----------------------------------------------------------------------

    def submit(self, payload: bytes) -> Pending:
        """Send ``payload`` and start waiting for its reply, on the worker thread."""
        if self._ws is None:
            raise VLAConnectionError(f"expected an open connection to {self.config.url}, found "
                                     "it closed")
        self._last = self._pool.submit(self._round_trip, self._ws, payload)
        return Pending(self._last, self._clock(), payload)

    def _round_trip(self, ws, payload: bytes) -> tuple[Any, float]:
        start = time.perf_counter()
        ws.send(payload)
        reply = ws.recv(timeout=self.config.request_timeout_s)
        return reply, time.perf_counter() - start

    def wait(self, pending: Pending, *, retry: bool = True) -> tuple[bytes, float]:
        """The reply bytes and the round-trip seconds; our errors for everything else."""
        _, exc_mod = _websockets()
        cfg = self.config
        left = cfg.request_timeout_s - (self._clock() - pending.sent_at)
        try:
            reply, rtt = pending.future.result(timeout=max(0.0, left))
        except (FutureTimeout, TimeoutError):
            self.abort()
            raise VLATimeoutError(f"expected a reply from {cfg.url} within "
                                  f"{cfg.request_timeout_s:g} s, found none") from None
        except exc_mod.ConnectionClosed as exc:
            error = self._closed_error(exc, "reply")
            self.abort()
            if retry and isinstance(error, VLAConnectionError):
                self.open()  # the connect deadline bounds this; the metadata must match
                return self.wait(self.submit(pending.payload), retry=False)
            raise error from None
        except OSError as exc:
            self.abort()
            raise VLAConnectionError(f"expected a reply from {cfg.url}, found the connection "
                                     f"failed ({type(exc).__name__})") from None
        if isinstance(reply, str):
            self.abort()  # openpi's servers close after their error frame
            raise VLAServerError(f"expected actions from {cfg.url}, found an error from the "
                                 f"server: {excerpt(reply)}")
        return reply, rtt

    def _closed_error(self, exc, what: str) -> Exception:
        sent = getattr(exc, "sent", None)
        rcvd = getattr(exc, "rcvd", None)
        url, cap = self.config.url, self.config.max_message_bytes
        if sent is not None and sent.code == CLOSE_TOO_BIG:
            return VLAProtocolError(f"expected a {what} from {url} of at most {cap} bytes "
                                    "(max_message_mib), found a larger one")
        if rcvd is not None and rcvd.code == CLOSE_TOO_BIG:
            return VLAServerError(f"expected {url} to accept our request, found it too large "
                                  "for the server (close code 1009)")
        if rcvd is not None and rcvd.code == 1011:
            return VLAServerError(f"expected a {what} from {url}, found the server closed with "
                                  f"an internal error: {excerpt(rcvd.reason, 200)}")
        return VLAConnectionError(f"expected a {what} from {url}, found the connection closed")

    # ---- closing ---------------------------------------------------------------------------

    @staticmethod
    def _drop(ws) -> None:
        try:
            ws.socket.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        try:
            ws.close_socket() if hasattr(ws, "close_socket") else ws.socket.close()
        except OSError:
            pass

    def abort(self) -> None:
        """Shut the socket down now (unblocks a worker stuck in send or recv)."""
        if self._ws is not None:
            self._drop(self._ws)
            self._ws = None

    def close(self) -> None:
        """Close politely if possible, then stop the worker thread."""
        ws, self._ws = self._ws, None
        busy = self._last is not None and not self._last.done()
        if ws is not None and busy:
            self._drop(ws)  # a round trip still runs: a polite close would wait on its send
        elif ws is not None:
            try:
                ws.close()
            except Exception:  # noqa: BLE001  (closing a broken connection: nothing to report)
                self._drop(ws)
        self._pool.shutdown(wait=False, cancel_futures=True)
