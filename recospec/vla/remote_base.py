"""``RemoteBasePolicy``: a policy server (openpi protocol) as the frozen base of residual RL.

It implements :class:`recospec.ports.BasePolicy` for a Fetch task env: ``act(obs)`` returns
the base action and the latent, from action chunks the server sends.

**Chunks.** Each query sends the camera images, the state and the prompt (and recospec's
episode keys, :mod:`.config`) and gets ``actions`` (steps x dims), decoded by the server's
:class:`~.codec.ActionCodec`. A chunk is used for ``[chunk] execute`` steps (0: until it runs
out), then the next query's chunk takes over. With ``pipeline`` on (the default), the next
query leaves ``lead + 1`` steps before the current chunk ends, with that step's observation,
and the env keeps stepping on the current chunk meanwhile; the reply's first ``lead + 1``
actions belong to steps already taken and are skipped, so the chunk is used in time with the
observation it was computed from. The first query of an episode waits (there is nothing to
execute yet). :meth:`timing` reports each round trip and how long the env waited for replies.

**Latent.** ``latent = [source, context]``: the *source* is the server's prefix
representation (reply key ``[latent] key``, default ``prefix``; a ``(tokens, P)`` array is
mean-pooled over tokens) when the server's metadata gives its size ``P`` under ``[latent]
size_key`` (default ``prefix_dim``); otherwise the fallback, a fixed embedding of the last
frame sent (the first image box-averaged to 8x8 RGB in [0, 1]: 192 values), or nothing when no
image is sent. The *context* is the same every step and always fresh: grip position (3),
finger openings (2), the base action being executed (4, Fetch's space), and the chunk's age
(steps since its query / its length). So ``latent_dim = P + 10``, ``192 + 10`` or ``10``; it is
fixed when the base connects, since the residual actor's input size is. A chunk keeps its
source until the next chunk: a VLA computes one prefix per query. A prefix sent by a server
whose metadata did not announce it is ignored (the latent's size could not follow it).
"""

from __future__ import annotations

import math
import statistics
import sys
import weakref
from collections import deque
from typing import Any

import numpy as np

from recospec.vla.config import ServerConfig, load
from recospec.vla.connection import Connection
from recospec.vla.errors import VLAConfigError, VLAProtocolError, excerpt
from recospec.vla.observation import FRAME_FEATURES, Cameras, frame_embedding, state_vector
from recospec.vla.packing import pack, unpack

CONTEXT = 10
MAX_SAMPLES = 100_000


def _plain(value: Any, depth: int = 0) -> Any:
    """JSON-like values (the reset info) for the episode key; numpy scalars become numbers."""
    if depth > 8:
        return None
    if isinstance(value, dict):
        return {str(k): _plain(v, depth + 1) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v, depth + 1) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist() if value.dtype.kind in "biuf" else None
    if isinstance(value, np.generic):
        return value.item()
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    return str(value)


def prefix_size(metadata: dict, key: str, limit: int) -> int | None:
    """The prefix representation's size the metadata announces, or None (fallback latent)."""
    if key not in metadata:
        return None
    value = metadata[key]
    if isinstance(value, np.generic):
        value = value.item()
    if type(value) is not int or not 1 <= value <= limit:
        raise VLAProtocolError(f"expected metadata {key} an integer in 1..{limit}, found "
                               f"{excerpt(repr(value), 60)}")
    return value


class RemoteBasePolicy:
    """The base policy a server computes (see the module docstring)."""

    def __init__(self, env: Any, config: ServerConfig, *, instruction: str | None = None,
                 connection: Connection | None = None):
        self.config = config
        self.env = env
        self.codec = config.action
        self._layout = env.obs_slices
        obs_cfg = config.observation
        self.prompt = obs_cfg.prompt or instruction or _instruction(env)
        self.cameras = Cameras(env, obs_cfg) if obs_cfg.images else None
        self._finalizer = weakref.finalize(self, _close_quietly, self.cameras)
        self.conn = connection or Connection(config)
        self.metadata = self.conn.open()
        try:
            self.prefix_dim = prefix_size(self.metadata, config.latent.size_key,
                                          config.latent.max_size)
        except Exception:
            self.conn.close()
            raise
        source = self.prefix_dim or (FRAME_FEATURES if self.cameras else 0)
        self.latent_dim = source + CONTEXT
        self._rtts: deque[float] = deque(maxlen=MAX_SAMPLES)
        self._infer_ms: deque[float] = deque(maxlen=MAX_SAMPLES)
        self.waited_s = 0.0
        self.steps = 0
        self.requests = 0
        self._closed = False
        self.reset()

    def __deepcopy__(self, memo) -> RemoteBasePolicy:
        # a handle on a connection, a worker thread and a GL context: copies share them
        # (gymnasium's RecordConstructorArgs deep-copies wrapper arguments that reach the base)
        return self

    def __copy__(self) -> RemoteBasePolicy:
        return self

    # ---- BasePolicy ------------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, info: dict | None = None) -> None:
        # a reply still in flight belongs to the last episode: collect it and drop it, so the
        # next reply answers the next request and its deadline is its own
        pending = getattr(self, "_pending", None)
        self._pending = None
        if pending is not None:
            self.conn.wait(pending[0])
        self._episode = {"seed": None if seed is None else int(seed), "info": _plain(info or {})}
        self._sent_episode = False
        self._t = 0
        self._chunk: np.ndarray | None = None
        self._source = np.zeros(self.latent_dim - CONTEXT, dtype=np.float32)

    def act(self, observation) -> tuple[np.ndarray, np.ndarray]:
        t = self._t
        if self._chunk is None or t >= self._end:
            if self._pending is not None:
                pending, t_query, source = self._pending
                self._pending = None
                self._install(self._collect(pending), t_query, t, source)
            else:
                payload, source = self._request(observation, t, 0)
                self._install(self._collect(self.conn.submit(payload)), t, t, source)
        action = self._chunk[self._offset + t - self._start]
        chunk_cfg = self.config.chunk
        if (chunk_cfg.pipeline and self._pending is None
                and t == max(self._start, self._end - chunk_cfg.lead - 1)):
            payload, source = self._request(observation, t, self._end - t)
            self._pending = (self.conn.submit(payload), t, source)
        age = (t - self._t_query) / len(self._chunk)
        obs = np.asarray(observation, dtype=np.float32).ravel()
        context = np.concatenate([obs[self._layout["grip_pos"]], obs[self._layout["fingers"]],
                                  action.astype(np.float32), np.float32([age])])
        self._t += 1
        self.steps += 1
        return action.astype(np.float32), np.concatenate([self._source, context])

    # ---- queries ---------------------------------------------------------------------------

    def _request(self, observation, t: int, delay: int) -> tuple[bytes, np.ndarray | None]:
        cfg = self.config.observation
        msg: dict[str, Any] = self.cameras.render() if self.cameras else {}
        first = next(iter(msg.values()), None)
        msg[cfg.state_key] = state_vector(observation, self._layout, cfg)
        msg["prompt"] = self.prompt
        if cfg.recospec_keys:
            msg["recospec/step"] = t
            msg["recospec/delay"] = delay
            if not self._sent_episode:
                msg["recospec/episode"] = self._episode
                self._sent_episode = True
        source = None if self.prefix_dim else (frame_embedding(first) if self.cameras else None)
        self.requests += 1
        return pack(msg), source

    def _collect(self, pending) -> dict[str, Any]:
        import time

        start = time.perf_counter()
        data, rtt = self.conn.wait(pending)
        self.waited_s += time.perf_counter() - start
        self._rtts.append(rtt)
        reply = unpack(data, "reply map")
        if not isinstance(reply, dict) or not all(isinstance(k, str) for k in reply):
            raise VLAProtocolError(f"expected a reply map with string keys from "
                                   f"{self.config.url}, found {type(reply).__name__}")
        timing = reply.get("server_timing")
        if isinstance(timing, dict):
            infer = timing.get("infer_ms")
            if isinstance(infer, (int, float)) and not isinstance(infer, bool) \
                    and math.isfinite(infer) and infer >= 0:
                self._infer_ms.append(float(infer))
        return reply

    def _install(self, reply: dict, t_query: int, t: int, source: np.ndarray | None) -> None:
        actions = reply.get("actions")
        if not isinstance(actions, np.ndarray):
            raise VLAProtocolError(f"expected an 'actions' array in the reply from "
                                   f"{self.config.url}, found {type(actions).__name__}")
        if actions.ndim == 1:
            actions = actions[None, :]
        if actions.ndim == 2 and actions.shape[0] > self.config.chunk.max_steps:
            raise VLAProtocolError(f"expected at most {self.config.chunk.max_steps} steps in a "
                                   f"chunk ([chunk] max_steps), found {actions.shape[0]}")
        chunk = self.codec.decode(actions)
        offset = t - t_query
        left = len(chunk) - offset
        if left < 1:
            raise VLAConfigError(f"expected chunks longer than the {offset} steps a pipelined "
                                 f"reply arrives after, found {len(chunk)} steps from "
                                 f"{self.config.url}: lower [chunk] lead or set pipeline = false")
        execute = self.config.chunk.execute
        self._chunk, self._offset, self._start, self._t_query = chunk, offset, t, t_query
        self._end = t + (min(execute, left) if execute else left)
        if self.prefix_dim:
            self._source = self._prefix(reply)
        elif source is not None:
            self._source = source

    def _prefix(self, reply: dict) -> np.ndarray:
        key, size = self.config.latent.key, self.prefix_dim
        value = reply.get(key)
        if not isinstance(value, np.ndarray) or value.dtype.kind not in "biuf":
            raise VLAProtocolError(f"expected a numeric {key!r} array in every reply (the "
                                   f"metadata announced {size} values), found "
                                   f"{type(value).__name__}")
        if value.ndim == 2 and value.shape[1] == size and value.shape[0] >= 1:
            value = value.astype(np.float64).mean(axis=0)
        if value.shape != (size,):
            raise VLAProtocolError(f"expected {key!r} of shape ({size},) or (tokens, {size}), "
                                   f"found {value.shape}")
        value = value.astype(np.float64)
        if not np.isfinite(value).all():
            raise VLAProtocolError(f"expected finite values in {key!r}, found NaN or infinity")
        return np.clip(value, -1e6, 1e6).astype(np.float32)

    # ---- reporting and closing -------------------------------------------------------------

    def timing(self) -> dict[str, Any]:
        """Requests sent, replies used, round trips (ms), the env's wait for replies per step
        (ms: the simulator's idle time), the server's own inference time, reconnects."""
        rtts = sorted(1000 * r for r in self._rtts)

        def q(p: float) -> float | None:
            return round(rtts[min(len(rtts) - 1, int(p * len(rtts)))], 3) if rtts else None

        return {"server": self.config.url, "requests": self.requests,
                "replies": len(self._rtts), "steps": self.steps,
                "rtt_ms_median": q(0.5), "rtt_ms_p95": q(0.95),
                "rtt_ms_mean": round(statistics.fmean(rtts), 3) if rtts else None,
                "wait_ms_per_step": round(1000 * self.waited_s / max(1, self.steps), 3),
                "server_infer_ms_median": (round(statistics.median(self._infer_ms), 3)
                                           if self._infer_ms else None),
                "reconnects": max(0, self.conn.opens - 1),
                "pipeline": self.config.chunk.pipeline}

    def summary(self) -> str:
        t = self.timing()
        rtt = ("no round trips" if t["rtt_ms_median"] is None else
               f"round trip median {t['rtt_ms_median']:.2f} ms (p95 {t['rtt_ms_p95']:.2f} ms)")
        return (f"recospec: openpi base {excerpt(t['server'], 120)}: {t['requests']} requests "
                f"over {t['steps']} steps, {rtt}, the env waited {t['wait_ms_per_step']:.2f} "
                "ms per step for replies")

    def close(self) -> None:
        """Close the connection and the renderer; print :meth:`summary` (``report``) once."""
        if self.config.report and self.requests and not self._closed:
            print(self.summary(), file=sys.stderr, flush=True)
        self._closed = True
        self.conn.close()
        self._finalizer()


def _close_quietly(cameras) -> None:
    if cameras is not None:
        cameras.close()


def _instruction(env: Any) -> str:
    from recospec.fetch.spec import task_decl

    return task_decl(env.task.name).instruction or ""


def make_base(target: str, env: Any) -> RemoteBasePolicy:
    """The factory ``--base openpi://HOST:PORT`` / ``--base FILE.toml`` names (called with the
    unwrapped task env by the trainer, the evaluation, the demo and the baseline)."""
    return RemoteBasePolicy(env, load(target))
