"""What ``--base`` names when it names a policy server: ``openpi://HOST:PORT`` or a TOML file.

``openpi://HOST:PORT`` is a server that speaks Fetch's own action space (``[dx, dy, dz,
gripper]``, as the scripted server of :mod:`.scripted_server` does, or a VLA fine-tuned on
Fetch data): every setting at its default below. Any other server is described by a small TOML
file (``--base pi05_libero.toml``); docs/vla.md has one per openpi checkpoint family. Every key
is checked (type, range, finite), an unknown key is an error naming the known ones, and the
file is read as a regular file of at most 64 KiB (never a FIFO or a device).

Top level: ``url`` (``ws://`` or ``wss://``; no credentials in it), ``api_key_env`` (a variable
whose value goes in openpi's ``Authorization: Api-Key`` header), ``connect_timeout_s`` (total
deadline for connecting, retries included), ``request_timeout_s`` (deadline of one round trip),
``max_message_mib`` (the largest message accepted), ``report`` (print the round-trip summary on
close). Tables: ``[observation]``, ``[chunk]``, ``[action]`` (:class:`~.codec.ActionCodec`) and
``[latent]``; :class:`ObservationConfig`, :class:`ChunkConfig` and :class:`LatentConfig` say
what each key means.
"""

from __future__ import annotations

import math
import os
import tomllib
import urllib.parse
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from recospec.vla.codec import ActionCodec
from recospec.vla.errors import VLAConfigError, excerpt

SCHEME = "openpi://"
MAX_FILE_BYTES = 64 * 1024
#: where a camera image may come from: the task's free scene camera, or a camera of the model
SCENE = "scene"
STATES = ("observation", "proprio")


def is_remote(base: str | None) -> bool:
    """Whether a ``--base`` value names a policy server (else it is ``module:callable``)."""
    return bool(base) and (base.startswith(SCHEME) or base.endswith(".toml"))


@dataclass(frozen=True)
class ObservationConfig:
    """What each request carries.

    - ``images``: request key -> camera: ``"scene"`` (the task's free camera, docs/fetch.md) or
      a camera of the Fetch model (``head_camera_rgb``, ``gripper_camera_rgb``, ...).
    - ``render_size`` ``[height, width]`` rendered, then resized with zero padding to
      ``image_size`` on the client, as openpi's own clients do (``resize_with_pad``).
    - ``state``: ``"observation"`` sends the env's whole flat observation, ``"proprio"`` the grip
      position and finger openings (5 values); ``state_size`` pads with zeros to that length.
    - ``prompt``: default the task's instruction from its spec.
    - ``recospec_keys``: also send ``recospec/step`` (the env step), ``recospec/delay`` (steps
      that pass before the reply is used, pipelining) and, on an episode's first request,
      ``recospec/episode`` (reset seed and info). openpi's policies ignore keys they do not
      read; the scripted server needs them to start from the failure belief.
    """

    images: tuple[tuple[str, str], ...] = (("observation/image", SCENE),
                                           ("observation/wrist_image", "gripper_camera_rgb"))
    image_size: tuple[int, int] = (224, 224)
    render_size: tuple[int, int] = (240, 320)
    state_key: str = "observation/state"
    state: str = "observation"
    state_size: int | None = None
    prompt: str | None = None
    recospec_keys: bool = True


@dataclass(frozen=True)
class ChunkConfig:
    """How chunks are executed.

    ``execute``: actions used from each chunk before the next query (0: as many as it holds,
    i.e. re-query when it runs out; k: re-query every k steps). ``pipeline``: send the next query
    ``lead`` steps before the current chunk ends (so ``lead + 1`` env steps run while it is in
    flight) and skip the actions for the steps that passed meanwhile; off, the env waits for
    every round trip. ``max_steps``: the longest chunk accepted.
    """

    execute: int = 0
    pipeline: bool = True
    lead: int = 1
    max_steps: int = 1024


@dataclass(frozen=True)
class LatentConfig:
    """Where the latent comes from: reply key ``key`` when the server's metadata gives its size
    under ``size_key`` (a server's prefix representation); else the fallback embedding
    (:mod:`.remote_base`)."""

    key: str = "prefix"
    size_key: str = "prefix_dim"
    max_size: int = 65536


@dataclass(frozen=True)
class ServerConfig:
    url: str
    source: str
    api_key_env: str | None = None
    connect_timeout_s: float = 30.0
    request_timeout_s: float = 10.0
    max_message_bytes: int = 8 * 1024 * 1024
    report: bool = True
    observation: ObservationConfig = field(default_factory=ObservationConfig)
    chunk: ChunkConfig = field(default_factory=ChunkConfig)
    action: ActionCodec = field(default_factory=ActionCodec)
    latent: LatentConfig = field(default_factory=LatentConfig)

    def api_key(self) -> str | None:
        return os.environ.get(self.api_key_env) or None if self.api_key_env else None


def check_url(url: Any, where: str) -> str:
    """A ``ws://`` / ``wss://`` URL with a host and a port and no credentials in it."""
    if not isinstance(url, str):
        raise VLAConfigError(f"expected {where} a ws:// URL, found {url!r}")
    parts = urllib.parse.urlsplit(url)
    try:
        port = parts.port
    except ValueError:
        port = None
    if parts.scheme not in ("ws", "wss") or not parts.hostname or port is None:
        raise VLAConfigError(f"expected {where} a ws://HOST:PORT or wss://HOST:PORT URL, "
                             f"found {excerpt(url, 120)!r}")
    if parts.username is not None or parts.password is not None:
        raise VLAConfigError(f"expected {where} a URL without credentials (set api_key_env "
                             "instead), found one with a user or password")
    return url


def from_url(target: str) -> ServerConfig:
    """``openpi://HOST:PORT`` -> the default config for that server."""
    rest = target[len(SCHEME):].rstrip("/")
    if not rest or "/" in rest or "?" in rest or "#" in rest:
        raise VLAConfigError(f"expected --base openpi://HOST:PORT, found {excerpt(target, 120)!r}")
    return ServerConfig(url=check_url(f"ws://{rest}", "--base"), source=target)


def _read_small(path: Path) -> bytes:
    """A regular file of at most MAX_FILE_BYTES (recospec.safeio: a FIFO is never waited on)."""
    from recospec import safeio

    try:
        return safeio.read_bytes(path, limit=MAX_FILE_BYTES, what="server file")
    except safeio.FileReadError as exc:
        raise VLAConfigError(str(exc)) from None


def load(target: str) -> ServerConfig:
    """The :class:`ServerConfig` a ``--base`` value names (no connection is made)."""
    if target.startswith(SCHEME):
        return from_url(target)
    path = Path(target)
    data = _read_small(path)
    try:
        doc = tomllib.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise VLAConfigError(f"expected a TOML server file {path}, found {excerpt(exc, 160)}") from None
    except RecursionError:  # tomllib recurses per nesting level; 64 KiB of "[[" is enough
        raise VLAConfigError(f"expected a TOML server file {path}, found nesting too deep to "
                             f"read") from None
    return parse(doc, source=target)


# ---- checking a parsed document --------------------------------------------------------------


class _Table:
    """One TOML table read key by key; ``done()`` names every key nobody asked for."""

    def __init__(self, doc: Any, name: str):
        if not isinstance(doc, dict):
            raise VLAConfigError(f"expected [{name}] to be a table, found {type(doc).__name__}")
        self.doc, self.name, self.seen = doc, name, set()

    def get(self, key: str, kind, default, check=None):
        self.seen.add(key)
        if key not in self.doc:
            return default
        value = self.doc[key]
        if kind is float and type(value) is int:
            value = float(value)
        if not isinstance(value, kind) or (kind in (int, float) and isinstance(value, bool)):
            raise VLAConfigError(f"expected {self.where(key)} of type {_kind(kind)}, found "
                                 f"{excerpt(repr(value), 80)}")
        if kind is float and not math.isfinite(value):
            raise VLAConfigError(f"expected {self.where(key)} finite, found {value!r}")
        if check is not None and not check(value):
            raise VLAConfigError(f"expected {self.where(key)} in range, found "
                                 f"{excerpt(repr(value), 80)}")
        return value

    def where(self, key: str) -> str:
        return key if self.name == "top level" else f"[{self.name}] {key}"

    def done(self) -> None:
        extra = sorted(set(self.doc) - self.seen)
        if extra:
            raise VLAConfigError(f"expected keys of {self.name} among {sorted(self.seen)}, found "
                                 f"{', '.join(excerpt(k, 40) for k in extra)}")


def _kind(kind) -> str:
    names = kind if isinstance(kind, tuple) else (kind,)
    return " or ".join(getattr(k, "__name__", str(k)) for k in names)


def _pair(value, name: str, low: int = 8, high: int = 2048) -> tuple[int, int]:
    if (not isinstance(value, list) or len(value) != 2
            or not all(type(v) is int and low <= v <= high for v in value)):
        raise VLAConfigError(f"expected {name} as [height, width] in {low}..{high}, found "
                             f"{excerpt(repr(value), 80)}")
    return int(value[0]), int(value[1])


def _observation(doc: Any) -> ObservationConfig:
    t, d = _Table(doc, "observation"), ObservationConfig()
    images = t.get("images", dict, None)
    if images is None:
        pairs = d.images
    else:
        if not all(isinstance(k, str) and isinstance(v, str) and k and v
                   for k, v in images.items()) or len(images) > 8:
            raise VLAConfigError("expected [observation] images as up to 8 \"key\" = \"camera\" "
                                 "strings")
        pairs = tuple(images.items())
    state = t.get("state", str, d.state, lambda s: s in STATES)
    out = ObservationConfig(
        images=pairs,
        image_size=_pair(t.get("image_size", list, list(d.image_size)), "[observation] image_size"),
        render_size=_pair(t.get("render_size", list, list(d.render_size)),
                          "[observation] render_size"),
        state_key=t.get("state_key", str, d.state_key, bool),
        state=state,
        state_size=t.get("state_size", int, d.state_size, lambda n: 1 <= n <= 4096),
        prompt=t.get("prompt", str, d.prompt, lambda s: 0 < len(s) <= 4096),
        recospec_keys=t.get("recospec_keys", bool, d.recospec_keys))
    t.done()
    return out


def _chunk(doc: Any) -> ChunkConfig:
    t, d = _Table(doc, "chunk"), ChunkConfig()
    out = ChunkConfig(execute=t.get("execute", int, d.execute, lambda n: 0 <= n <= 100_000),
                      pipeline=t.get("pipeline", bool, d.pipeline),
                      lead=t.get("lead", int, d.lead, lambda n: 0 <= n <= 1000),
                      max_steps=t.get("max_steps", int, d.max_steps, lambda n: 1 <= n <= 100_000))
    t.done()
    return out


def _action(doc: Any) -> ActionCodec:
    t, d = _Table(doc, "action"), ActionCodec()
    space = t.get("space", str, d.space)
    dims = t.get("dims", int, d.dims)
    position = t.get("position", list, list(d.position))
    scale = t.get("position_scale", (list, int, float), list(d.position_scale))
    if not isinstance(scale, list):
        scale = [scale] * 3
    codec = ActionCodec(space=space, dims=dims, position=tuple(position),
                        position_scale=tuple(scale), gripper=t.get("gripper", int, d.gripper),
                        gripper_scale=t.get("gripper_scale", float, d.gripper_scale),
                        gripper_offset=t.get("gripper_offset", float, d.gripper_offset))
    t.done()
    return codec


def _latent(doc: Any) -> LatentConfig:
    t, d = _Table(doc, "latent"), LatentConfig()
    out = LatentConfig(key=t.get("key", str, d.key, bool),
                       size_key=t.get("size_key", str, d.size_key, bool),
                       max_size=t.get("max_size", int, d.max_size, lambda n: 1 <= n <= 1 << 20))
    t.done()
    return out


def parse(doc: dict, source: str) -> ServerConfig:
    """A server file's parsed TOML -> :class:`ServerConfig` (every key checked)."""
    t = _Table(doc, "top level")
    env_name = t.get("api_key_env", str, None, lambda s: s.replace("_", "").isalnum())
    mib = t.get("max_message_mib", float, 8.0, lambda v: 0.001 <= v <= 1024)
    out = ServerConfig(
        url=check_url(t.get("url", str, None), "url in " + source),
        source=source,
        api_key_env=env_name,
        connect_timeout_s=t.get("connect_timeout_s", float, 30.0, lambda v: 0 < v <= 3600),
        request_timeout_s=t.get("request_timeout_s", float, 10.0, lambda v: 0 < v <= 3600),
        max_message_bytes=int(mib * 1024 * 1024),
        report=t.get("report", bool, True),
        observation=_observation(t.get("observation", dict, {})),
        chunk=_chunk(t.get("chunk", dict, {})),
        action=_action(t.get("action", dict, {})),
        latent=_latent(t.get("latent", dict, {})))
    t.done()
    return out
