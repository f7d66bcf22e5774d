"""Every way a policy server connection can fail is one of our errors, and none of them hangs.

Each test runs a real loopback server (tests/vla/vla_servers.py) and a client with short
deadlines; a test that hung would be a bug the deadlines exist to prevent.
"""

from __future__ import annotations

import asyncio
import http

import pytest
from vla_servers import META, Loopback, Silent, closed_port, echo_policy, metadata_then

from recospec.vla.config import parse
from recospec.vla.connection import Connection
from recospec.vla.errors import (
    VLAConnectionError,
    VLAProtocolError,
    VLAServerError,
    VLATimeoutError,
)
from recospec.vla.packing import pack, unpack


def config(url: str, **top):
    doc = {"url": url, "connect_timeout_s": 1.0, "request_timeout_s": 0.5, **top}
    return parse(doc, source="test")


def ask(conn: Connection, obs=None):
    data, rtt = conn.wait(conn.submit(pack(obs or {"prompt": "x"})))
    return unpack(data), rtt


def test_metadata_on_connect_and_a_round_trip():
    with Loopback(echo_policy()) as server:
        conn = Connection(config(server.url))
        assert conn.open() == META
        reply, rtt = ask(conn, {"prompt": "x", "recospec/step": 5})
        assert reply["actions"].shape == (4, 4) and rtt >= 0
        assert server.requests == [{"prompt": "x", "recospec/step": 5}]
        conn.close()


def test_nothing_listening_is_retried_until_the_deadline_then_our_error():
    sleeps = []
    conn = Connection(config(f"ws://127.0.0.1:{closed_port()}"), sleep=sleeps.append)
    clock = iter(range(1000)).__next__  # 0.2 s per look at the clock: a few tries
    conn._clock = lambda: float(clock()) * 0.2
    with pytest.raises(VLAConnectionError, match="found none in 1 s"):
        conn.open()
    assert len(sleeps) >= 2 and sleeps == sorted(sleeps)  # pauses double


def test_a_server_that_accepts_and_never_handshakes_times_out():
    with Silent() as silent, pytest.raises(VLAConnectionError, match="found none in 1 s"):
        Connection(config(silent.url)).open()


def test_a_server_that_speaks_something_else_is_our_error():
    with Silent(greeting=b"SSH-2.0-OpenSSH_9.6\r\n") as silent, \
            pytest.raises(VLAConnectionError):
        Connection(config(silent.url)).open()


def test_no_metadata_after_the_handshake_times_out():
    async def mute(ws, server):
        await ws.wait_closed()

    with Loopback(mute) as server, pytest.raises(VLATimeoutError, match="expected metadata"):
        Connection(config(server.url)).open()


@pytest.mark.parametrize(("first", "error", "match"), [
    ("Traceback: \x1b[31mboom", VLAServerError, r"\\x1b\[31mboom"),
    (b"\xc1\xc1", VLAProtocolError, "msgpack"),
    (pack([1, 2]), VLAProtocolError, "map with string keys"),
    (pack({b"k": 1}), VLAProtocolError, "map with string keys"),
])
def test_bad_metadata_is_our_error(first, error, match):
    async def bad(ws, server):
        await ws.send(first)
        await ws.wait_closed()

    with Loopback(bad) as server, pytest.raises(error, match=match):
        Connection(config(server.url)).open()


def test_an_oversized_message_is_refused_at_the_cap():
    async def huge(ws, server):
        await ws.send(pack(META))
        await ws.recv()
        await ws.send(pack({"actions": b"\0" * 2_000_000}))
        await ws.wait_closed()

    with Loopback(huge) as server:
        conn = Connection(config(server.url, max_message_mib=1.0))
        conn.open()
        with pytest.raises(VLAProtocolError, match="of at most 1048576 bytes"):
            ask(conn)


def test_a_slow_reply_times_out_and_the_connection_is_dropped():
    async def slow(ws):
        await asyncio.sleep(1.0)

    with Loopback(metadata_then(slow)) as server:
        conn = Connection(config(server.url))
        conn.open()
        with pytest.raises(VLATimeoutError, match="within 0.5 s"):
            ask(conn)
        with pytest.raises(VLAConnectionError, match="closed"):
            conn.submit(b"")


def test_a_reply_dripped_in_fragments_is_bounded_by_the_total_deadline():
    async def drip(ws):
        async def fragments():
            for byte in pack({"actions": [[0.0] * 4]}):
                yield bytes([byte])
                await asyncio.sleep(0.1)

        await ws.send(fragments())

    with Loopback(metadata_then(drip)) as server:
        conn = Connection(config(server.url))
        conn.open()
        with pytest.raises(VLATimeoutError):
            ask(conn)


def test_a_server_that_stops_reading_cannot_block_our_send():
    async def deaf(ws, server):
        await ws.send(pack(META))
        await asyncio.sleep(1.5)

    with Loopback(deaf, max_size=None) as server:
        conn = Connection(config(server.url))
        conn.open()
        with pytest.raises(VLATimeoutError):  # 64 MB never fit the socket buffers
            conn.wait(conn.submit(b"\0" * (64 << 20)))


def test_a_dropped_connection_is_reopened_once_and_the_request_sent_again():
    async def flaky(ws, server):
        await ws.send(pack(META))
        message = await ws.recv()
        if server.connections == 1:
            await ws.close()  # hang up under the first request
            return
        server.requests.append(unpack(message))
        await ws.send(pack({"actions": [[0.0] * 4]}))
        await ws.wait_closed()

    with Loopback(flaky) as server:
        conn = Connection(config(server.url))
        conn.open()
        reply, _ = ask(conn, {"prompt": "again"})
        assert reply == {"actions": [[0.0] * 4]}
        assert server.connections == 2 and conn.opens == 2
        assert server.requests == [{"prompt": "again"}]


def test_a_connection_dropped_twice_is_our_error():
    async def hangs_up(ws, server):
        await ws.send(pack(META))
        await ws.recv()
        await ws.close()

    with Loopback(hangs_up) as server:
        conn = Connection(config(server.url))
        conn.open()
        with pytest.raises(VLAConnectionError, match="closed"):
            ask(conn)
        assert server.connections == 2


def test_changed_metadata_after_a_reconnect_is_our_error():
    async def changes(ws, server):
        await ws.send(pack({**META, "prefix_dim": 2 + server.connections}))
        await ws.recv()
        await ws.close()

    with Loopback(changes) as server:
        conn = Connection(config(server.url))
        conn.open()
        with pytest.raises(VLAProtocolError, match="same metadata"):
            ask(conn)


def test_a_server_error_frame_is_our_error_with_the_text_escaped():
    with Loopback(metadata_then("Traceback (most recent call last):\n\x1b]0;pwned\x07")) as server:
        conn = Connection(config(server.url))
        conn.open()
        with pytest.raises(VLAServerError) as caught:
            ask(conn)
        text = str(caught.value)
        assert "\x1b" not in text and "\x07" not in text and "\\x1b]0;pwned" in text


def test_a_redirect_is_not_followed_and_the_key_goes_nowhere_else(monkeypatch):
    monkeypatch.setenv("TEST_OPENPI_KEY", "sekrit")
    with Loopback(echo_policy()) as elsewhere:
        def redirect(connection, request, server):
            response = connection.respond(http.HTTPStatus.FOUND, "moved\n")
            response.headers["Location"] = f"{elsewhere.url}/"
            return response

        with Loopback(echo_policy(), process_request=redirect) as server:
            conn = Connection(config(server.url, api_key_env="TEST_OPENPI_KEY"))
            with pytest.raises(VLAConnectionError, match="redirect") as caught:
                conn.open()
            assert f"to {elsewhere.url}/" in str(caught.value)
        assert elsewhere.connections == 0


def test_the_api_key_goes_in_openpis_header():
    import os

    os.environ["TEST_OPENPI_KEY2"] = "k-123"
    try:
        with Loopback(echo_policy()) as server:
            Connection(config(server.url, api_key_env="TEST_OPENPI_KEY2")).open()
            assert server.headers[0]["Authorization"] == "Api-Key k-123"
    finally:
        del os.environ["TEST_OPENPI_KEY2"]


def test_http_503_is_retried_and_403_is_not():
    def busy_once(connection, request, server):
        server.tries = getattr(server, "tries", 0) + 1
        if server.tries == 1:
            return connection.respond(http.HTTPStatus.SERVICE_UNAVAILABLE, "loading\n")
        return None

    with Loopback(echo_policy(), process_request=busy_once) as server:
        assert Connection(config(server.url)).open() == META
        assert server.tries == 2

    def forbidden(connection, request, server):
        server.tries = getattr(server, "tries", 0) + 1
        return connection.respond(http.HTTPStatus.FORBIDDEN, "no\n")

    with Loopback(echo_policy(), process_request=forbidden) as server:
        with pytest.raises(VLAConnectionError, match="HTTP 403"):
            Connection(config(server.url)).open()
        assert server.tries == 1
