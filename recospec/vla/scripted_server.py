"""The scripted Fetch base policy behind an openpi-protocol server: a VLA stand-in on the wire.

``python -m recospec.vla.scripted_server --port 8000`` serves
:class:`~recospec.fetch.base_policy.ScriptedBasePolicy` the way openpi serves pi0.5: one
WebSocket per client, metadata on connect, a chunk of actions per request. It lets
``recospec train/evaluate/demo/baseline --base openpi://127.0.0.1:8000`` run the whole remote
path on this machine with no weights, and it is the server of the loopback tests.

How it answers, per connection (one episode at a time, like one robot):

- **Task from the prompt.** The prompt must be one of the three tasks' instructions (from
  their specs; case and spacing ignored), as a multi-task VLA is conditioned on it.
- **State.** ``observation/state`` must be the env's whole flat observation (``state =
  "observation"``, the ``openpi://`` default); images are accepted and not looked at.
- **Episodes.** ``recospec/episode`` (seed and reset info) starts a new policy, which from a
  failure state believes its plan went past the failure, exactly as the local base does.
- **Chunks.** ``--chunk`` actions (default 8), the first from the observation, the rest
  open-loop along a predicted trajectory (the grip moves ``0.032 * a`` m per step, as measured
  in docs/fetch.md; fingers by the command, at most 2 cm a step; the objects stay put), as a
  VLA's chunk is open-loop. The policy's state before a predicted step is kept (at every step
  for an episode's first request, then where the client's stride says the next request will
  resume), so the next request, whose ``recospec/step`` says how many steps really passed,
  continues from the state at that step: the phase timers count real steps, however many
  actions the client executes.
- **Pipelined requests.** ``recospec/delay`` (sent by recospec's client) says how many steps
  will pass before the reply is used; those steps execute the previous chunk's actions. The
  reply repeats them (committed, as real-time chunking does) and plans from the state they
  lead to, so the policy never decides twice for the same step.
- **Latent.** ``prefix`` is the scripted base's latent at the observation, zero-padded to
  ``prefix_dim = 64`` (the same size for every task, as a VLA's is); ``--no-prefix`` leaves it
  out, so clients use their fallback latent.
"""

from __future__ import annotations

import argparse
import copy
import sys
from typing import Any

import numpy as np

PREFIX_DIM = 64
ARM_GAIN = 0.032  # metres per step per action unit (docs/fetch.md, "The base policy")
STEP_S = 0.04
FINGER_STEP = 0.02
FINGER_OPEN = 0.05


def _normal(text: str) -> str:
    return " ".join(text.split()).casefold()


def _tasks_by_prompt() -> dict[str, str]:
    from recospec.fetch.spec import task_decl
    from recospec.fetch.tasks import TASKS

    return {_normal(task_decl(t).instruction or t): t for t in TASKS}


def predict(obs: np.ndarray, action: np.ndarray, layout: dict[str, slice]) -> np.ndarray:
    """The next flat observation if ``action`` is executed (grip and fingers only)."""
    out = obs.copy()
    move = ARM_GAIN * np.asarray(action[:3], dtype=np.float64)
    out[layout["grip_pos"]] += move
    out[layout["grip_vel"]] = move / STEP_S
    fingers = out[layout["fingers"]]
    delta = float(np.clip(action[3], -FINGER_STEP, FINGER_STEP))
    new = np.clip(fingers + delta, 0.0, FINGER_OPEN)
    out[layout["fingers_vel"]] = (new - fingers) / STEP_S
    out[layout["fingers"]] = new
    return out


class ScriptedChunkPolicy:
    """One connection's policy (see the module docstring)."""

    def __init__(self, chunk: int = 8, prefix: bool = True, inject: bool = False):
        if not 1 <= chunk <= 1024:
            raise ValueError(f"expected a chunk of 1..1024 steps, found {chunk}")
        self.chunk, self.prefix, self.inject = int(chunk), bool(prefix), bool(inject)
        self.metadata: dict[str, Any] = {
            "policy": "recospec scripted Fetch base", "action_space": "eef_delta",
            "action_dim": 4, "action_horizon": self.chunk}
        if self.prefix:
            self.metadata["prefix_dim"] = PREFIX_DIM
        self._prompts = _tasks_by_prompt()
        self.task: str | None = None
        self.policy = None
        self._snapshots: dict[int, Any] = {}
        self._actions: tuple[int, list] | None = None
        self._prev_step: int | None = None
        self._layout: dict[str, slice] = {}

    def _start(self, task: str, episode: Any) -> None:
        from recospec.fetch.base_policy import ScriptedBasePolicy
        from recospec.fetch.observation import obs_layout
        from recospec.fetch.tasks import TASKS

        episode = episode if isinstance(episode, dict) else {}
        seed, info = episode.get("seed"), episode.get("info")
        self.task = task
        # the local base's defaults: no injection during recovery; --inject for M1 baselines
        self.policy = ScriptedBasePolicy(task, rates=None if self.inject else {})
        self.policy.reset(seed=seed if isinstance(seed, int) else None,
                          info=info if isinstance(info, dict) else None)
        self._layout = obs_layout(TASKS[task])
        self._snapshots = {}
        self._actions: tuple[int, list] | None = None
        self._prev_step = None

    def infer(self, obs: dict[str, Any]) -> dict[str, Any]:
        prompt = obs.get("prompt")
        task = self._prompts.get(_normal(prompt)) if isinstance(prompt, str) else None
        if task is None:
            raise ValueError(f"expected a prompt among the tasks' instructions "
                             f"{sorted(self._prompts)}, found {str(prompt)[:80]!r}")
        episode = obs.get("recospec/episode")
        step, delay = _count(obs.get("recospec/step")), _count(obs.get("recospec/delay")) or 0
        fresh = episode is not None or task != self.task or self.policy is None
        if fresh:
            self._start(task, episode)
        state = obs.get("observation/state")
        size = max(s.stop for s in self._layout.values())
        if not isinstance(state, np.ndarray) or state.shape != (size,):
            raise ValueError(f"expected observation/state of shape ({size},), the {task} env's "
                             f"flat observation, found "
                             f"{getattr(state, 'shape', type(state).__name__)}")
        o = state.astype(np.float64)
        if not np.isfinite(o).all():
            raise ValueError("expected a finite observation/state")
        committed: list[np.ndarray] = []
        if step is not None and not fresh:
            committed = self._resume(step, delay)
            for action in committed:
                o = predict(o, action, self._layout)
        first = step + len(committed) if step is not None else None
        # keep the policy's state where the next request will most likely resume (the
        # client's stride and delay so far), or at every step while they are not known
        stride = (step - self._prev_step if step is not None and self._prev_step is not None
                  and 0 < step - self._prev_step <= self.chunk else None)
        keep = None if stride is None else {step + stride, step + stride + delay}
        self._prev_step = step
        snapshots, actions, latent = {}, list(committed), None
        for i in range(self.chunk - len(committed)):
            if first is not None and (keep is None or first + i in keep):
                snapshots[first + i] = copy.deepcopy(self.policy)
            action, lat = self.policy.act(o)
            latent = lat if latent is None else latent
            actions.append(np.asarray(action, dtype=np.float32))
            o = predict(o, action, self._layout)
        if first is not None:
            snapshots[step + self.chunk] = self.policy
        self._snapshots, self._actions = snapshots, (step, actions)
        reply: dict[str, Any] = {"actions": np.stack(actions)}
        if self.prefix:
            pad = np.zeros(PREFIX_DIM, dtype=np.float32)
            if latent is not None:
                pad[: min(PREFIX_DIM, len(latent))] = np.asarray(latent, np.float32)[:PREFIX_DIM]
            reply["prefix"] = pad
        return reply

    def _resume(self, step: int, delay: int) -> list[np.ndarray]:
        """Restore the policy's state at ``step + delay`` from the last rollout; return the
        last chunk's actions the client executes meanwhile (committed), or none."""
        last_step, last = self._actions if self._actions else (None, [])
        resume = step + delay
        if (delay and last_step is not None and last_step <= step
                and resume - last_step <= len(last) and resume in self._snapshots):
            self.policy = self._snapshots[resume]
            return last[step - last_step: resume - last_step]
        if step in self._snapshots:
            self.policy = self._snapshots[step]
        return []


def _count(value: Any) -> int | None:
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool) and value >= 0:
        return int(value)
    return None


def serve(host: str = "127.0.0.1", port: int = 0, *, chunk: int = 8, prefix: bool = True,
          inject: bool = False):
    """A started :class:`~recospec.vla.server.PolicyServer` of the scripted policy."""
    from recospec.vla.server import PolicyServer

    return PolicyServer(lambda: ScriptedChunkPolicy(chunk, prefix, inject), host, port).start()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m recospec.vla.scripted_server",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=8000, help="0: any free port")
    parser.add_argument("--chunk", type=int, default=8, help="actions per reply")
    parser.add_argument("--no-prefix", action="store_true", help="send no prefix latent")
    parser.add_argument("--inject", action="store_true",
                        help="inject the base's failures at its default rates (M1 baselines)")
    args = parser.parse_args(argv)
    if not 1 <= args.chunk <= 1024 or not 0 <= args.port <= 65535:
        print("error: expected --chunk in 1..1024 and --port in 0..65535", file=sys.stderr)
        return 2
    server = serve(args.host, args.port, chunk=args.chunk, prefix=not args.no_prefix,
                   inject=args.inject)
    print(f"serving the scripted Fetch policy on openpi://{args.host}:{server.port} "
          f"(chunk {args.chunk}, prefix {'off' if args.no_prefix else PREFIX_DIM})", flush=True)
    try:
        server.wait()
    except KeyboardInterrupt:
        server.stop()
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
