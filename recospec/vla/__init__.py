"""A real VLA as the frozen base: the openpi policy-server protocol (docs/vla.md).

openpi (Physical Intelligence) serves pi0 / pi0.5 checkpoints, and several other projects serve
theirs, as a WebSocket endpoint: msgpack messages with numpy arrays, the server's metadata sent
on connect, each request a dict of ``observation/...`` images and state plus a ``prompt``, each
reply a dict with an ``actions`` chunk (steps x dims). This package speaks that protocol:

- :mod:`.packing`: the msgpack-numpy wire format, read without trusting it;
- :mod:`.config`: ``openpi://HOST:PORT`` or a per-server TOML file (codec, images, chunks);
- :mod:`.codec`: the server's actions to Fetch's ``[dx, dy, dz, gripper]``;
- :mod:`.connection`: connect with retries and a total deadline, one deadline per request;
- :mod:`.remote_base`: :class:`~.remote_base.RemoteBasePolicy`, the ``BasePolicy``;
- :mod:`.server` and :mod:`.scripted_server`: a loopback server of the same protocol, serving
  the scripted Fetch policy (tests, docs, and a way to try it all without weights).

Nothing here is imported by ``import recospec``; websockets and msgpack (the ``vla`` extra) are
imported only when a connection is made or a message is packed.
"""
