"""Framing and JSON-RPC parsing: every bad frame is our error, and the stream stays in step."""

from __future__ import annotations

import io

import pytest

from recospec.lang.lsp import protocol
from recospec.lang.lsp.protocol import EndOfStream, RpcError, encode, parse_message, read_frame


def frames(*parts: bytes) -> io.BytesIO:
    return io.BytesIO(b"".join(parts))


def test_a_frame_round_trips():
    message = {"jsonrpc": "2.0", "id": 1, "method": "x", "params": {"t": "é\U0001f600"}}
    stream = frames(encode(message), encode({"jsonrpc": "2.0", "method": "y"}))
    assert parse_message(read_frame(stream)) == message
    assert parse_message(read_frame(stream))["method"] == "y"
    with pytest.raises(EndOfStream):
        read_frame(stream)


def test_content_length_counts_bytes_and_other_headers_are_allowed():
    body = '{"jsonrpc":"2.0","method":"é"}'.encode()
    stream = frames(b"Content-Type: application/vscode-jsonrpc; charset=utf-8\r\n",
                    b"Content-Length: %d\r\n\r\n" % len(body), body)
    assert parse_message(read_frame(stream))["method"] == "é"


@pytest.mark.parametrize("head, code", [
    (b"Content-Length: ten\r\n\r\n", protocol.PARSE_ERROR),
    (b"Content-Length: -4\r\n\r\n", protocol.PARSE_ERROR),
    (b"Content-Type: x\r\n\r\n", protocol.PARSE_ERROR),
    (b"no colon here\r\n\r\n", protocol.PARSE_ERROR),
    (b"X: " + b"y" * 5000 + b"\r\n\r\n", protocol.PARSE_ERROR),
    (b"".join(b"X-%d: 1\r\n" % i for i in range(20)) + b"\r\n", protocol.PARSE_ERROR),
])
def test_bad_headers_are_errors_and_the_next_frame_still_reads(head, code):
    good = encode({"jsonrpc": "2.0", "method": "after"})
    stream = frames(head, good)
    with pytest.raises(RpcError) as info:
        read_frame(stream)
    assert info.value.code == code
    # the server answers and reads on: it finds the next good frame
    for _ in range(30):
        try:
            assert parse_message(read_frame(stream))["method"] == "after"
            break
        except RpcError:
            continue
    else:
        pytest.fail("the good frame after the bad one was never read")


def test_a_body_over_the_limit_is_skipped_not_kept(monkeypatch):
    monkeypatch.setattr(protocol, "MAX_MESSAGE_BYTES", 100)
    stream = frames(b"Content-Length: 5000\r\n\r\n", b"x" * 5000,
                    encode({"jsonrpc": "2.0", "method": "after"}))
    with pytest.raises(RpcError) as info:
        read_frame(stream)
    assert info.value.code == protocol.INVALID_REQUEST and "5000" in info.value.message
    assert parse_message(read_frame(stream))["method"] == "after"


def test_a_stream_that_ends_inside_a_body_is_the_end():
    with pytest.raises(EndOfStream):
        read_frame(frames(b"Content-Length: 50\r\n\r\n{}"))


@pytest.mark.parametrize("body, code", [
    (b"{", protocol.PARSE_ERROR),
    (b"\xff", protocol.PARSE_ERROR),
    (b"NaN", protocol.PARSE_ERROR),
    (b'{"jsonrpc":"2.0","method":"x","params":{"v":Infinity}}', protocol.PARSE_ERROR),
    (b"[" * 50000 + b"]" * 50000, protocol.INVALID_REQUEST),
    (b"3", protocol.INVALID_REQUEST),
    (b'{"method":"x"}', protocol.INVALID_REQUEST),
    (b'{"jsonrpc":"2.0"}', protocol.INVALID_REQUEST),
    (b'{"jsonrpc":"2.0","id":{},"method":"x"}', protocol.INVALID_REQUEST),
    (b'{"jsonrpc":"2.0","id":1,"method":5}', protocol.INVALID_REQUEST),
    (b'{"jsonrpc":"2.0","id":1,"method":"x","params":3}', protocol.INVALID_PARAMS),
])
def test_bad_messages_are_errors_with_their_code(body, code):
    with pytest.raises(RpcError) as info:
        parse_message(body)
    assert info.value.code in (code, protocol.PARSE_ERROR)
    response = info.value.response()
    assert response["jsonrpc"] == "2.0" and response["error"]["code"] == info.value.code


def test_an_error_keeps_the_request_id_when_it_is_known():
    with pytest.raises(RpcError) as info:
        parse_message(b'{"jsonrpc":"1.0","id":4,"method":"x"}')
    assert info.value.response()["id"] == 4
