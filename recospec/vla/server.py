"""A loopback policy server of the openpi protocol, on ``websockets`` and :mod:`.packing`.

It behaves as openpi's ``WebsocketPolicyServer`` does on the wire: on connect it sends the
policy's metadata (a packed map); each binary message is unpacked, handed to the policy's
``infer(obs) -> dict``, and the dict is sent back packed, with ``server_timing`` (``infer_ms``)
added; a request that fails gets a text frame naming the error and the connection is closed
with code 1011. ``GET /healthz`` answers ``OK``. Unlike openpi's, it builds one policy per
connection (``factory()``), so a stateful policy such as the scripted one keeps one episode per
connection, and it caps incoming messages at ``max_size`` (openpi's accepts any size).

recospec uses it to serve :mod:`.scripted_server` and the tests use it as the real server end
of every loopback test; it is not meant to serve a VLA (openpi's ``scripts/serve_policy.py``
does that, docs/vla.md).
"""

from __future__ import annotations

import asyncio
import threading
import time
from collections.abc import Callable
from typing import Any, Protocol, Self

from recospec.vla.packing import pack, unpack

MAX_REQUEST_BYTES = 32 * 1024 * 1024


class ServedPolicy(Protocol):
    metadata: dict[str, Any]

    def infer(self, obs: dict[str, Any]) -> dict[str, Any]: ...


class PolicyServer:
    """Serve ``factory()`` policies on ``host:port`` (port 0: any free port)."""

    def __init__(self, factory: Callable[[], ServedPolicy], host: str = "127.0.0.1",
                 port: int = 0, max_size: int = MAX_REQUEST_BYTES):
        self.factory, self.host, self.port, self.max_size = factory, host, port, max_size
        self.connections = 0
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop: asyncio.Future | None = None
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()
        self._error: BaseException | None = None

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    async def _handler(self, websocket) -> None:
        from websockets.exceptions import ConnectionClosed

        self.connections += 1
        policy = self.factory()
        try:
            await websocket.send(pack(policy.metadata))
            while True:
                message = await websocket.recv()
                try:
                    obs = unpack(message, "request map")
                    if not isinstance(obs, dict):
                        raise TypeError(f"expected a request map, found {type(obs).__name__}")
                    start = time.monotonic()
                    reply = dict(policy.infer(obs))
                    reply["server_timing"] = {"infer_ms": 1000 * (time.monotonic() - start)}
                    data = pack(reply)
                except Exception as exc:  # noqa: BLE001  (any failure goes back to the client)
                    await websocket.send(f"error: {type(exc).__name__}: {exc}")
                    await websocket.close(code=1011, reason="request failed")
                    return
                await websocket.send(data)
        except ConnectionClosed:
            return

    @staticmethod
    def _health(connection, request):
        import http

        if request.path == "/healthz":
            return connection.respond(http.HTTPStatus.OK, "OK\n")
        return None

    async def _main(self) -> None:
        from websockets.asyncio.server import serve

        self._stop = asyncio.get_running_loop().create_future()
        async with serve(self._handler, self.host, self.port, compression=None,
                         max_size=self.max_size, process_request=self._health) as server:
            self.port = server.sockets[0].getsockname()[1]
            self._ready.set()
            await self._stop

    def serve_forever(self) -> None:
        """Serve in this thread until interrupted."""
        asyncio.run(self._main())

    def start(self) -> Self:
        """Serve on a daemon thread; returns once the port is bound."""

        def run():
            try:
                self._loop = asyncio.new_event_loop()
                self._loop.run_until_complete(self._main())
            except BaseException as exc:  # noqa: BLE001  (reported by start())
                self._error = exc
                self._ready.set()

        self._thread = threading.Thread(target=run, name="recospec-policy-server", daemon=True)
        self._thread.start()
        self._ready.wait(30)
        if self._error is not None:
            raise self._error
        return self

    def wait(self) -> None:
        """Block until the server thread ends (:meth:`stop` from elsewhere, or an error)."""
        while self._thread is not None and self._thread.is_alive():
            self._thread.join(0.5)

    def stop(self) -> None:
        if self._loop is not None and self._stop is not None:
            self._loop.call_soon_threadsafe(lambda: self._stop.done() or self._stop.set_result(None))
        if self._thread is not None:
            self._thread.join(10)

    def __enter__(self) -> Self:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()
