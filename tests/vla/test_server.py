"""recospec's own openpi-protocol server: metadata first, one reply per request, and a bad
request answered with an error frame and a close, never a crash or an unbounded read."""

from __future__ import annotations

import urllib.request

import numpy as np
import pytest
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from recospec.vla.packing import pack, unpack
from recospec.vla.scripted_server import main
from recospec.vla.server import PolicyServer


class Doubler:
    def __init__(self):
        self.metadata = {"policy": "doubler"}

    def infer(self, obs):
        if "boom" in obs:
            raise RuntimeError("policy failed")
        return {"actions": np.asarray(obs["x"]) * 2}


@pytest.fixture
def server():
    with PolicyServer(Doubler, max_size=4096) as server:
        yield server


def test_metadata_then_replies_with_server_timing(server):
    with connect(server.url, compression=None) as ws:
        assert unpack(ws.recv()) == {"policy": "doubler"}
        ws.send(pack({"x": np.arange(3.0)}))
        reply = unpack(ws.recv())
        assert reply["actions"].tolist() == [0.0, 2.0, 4.0]
        assert reply["server_timing"]["infer_ms"] >= 0
    assert server.connections == 1


@pytest.mark.parametrize("request_", [b"\xc1", pack([1, 2]), pack({"boom": 1})])
def test_a_bad_request_gets_an_error_frame_and_a_close(server, request_):
    with connect(server.url, compression=None) as ws:
        ws.recv()
        ws.send(request_)
        assert ws.recv().startswith("error: ")
        with pytest.raises(ConnectionClosed) as closed:
            ws.recv()
        assert closed.value.rcvd.code == 1011


def test_an_oversized_request_is_refused_at_the_cap(server):
    with connect(server.url, compression=None) as ws:
        ws.recv()
        ws.send(b"\0" * 10_000)
        with pytest.raises(ConnectionClosed) as closed:
            ws.recv()
        assert closed.value.rcvd.code == 1009


def test_health_check(server):
    opener = urllib.request.build_opener(urllib.request.ProxyHandler({}))  # loopback: no proxy
    with opener.open(f"http://127.0.0.1:{server.port}/healthz", timeout=5) as reply:
        assert reply.status == 200 and reply.read() == b"OK\n"


def test_the_scripted_server_command_checks_its_arguments(capsys):
    assert main(["--chunk", "0"]) == 2
    assert "expected --chunk" in capsys.readouterr().err
