"""``recospec demo``: one failure, detected, compiled and recovered, written to a folder.

The loop the paper describes, end to end on the simulator: reset a task env into a failure
state, let the detector (the VLM's stand-in) describe it, compile the descriptor against the
task's spec (the same compiler as ``recospec check``), then run the scripted recovery (or the
frozen base policy alone, ``policy="base"``) under the compiled M4 reward. Written files:

- ``frames.png``: a strip of evenly spaced rendered frames (offscreen), step and Q-score on each;
- ``trace.txt`` / ``trace.json``: the descriptor and the compile trace (roles settled by the
  trigger state, terms, gates, the reward formula, potentials at the trigger);
- ``rewards.csv``: per step the reward, each term's contribution, the Q-score and success.

The run goes on for all ``steps`` after the failure is solved (the Q-score rises), so the CSV
also shows what the compiled reward does after a release (docs/fetch.md, "Recovery").
"""

from __future__ import annotations

import csv
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from recospec.errors import UsageError
from recospec.fetch.failures import FAILURES

POLICIES = ("recovery", "base")


@dataclass
class DemoResult:
    out: Path
    files: dict[str, Path] = field(default_factory=dict)
    accepted: bool = False
    qscore_start: float = 0.0
    qscore_end: float = 0.0
    success: bool = False
    total_reward: float = 0.0
    steps: int = 0
    #: the step at which the Q-score first rose (the failure solved) and the reward summed to it
    solved_at: int | None = None
    reward_to_solve: float | None = None


def _plain(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    return x


def default_failure(task: str, spec=None) -> str:
    """The task's first failure in spec order (the shipped spec's, or ``spec``'s)."""
    from recospec.fetch.spec import task_decl

    decl = task_decl(task) if spec is None else spec.tasks[task]
    return decl.failures[0].name


def run_demo(task: str, failure: str | None = None, *, seed: int = 0,
             out: str | Path = "recospec-demo", steps: int = 120, policy: str = "recovery",
             frames: int = 8, size: tuple[int, int] = (320, 240),
             base: Callable | None = None, spec=None,
             save_trigger: str | Path | None = None) -> DemoResult:
    """Run the demo and write its files into ``out`` (created if needed).

    ``base`` is a base-policy factory (called with the unwrapped env, e.g. a remote base of
    recospec/vla/) for ``policy="base"``; default the scripted base. ``spec`` is a user's spec
    of the task (``--spec``): its failures, start blocks included, and its reward. The
    simulator-state detector knows only the shipped failures, so a failure of the spec alone
    is described by its canonical descriptor (the one ``recospec train`` compiles).
    ``save_trigger`` also writes the trigger state there as docs/state.md's JSON
    (``recospec.save_state``), for ``recospec check --trigger`` and ``recospec explain
    --trigger``; it is written even when no failure is seen or the descriptor is rejected,
    since that is when one wants to look at it.
    """
    if task not in FAILURES:
        raise UsageError(f"expected a task among {sorted(FAILURES)}, found {task!r}")
    from recospec.fetch.spec import task_spec

    spec = spec if spec is not None else task_spec(task)
    declared = [f.name for f in spec.tasks[task].failures]
    failure = failure or default_failure(task, spec)
    if failure not in declared:
        raise UsageError(f"expected a failure of {task} ({', '.join(declared)}), "
                         f"found {failure!r}")
    from recospec.fetch.start_states import scripted_failure

    scripted = scripted_failure(spec, task, failure)  # NoStartStateError when it has none
    if policy not in POLICIES:
        raise UsageError(f"expected a policy in {POLICIES}, found {policy!r}")
    if steps < 1 or frames < 1:
        raise UsageError(f"expected steps >= 1 and frames >= 1, found {steps} and {frames}")
    import gymnasium as gym

    import recospec.fetch  # noqa: F401  (registers the ids)
    from recospec.compiler.algorithm import check
    from recospec.compiler.canonical import canonical_descriptor
    from recospec.compiler.trace import accepted_lines, rejected_lines, trigger_lines
    from recospec.fetch.base_policy import ScriptedBasePolicy
    from recospec.fetch.detector import SimStateDetector
    from recospec.fetch.recovery import ScriptedRecovery
    from recospec.fetch.registration import ENV_IDS, spec_kwargs
    from recospec.fetch.state import task_adapter
    from recospec.gym.reward_wrapper import RecoRewardWrapper
    from recospec.ports import DetectorInput
    from recospec.reward.settle import settle

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    result = DemoResult(out=out)
    opened: list = []
    env = gym.make(ENV_IDS[task], render_mode="rgb_array", width=size[0], height=size[1],
                   max_episode_steps=steps, **spec_kwargs(spec))
    try:
        options = {"failure": failure}
        _, info = env.reset(seed=seed, options=options)
        trigger = env.unwrapped.task_state()
        if save_trigger is not None:
            from recospec.engine.state_json import save_state

            result.files["trigger"] = save_state(trigger, save_trigger)
        decl = spec.tasks[task]
        if scripted == failure:
            descriptor = SimStateDetector(task, seed=seed).detect(
                DetectorInput(task, decl.instruction, state=trigger, info=info))
            source = "the simulator-state detector"
        else:
            descriptor = canonical_descriptor(spec, task, failure)
            source = "the failure's canonical descriptor (the detector knows the shipped ones)"
        trace: dict[str, Any] = {"task": task, "failure_reset": failure, "seed": seed,
                                 "policy": policy, "descriptor": descriptor,
                                 "descriptor_source": source, "spec": str(spec.root)}
        lines = [f"reset       {task}, failure {failure}, seed {seed} (spec {spec.root})",
                 f"descriptor  {json.dumps(descriptor)}", f"            from {source}"]
        if descriptor is None:
            lines.append("detector    no failure seen")
            _write_trace(result, out, lines, trace)
            return result
        checked, reward = settle(spec, check(spec, descriptor), trigger)
        trace["check"] = checked.to_json()
        if not checked.accepted:
            lines += ["rejected", *rejected_lines(checked)]
            _write_trace(result, out, lines, trace)
            return result
        result.accepted = True
        lines += ["accepted", *accepted_lines(checked, full=True, spec=spec),
                  *trigger_lines(reward, trigger)]
        trace["bindings"] = reward.bindings
        trace["requirements"] = reward.requirements.to_json()
        trace["trigger_state"] = _plain(trigger)
        _write_trace(result, out, lines, trace)

        if policy == "recovery":
            actor = ScriptedRecovery(task, scripted, reward.bindings[0])
        else:
            actor = base(env.unwrapped) if base is not None else ScriptedBasePolicy(task, rates={})
            opened.append(actor)
        shaped = RecoRewardWrapper(env, reward, task_adapter(env.unwrapped.task), residual=None)
        obs, info = shaped.reset(seed=seed, options=options)
        actor.reset(seed=seed, info=info)
        result.qscore_start = result.qscore_end = float(info["qscore"])
        shots = set(np.linspace(0, steps, frames).round().astype(int).tolist())
        images = [(0, result.qscore_start, env.render())] if 0 in shots else []
        rows = []
        terms = [t.name for t in checked.plan.terms]
        for step in range(1, steps + 1):
            obs, r, terminated, truncated, info = shaped.step(actor.act(obs)[0])
            result.total_reward += float(r)
            result.qscore_end, result.success = float(info["qscore"]), bool(info["success"])
            if result.solved_at is None and result.qscore_end > result.qscore_start:
                result.solved_at, result.reward_to_solve = step, result.total_reward
            rows.append([step, f"{r:.6f}",
                         *(f"{info.get(f'reco/term/{t}/contribution', 0.0):.6f}" for t in terms),
                         f"{result.qscore_end:g}", int(result.success),
                         getattr(actor, "phase", "")])
            if step in shots:
                images.append((step, result.qscore_end, env.render()))
            result.steps = step
            if terminated or truncated:
                break
        with open(out / "rewards.csv", "w", newline="", encoding="utf-8") as fh:
            writer = csv.writer(fh)
            writer.writerow(["step", "reward", *terms, "qscore", "success", "phase"])
            writer.writerows(rows)
        result.files["rewards"] = out / "rewards.csv"
        result.files["frames"] = frame_strip(images, out / "frames.png")
    finally:
        for actor in opened:
            if callable(getattr(actor, "close", None)):
                actor.close()
        env.close()
    return result


def _write_trace(result: DemoResult, out: Path, lines: list[str], trace: dict) -> None:
    (out / "trace.txt").write_text("\n".join(lines) + "\n", encoding="utf-8")
    (out / "trace.json").write_text(json.dumps(_plain(trace), indent=2) + "\n", encoding="utf-8")
    result.files["trace"] = out / "trace.txt"
    result.files["trace_json"] = out / "trace.json"


def frame_strip(images: list[tuple[int, float, np.ndarray]], path: Path,
                columns: int = 4) -> Path:
    """A grid of frames (step, Q-score, HxWx3 uint8) as one PNG, each frame captioned."""
    from PIL import Image, ImageDraw

    h, w = images[0][2].shape[:2]
    columns = min(columns, len(images))
    rows = (len(images) + columns - 1) // columns
    sheet = Image.new("RGB", (columns * w, rows * h), (255, 255, 255))
    for i, (step, q, frame) in enumerate(images):
        tile = Image.fromarray(np.ascontiguousarray(frame, dtype=np.uint8))
        ImageDraw.Draw(tile).text((6, 4), f"step {step}  Q {q:.2f}", fill=(255, 255, 255))
        sheet.paste(tile, ((i % columns) * w, (i // columns) * h))
    sheet.save(path)
    return path
