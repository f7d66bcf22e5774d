"""JSON-RPC 2.0 over a byte stream with ``Content-Length`` framing, as the Language Server
Protocol sends it, with the standard library only.

A frame is a few ``Name: value`` header lines ended by ``\\r\\n``, a blank line, then exactly
``Content-Length`` bytes of UTF-8 JSON. :func:`read_frame` turns anything else into an
:class:`RpcError` (which the server answers as a JSON-RPC error) and stays in step with the
stream where it can: a body over :data:`MAX_MESSAGE_BYTES` is read and thrown away in chunks, so
a huge message neither fills the memory nor desynchronises the next one. Only the end of the
stream ends reading (:class:`EndOfStream`).
"""

from __future__ import annotations

import json
from typing import Any, BinaryIO

from recospec.errors import RecoError

MAX_MESSAGE_BYTES = 16 * 1024 * 1024  # a 2 MiB spec, JSON-escaped, fits with room to spare
MAX_HEADER_BYTES = 4096  # one header line
MAX_HEADERS = 16
_CHUNK = 1 << 16

# JSON-RPC and LSP error codes
PARSE_ERROR = -32700
INVALID_REQUEST = -32600
METHOD_NOT_FOUND = -32601
INVALID_PARAMS = -32602
INTERNAL_ERROR = -32603
SERVER_NOT_INITIALIZED = -32002
REQUEST_FAILED = -32803


class RpcError(RecoError):
    """A JSON-RPC error to answer with: a code of the list above and a message."""

    def __init__(self, code: int, message: str, request_id: Any = None):
        self.code = code
        self.message = message
        self.request_id = request_id
        super().__init__(message)

    def response(self) -> dict:
        return {"jsonrpc": "2.0", "id": self.request_id,
                "error": {"code": self.code, "message": self.message}}


class EndOfStream(RecoError):
    """The client closed the stream (possibly in the middle of a frame)."""


def read_frame(stream: BinaryIO) -> bytes:
    """The body of the next frame; :class:`RpcError` for a bad one, :class:`EndOfStream` at the
    end."""
    headers: dict[str, str] = {}
    lines = 0
    while True:
        line = stream.readline(MAX_HEADER_BYTES + 1)
        if not line:
            raise EndOfStream("the stream ended")
        if len(line) > MAX_HEADER_BYTES and not line.endswith(b"\n"):
            _skip_line(stream)
            raise RpcError(PARSE_ERROR, f"expected header lines of at most {MAX_HEADER_BYTES} "
                           "bytes, found a longer one")
        text = line.decode("ascii", errors="replace").strip()
        if not text:
            if headers:
                break
            continue  # blank lines between frames are tolerated
        lines += 1
        if lines > MAX_HEADERS:
            raise RpcError(PARSE_ERROR, f"expected at most {MAX_HEADERS} header lines, found more")
        name, sep, value = text.partition(":")
        if not sep:
            raise RpcError(PARSE_ERROR, f"expected a 'Name: value' header, found {text[:80]!r}")
        headers[name.strip().lower()] = value.strip()
    length = _content_length(headers)
    if length > MAX_MESSAGE_BYTES:
        _discard(stream, length)
        raise RpcError(INVALID_REQUEST, f"expected a message of at most {MAX_MESSAGE_BYTES} bytes, "
                       f"found {length}")
    body = _read_exactly(stream, length)
    return body


def _content_length(headers: dict[str, str]) -> int:
    raw = headers.get("content-length")
    if raw is None:
        raise RpcError(PARSE_ERROR, "expected a Content-Length header, found none")
    if not raw.isdigit():
        raise RpcError(PARSE_ERROR, f"expected a byte count as Content-Length, found {raw[:40]!r}")
    return int(raw)


def _read_exactly(stream: BinaryIO, length: int) -> bytes:
    parts, left = [], length
    while left:
        chunk = stream.read(min(left, _CHUNK))
        if not chunk:
            raise EndOfStream("the stream ended inside a message")
        parts.append(chunk)
        left -= len(chunk)
    return b"".join(parts)


def _discard(stream: BinaryIO, length: int) -> None:
    left = length
    while left:
        chunk = stream.read(min(left, _CHUNK))
        if not chunk:
            raise EndOfStream("the stream ended inside a message")
        left -= len(chunk)


def _skip_line(stream: BinaryIO) -> None:
    while True:
        chunk = stream.readline(_CHUNK)
        if not chunk or chunk.endswith(b"\n"):
            return


def parse_message(body: bytes) -> dict:
    """A JSON-RPC message object from a frame's body, or :class:`RpcError`."""
    try:
        message = json.loads(body.decode("utf-8"), parse_constant=_no_constant)
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise RpcError(PARSE_ERROR, f"expected a JSON object, found invalid JSON ({exc})"[:300]) \
            from None
    if not isinstance(message, dict):
        raise RpcError(INVALID_REQUEST, f"expected a JSON object, found {type(message).__name__}")
    request_id = message.get("id")
    if request_id is not None and (isinstance(request_id, bool)
                                   or not isinstance(request_id, (int, str))):
        raise RpcError(INVALID_REQUEST, "expected a number or a string as the id")
    if message.get("jsonrpc") != "2.0":
        raise RpcError(INVALID_REQUEST, "expected \"jsonrpc\": \"2.0\"", request_id)
    if "method" in message and not isinstance(message["method"], str):
        raise RpcError(INVALID_REQUEST, "expected a string as the method", request_id)
    if "method" not in message and "id" not in message:
        raise RpcError(INVALID_REQUEST, "expected a method or an id, found neither")
    params = message.get("params")
    if params is not None and not isinstance(params, (dict, list)):
        raise RpcError(INVALID_PARAMS, "expected an object as params", request_id)
    return message


def _no_constant(name: str):
    raise ValueError(f"{name} is not JSON")


def encode(message: dict) -> bytes:
    """One frame: the Content-Length header and the compact UTF-8 JSON body."""
    body = json.dumps(message, ensure_ascii=False, separators=(",", ":")).encode("utf-8")
    return b"Content-Length: %d\r\n\r\n%s" % (len(body), body)
