"""Loopback servers for the openpi-client tests: well-behaved, slow, broken and hostile ones.

:class:`Loopback` runs a ``websockets`` server on 127.0.0.1 (a free port) in a thread, one
``handler(ws)`` coroutine per connection, optionally answering the HTTP handshake itself
(``process_request``: redirects, error statuses). :class:`Silent` accepts TCP connections and
never says a word. Messages are packed with recospec's packer (the openpi wire format,
tests/vla/test_packing.py). Nothing beyond loopback is ever contacted.
"""

from __future__ import annotations

import asyncio
import socket
import threading
from collections.abc import Callable
from typing import Any, Self

import numpy as np

from recospec.vla.packing import pack, unpack

META = {"policy": "test", "prefix_dim": 3}


class Loopback:
    def __init__(self, handler: Callable, process_request: Callable | None = None,
                 max_size: int | None = 2**24):
        self.handler, self.process_request, self.max_size = handler, process_request, max_size
        self.connections = 0
        self.headers: list[dict[str, str]] = []
        self.requests: list[dict[str, Any]] = []
        self.port = 0
        self._ready = threading.Event()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop: asyncio.Future | None = None

    @property
    def url(self) -> str:
        return f"ws://127.0.0.1:{self.port}"

    @property
    def base(self) -> str:
        return f"openpi://127.0.0.1:{self.port}"

    async def _handle(self, ws) -> None:
        from websockets.exceptions import ConnectionClosed

        self.connections += 1
        self.headers.append(dict(ws.request.headers.raw_items()))
        try:
            await self.handler(ws, self)
        except ConnectionClosed:
            pass

    def _process(self, connection, request):
        if self.process_request is None:
            return None
        return self.process_request(connection, request, self)

    async def _main(self) -> None:
        from websockets.asyncio.server import serve

        self._stop = asyncio.get_running_loop().create_future()
        async with serve(self._handle, "127.0.0.1", 0, compression=None, max_size=self.max_size,
                         process_request=self._process) as server:
            self.port = server.sockets[0].getsockname()[1]
            self._ready.set()
            await self._stop

    def __enter__(self) -> Self:
        def run():
            self._loop = asyncio.new_event_loop()
            self._loop.run_until_complete(self._main())

        self._thread = threading.Thread(target=run, daemon=True)
        self._thread.start()
        assert self._ready.wait(10)
        return self

    def __exit__(self, *exc) -> None:
        self._loop.call_soon_threadsafe(lambda: self._stop.done() or self._stop.set_result(None))
        self._thread.join(10)


class Silent:
    """Accepts TCP connections and never answers (a hung server, or not a WebSocket at all)."""

    def __init__(self, greeting: bytes = b""):
        self.greeting = greeting
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(8)
        self.port = self.sock.getsockname()[1]
        self.held: list[socket.socket] = []
        self._done = threading.Event()

    @property
    def url(self) -> str:
        return f"ws://127.0.0.1:{self.port}"

    def _accept(self) -> None:
        self.sock.settimeout(0.1)
        while not self._done.is_set():
            try:
                conn, _ = self.sock.accept()
            except OSError:
                continue
            if self.greeting:
                conn.sendall(self.greeting)
            self.held.append(conn)

    def __enter__(self) -> Self:
        self._thread = threading.Thread(target=self._accept, daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._done.set()
        self._thread.join(5)
        for conn in self.held:
            conn.close()
        self.sock.close()


def closed_port() -> int:
    """A port nothing listens on (bound, then released)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def chunk_reply(obs: dict, steps: int = 4, dims: int = 4, prefix: int | None = 3) -> dict:
    """A chunk whose action i at dimension 0 is ``(recospec/step + i) / 1000``: the step it is
    meant for, so a test can see which action ran at which step."""
    step = int(obs.get("recospec/step", 0))
    actions = np.zeros((steps, dims), dtype=np.float32)
    actions[:, 0] = (step + np.arange(steps)) / 1000.0
    actions[:, 3 % dims] = 0.2
    reply: dict[str, Any] = {"actions": actions}
    if prefix:
        reply["prefix"] = np.full(prefix, step, dtype=np.float32)
    return reply


def echo_policy(metadata: dict | None = None, steps: int = 4, dims: int = 4,
                prefix: int | None = 3) -> Callable:
    """A handler: metadata, then a :func:`chunk_reply` per request (recorded)."""

    async def handler(ws, server):
        await ws.send(pack(META if metadata is None else metadata))
        async for message in ws:
            obs = unpack(message)
            server.requests.append(obs)
            await ws.send(pack(chunk_reply(obs, steps, dims, prefix)))

    return handler


def metadata_then(*replies: Any, metadata: dict | None = None) -> Callable:
    """A handler: metadata, then for each request the next of ``replies`` (bytes sent as they
    are, str as a text frame, a coroutine function awaited with ``ws``)."""

    async def handler(ws, server):
        await ws.send(pack(META if metadata is None else metadata))
        for reply in replies:
            message = await ws.recv()
            server.requests.append(unpack(message))
            if callable(reply):
                await reply(ws)
            else:
                await ws.send(reply)
        await ws.wait_closed()

    return handler
