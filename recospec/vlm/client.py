"""A client for OpenAI-compatible chat-completions servers, on the standard library alone.

vLLM, SGLang, Ollama and llama.cpp's ``llama-server`` all serve ``POST {base}/chat/completions``
in OpenAI's shape; that endpoint, non-streaming, is all recospec needs, so it talks HTTP with
``urllib.request`` instead of taking on a dependency. docs/vlm.md says what each server accepts.

Behaviour, all of it tested against a loopback server (tests/vlm/):

- **Timeout** (``timeout`` s, default 60): one deadline for the whole try, connecting,
  sending, the status line, the headers and the body together. At the deadline the socket is
  shut down from a timer thread, so a server that drips a byte at a time cannot keep a try
  alive; the try fails with :class:`VLMTimeoutError`.
- **Redirects are refused**: a 3xx answer is :class:`VLMRedirectError`, naming the location;
  the request is never re-sent, so the API key goes to the configured server only.
- **Retries** (``retries``, default 2, so at most 3 tries): only what may pass: refused or reset
  connections, timeouts, HTTP 408/409/429 and 5xx. Other 4xx and malformed bodies are not
  retried: the same request would fail the same way. Between tries the client sleeps
  ``backoff * 2**i`` s (capped at ``max_backoff``) plus a jitter of up to ``jitter`` times that,
  drawn from ``random.Random(seed)``; ``backoff=0`` never sleeps.
- **Errors**: every failure is a :class:`~recospec.vlm.errors.VLMError` (a ``RecoError``):
  connection, timeout, HTTP status with a body excerpt, or a body that is not a chat completion.
- **API key**: ``api_key`` if given, else the environment variable ``api_key_env`` (default
  ``RECOSPEC_VLM_API_KEY``), else ``OPENAI_API_KEY``; sent as ``Authorization: Bearer``. None
  found means no header (a local vLLM started without ``--api-key`` wants none).
- **Proxies**: the usual ``*_proxy`` variables apply, except to loopback hosts, which are
  always reached directly.
"""

from __future__ import annotations

import http.client
import json
import logging
import math
import os
import random
import socket
import threading
import time
import urllib.error
import urllib.parse
import urllib.request
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from recospec.errors import UsageError
from recospec.vlm.errors import (
    VLMConnectionError,
    VLMError,
    VLMHTTPError,
    VLMRedirectError,
    VLMResponseError,
    VLMTimeoutError,
)

log = logging.getLogger("recospec.vlm")

DEFAULT_MODEL = "Qwen/Qwen3-VL-8B-Instruct"  # the paper's detector
DEFAULT_BASE_URL = "http://127.0.0.1:8000/v1"  # where `vllm serve` listens by default
DEFAULT_API_KEY_ENV = "RECOSPEC_VLM_API_KEY"
FALLBACK_API_KEY_ENV = "OPENAI_API_KEY"
DEFAULT_TIMEOUT = 60.0
DEFAULT_RETRIES = 2
MAX_REPLY_BYTES = 8 * 1024 * 1024
EXCERPT_CHARS = 300
_LOOPBACK = {"localhost", "127.0.0.1", "::1", "[::1]"}


@dataclass(frozen=True)
class ChatReply:
    """The assistant's text and what the server said about it."""

    content: str
    finish_reason: str | None = None
    model: str | None = None
    usage: Mapping[str, Any] | None = None
    http_tries: int = 1


def endpoint_url(base_url: str) -> str:
    """``{base}/chat/completions`` (a base already ending so is kept); http(s) only."""
    if not isinstance(base_url, str) or not base_url.strip():
        raise UsageError(f"expected a server base URL such as {DEFAULT_BASE_URL}, found {base_url!r}")
    url = base_url.strip().rstrip("/")
    parts = urllib.parse.urlsplit(url)
    if parts.scheme not in ("http", "https") or not parts.hostname:
        raise UsageError(f"expected an http:// or https:// base URL with a host, found {base_url!r}")
    return url if url.endswith("/chat/completions") else url + "/chat/completions"


def resolve_api_key(api_key: str | None, api_key_env: str | None) -> str | None:
    """The explicit key, else ``$api_key_env``, else ``$OPENAI_API_KEY``, else None."""
    if api_key:
        return api_key
    for name in (api_key_env, FALLBACK_API_KEY_ENV):
        if name and os.environ.get(name):
            return os.environ[name]
    return None


def _excerpt(data: bytes | str) -> str:
    text = data.decode("utf-8", "replace") if isinstance(data, bytes) else data
    text = " ".join(text.split())
    return text if len(text) <= EXCERPT_CHARS else text[: EXCERPT_CHARS - 3] + "..."


def _number(value: Any, what: str, *, minimum: float, integer: bool = False):
    ok_type = int if integer else (int, float)
    if isinstance(value, bool) or not isinstance(value, ok_type) or math.isnan(value) or value < minimum:
        raise UsageError(f"expected {what} >= {minimum:g}, found {value!r}")
    return value


class ChatClient:
    """``complete(messages, response_format)`` against one server and model."""

    def __init__(
        self,
        base_url: str = DEFAULT_BASE_URL,
        model: str = DEFAULT_MODEL,
        *,
        api_key: str | None = None,
        api_key_env: str | None = DEFAULT_API_KEY_ENV,
        timeout: float = DEFAULT_TIMEOUT,
        retries: int = DEFAULT_RETRIES,
        backoff: float = 1.0,
        max_backoff: float = 30.0,
        jitter: float = 0.1,
        seed: int | None = None,
        max_tokens: int | None = 512,
        temperature: float | None = 0.0,
        extra_body: Mapping[str, Any] | None = None,
        sleep: Callable[[float], None] = time.sleep,
    ):
        self.url = endpoint_url(base_url)
        if not isinstance(model, str) or not model.strip():
            raise UsageError(f"expected a model name such as {DEFAULT_MODEL}, found {model!r}")
        self.model = model
        self.timeout = float(_number(timeout, "a timeout in seconds", minimum=0.001))
        self.retries = _number(retries, "a retry count", minimum=0, integer=True)
        self.backoff = float(_number(backoff, "a backoff in seconds", minimum=0))
        self.max_backoff = float(_number(max_backoff, "a maximum backoff in seconds", minimum=0))
        self.jitter = float(_number(jitter, "a jitter fraction", minimum=0))
        self.max_tokens = max_tokens
        self.temperature = temperature
        self.extra_body = dict(extra_body or {})
        self._api_key = resolve_api_key(api_key, api_key_env)
        self._rng = random.Random(seed)
        self._sleep = sleep
        host = urllib.parse.urlsplit(self.url).hostname or ""
        self._direct = host in _LOOPBACK or host.startswith("127.")

    def _opener(self, deadline: _Deadline) -> urllib.request.OpenerDirector:
        """An opener whose connections the deadline can cut, and that follows no redirect."""
        handlers: list = [_RefuseRedirects(), _DeadlineHTTPHandler(deadline),
                          _DeadlineHTTPSHandler(deadline)]
        if self._direct:
            handlers.append(urllib.request.ProxyHandler({}))
        return urllib.request.build_opener(*handlers)

    def __repr__(self) -> str:  # never shows the key
        return f"ChatClient(url={self.url!r}, model={self.model!r}, timeout={self.timeout:g})"

    # ---- the request ------------------------------------------------------------------------

    def request_body(self, messages: Sequence[Mapping], response_format: Mapping | None) -> dict:
        body: dict[str, Any] = {"model": self.model, "messages": list(messages)}
        if self.temperature is not None:
            body["temperature"] = self.temperature
        if self.max_tokens is not None:
            body["max_tokens"] = self.max_tokens
        if response_format is not None:
            body["response_format"] = dict(response_format)
        body.update(self.extra_body)
        return body

    def delay(self, attempt: int) -> float:
        """Seconds to sleep after failed try ``attempt`` (0-based)."""
        base = min(self.max_backoff, self.backoff * (2.0 ** attempt))
        return base + (self._rng.uniform(0.0, self.jitter * base) if base > 0 else 0.0)

    def complete(self, messages: Sequence[Mapping], response_format: Mapping | None = None
                 ) -> ChatReply:
        """One chat completion, with retries; raises :class:`VLMError` when none came back."""
        data = json.dumps(self.request_body(messages, response_format)).encode("utf-8")
        tries = 0
        while True:
            tries += 1
            try:
                reply = parse_reply(self._post(data))
                return ChatReply(reply.content, reply.finish_reason, reply.model, reply.usage,
                                 http_tries=tries)
            except VLMError as exc:
                exc.tries = tries
                if not exc.retryable or tries > self.retries:
                    log.warning("vlm request to %s failed after %d tr%s: %s", self.url, tries,
                                "y" if tries == 1 else "ies", exc)
                    raise
                wait = self.delay(tries - 1)
                log.warning("vlm request to %s failed (try %d of %d): %s; retrying in %.2f s",
                            self.url, tries, self.retries + 1, exc, wait)
                if wait > 0:
                    self._sleep(wait)

    def _post(self, data: bytes) -> bytes:
        headers = {"Content-Type": "application/json", "Accept": "application/json"}
        if self._api_key:
            headers["Authorization"] = f"Bearer {self._api_key}"
        req = urllib.request.Request(self.url, data=data, headers=headers, method="POST")
        deadline = _Deadline(self.timeout)
        opener = self._opener(deadline)
        deadline.start()
        try:
            body = self._send(opener, req, deadline)
        except VLMError:
            if deadline.expired:
                raise self._timed_out() from None
            raise
        finally:
            deadline.cancel()
        if deadline.expired:  # a cut connection can look like a short body: never trust it
            raise self._timed_out()
        return body

    def _send(self, opener, req, deadline: _Deadline) -> bytes:
        try:
            with opener.open(req, timeout=self.timeout) as resp:
                return _read_body(resp, deadline, self.timeout, self.url)
        except urllib.error.HTTPError as exc:
            try:
                body = exc.read(4096)
            except (OSError, http.client.HTTPException):
                body = b""
            raise VLMHTTPError(exc.code, _excerpt(body), self.url) from None
        except urllib.error.URLError as exc:
            if isinstance(exc.reason, TimeoutError) or deadline.expired:
                raise self._timed_out() from None
            raise VLMConnectionError(
                f"expected a chat-completions server at {self.url}, found none: {exc.reason}"
            ) from None
        except TimeoutError:
            raise self._timed_out() from None
        except (http.client.HTTPException, OSError, ValueError) as exc:
            if deadline.expired:
                raise self._timed_out() from None
            raise VLMConnectionError(
                f"expected a complete HTTP reply from {self.url}, found the connection broken: "
                f"{type(exc).__name__}: {exc}"
            ) from None

    def _timed_out(self) -> VLMTimeoutError:
        return VLMTimeoutError(f"expected a reply from {self.url} within {self.timeout:g} s, "
                               "found none in time")


class _Deadline:
    """One try's deadline: at ``seconds`` from :meth:`start`, shut down every watched socket.

    A blocked read then returns or fails at once, whatever the server is doing; the caller
    sees :attr:`expired` and reports a timeout.
    """

    def __init__(self, seconds: float):
        self.seconds = seconds
        self.expired = False
        self._sockets: list = []
        self._lock = threading.Lock()
        self._timer = threading.Timer(seconds, self._expire)
        self._timer.daemon = True

    def start(self) -> None:
        self._ends = time.monotonic() + self.seconds
        self._timer.start()

    def cancel(self) -> None:
        self._timer.cancel()

    def remaining(self) -> float:
        return max(0.001, self._ends - time.monotonic())

    def watch(self, sock) -> None:
        with self._lock:
            self._sockets.append(sock)
            if self.expired:
                _shut(sock)

    def _expire(self) -> None:
        with self._lock:
            self.expired = True
            for sock in self._sockets:
                _shut(sock)


def _shut(sock) -> None:
    try:  # the plain socket's shutdown, also for a TLS socket: unblocks any recv at once
        socket.socket.shutdown(sock, socket.SHUT_RDWR)
    except (OSError, ValueError):
        pass


def _watched(deadline: _Deadline, connection_class):
    """A connection factory whose every socket (the TCP one, then its TLS wrapper) the deadline
    can shut down; the response keeps reading from the same socket after urllib lets go of
    the connection, so the sockets are what is watched."""

    class Watched(connection_class):
        def connect(self):
            super().connect()
            deadline.watch(self.sock)

    def create(*args, **kwargs):
        sock = socket.create_connection(*args, **kwargs)
        deadline.watch(sock)
        return sock

    def make(host, **kwargs):
        kwargs["timeout"] = min(kwargs.get("timeout") or deadline.seconds, deadline.remaining())
        connection = Watched(host, **kwargs)
        connection._create_connection = create
        return connection

    return make


class _DeadlineHTTPHandler(urllib.request.HTTPHandler):
    def __init__(self, deadline: _Deadline):
        super().__init__()
        self._deadline = deadline

    def http_open(self, req):
        return self.do_open(_watched(self._deadline, http.client.HTTPConnection), req)


class _DeadlineHTTPSHandler(urllib.request.HTTPSHandler):
    def __init__(self, deadline: _Deadline):
        super().__init__()
        self._deadline = deadline

    def https_open(self, req):
        return self.do_open(_watched(self._deadline, http.client.HTTPSConnection), req,
                            context=self._context)


class _RefuseRedirects(urllib.request.HTTPRedirectHandler):
    """Every redirect is an error naming where it pointed; nothing is sent there."""

    def _refuse(self, req, fp, code, msg, headers):
        location = headers.get("Location") or headers.get("URI") or "(no location given)"
        try:
            fp.close()
        except (OSError, AttributeError):
            pass
        raise VLMRedirectError(code, _excerpt(location), req.full_url)

    http_error_301 = http_error_302 = http_error_303 = http_error_307 = http_error_308 = _refuse


def _read_body(resp, deadline: _Deadline, timeout: float, url: str) -> bytes:
    chunks: list[bytes] = []
    size = 0
    while True:
        if deadline.expired:
            raise VLMTimeoutError(f"expected the whole reply from {url} within {timeout:g} s, "
                                  "found it still arriving")
        chunk = resp.read(65536)
        if not chunk:
            return b"".join(chunks)
        size += len(chunk)
        if size > MAX_REPLY_BYTES:
            raise VLMResponseError(f"expected a reply of at most {MAX_REPLY_BYTES} bytes from "
                                   f"{url}, found more")
        chunks.append(chunk)


def parse_reply(raw: bytes) -> ChatReply:
    """The assistant text of a chat-completions body; :class:`VLMResponseError` otherwise."""
    try:
        body = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError):
        raise VLMResponseError(
            f"expected a JSON chat completion, found {_excerpt(raw) or 'an empty body'!r}"
        ) from None
    if not isinstance(body, dict):
        raise VLMResponseError(f"expected a chat completion object, found {_excerpt(raw)!r}")
    if "error" in body and not body.get("choices"):
        raise VLMResponseError(f"expected a chat completion, found an error: {_excerpt(json.dumps(body['error']))}")
    choices = body.get("choices")
    if not isinstance(choices, list) or not choices or not isinstance(choices[0], dict):
        raise VLMResponseError(f"expected a non-empty \"choices\" list, found {_excerpt(raw)!r}")
    choice = choices[0]
    message = choice.get("message")
    if not isinstance(message, dict):
        raise VLMResponseError(f"expected choices[0].message, found {_excerpt(json.dumps(choice))!r}")
    content = message.get("content")
    if isinstance(content, list):  # content parts, as some servers send them
        texts = [p.get("text") for p in content if isinstance(p, dict)]
        content = "".join(t for t in texts if isinstance(t, str)) if texts else None
    if not isinstance(content, str):
        refusal = message.get("refusal")
        found = f"a refusal: {_excerpt(str(refusal))}" if refusal else f"content {content!r}"
        raise VLMResponseError(f"expected the assistant's text in choices[0].message.content, found {found}")
    usage = body.get("usage") if isinstance(body.get("usage"), dict) else None
    model = body.get("model") if isinstance(body.get("model"), str) else None
    finish = choice.get("finish_reason") if isinstance(choice.get("finish_reason"), str) else None
    return ChatReply(content, finish, model, usage)
