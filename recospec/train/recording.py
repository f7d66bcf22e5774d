"""Recording the ranking set: the base, the recovery and the hacks, rolled out in the Fetch scenes.

Every rollout starts from the same failure state (reset seed), lets the frozen base act every
step, and executes the behaviour's action (the base's own for ``base``). What a residual would
have had to add is recorded as the action: the executed residual ``clip(a - a_b, -scale,
scale)`` under the training scales (Eq. 1's beta * scale * a_r, saturated where the behaviour
overpowers the base), so penalties are charged as in training. Once the failure is solved, the
behaviour hands back to the base, as the dispatcher does at deployment (beta = 0), so what a
recovery does afterwards neither pays nor costs. Each trajectory is labelled by
the failure's own completion predicate on its last state (``placed(obj, target)``, or
``closed(lid)``), the spec's definition of a recovered failure. States keep only what the
rewards of every variant read; they are written as compressed ``.npz`` (float32 positions).
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from recospec.compiler.canonical import canonical_descriptor
from recospec.engine.closures import Grounder
from recospec.engine.requirements import Requirements
from recospec.errors import DescriptorError, UsageError
from recospec.lang import ir
from recospec.lang.specindex import load_task_spec
from recospec.reward.settle import compile_descriptor

VARIANTS = ("M2", "M3", "M4", "potential")
DEFAULT_HORIZON = 300


def record_failure(task: str, failure: str, out: Path, *, seeds: Iterable[int],
                   horizon: int | None = None, specs: Sequence[str] = (),
                   behaviours: Sequence[str] | None = None) -> list[Path]:
    """Roll out every behaviour from ``failure`` on each scene seed; write and list the traces."""
    from recospec.fetch.behaviours import hacks_for, make_behaviour
    from recospec.fetch.recovery import ScriptedRecovery
    from recospec.fetch.start_states import scripted_failure
    from recospec.ports import resolve_factory
    from recospec.train.residual import ResidualScales
    from recospec.train.trainer import DEFAULT_BASE, make_task_env

    spec = load_task_spec(task, specs)
    descriptor = canonical_descriptor(spec, task, failure)
    rewards = {v: compile_descriptor(spec, descriptor, variant=v) for v in VARIANTS}
    keys = _keys(r.requirements for r in rewards.values())
    scripted = scripted_failure(spec, task, failure)  # a spec-only failure: the stand-in's
    names = list(behaviours or ("base", "recovery", *hacks_for(scripted)))
    horizon = int(horizon or DEFAULT_HORIZON)
    env = make_task_env(task, horizon + 1, spec=spec)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    try:
        base = resolve_factory(DEFAULT_BASE)(env.unwrapped)
        scale = ResidualScales.for_space(env.action_space).array()
        low, high = env.action_space.low.astype(float), env.action_space.high.astype(float)
        for seed in seeds:
            env.reset(seed=seed, options={"failure": failure})
            try:
                rewards["M4"].reset(env.unwrapped.task_state())
            except DescriptorError:
                continue  # this scene does not show the failure: no rollout from it
            roles = rewards["M4"].bindings[0]
            judge = _recovered(spec, task, failure, roles)
            top = _target_top(spec.tasks[task], roles)
            for name in names:
                obs, info = env.reset(seed=seed, options={"failure": failure})
                base.reset(seed=seed, info=info)
                if name == "recovery":
                    actor = ScriptedRecovery(task, scripted, roles)
                    actor.reset(seed=seed, info=info)
                elif name != "base":
                    actor = make_behaviour(name, task, scripted, roles, top)
                    if hasattr(actor, "recovery"):
                        actor.recovery.reset(seed=seed, info=info)
                state = env.unwrapped.task_state()
                states, actions = [_subset(state, keys)], []
                solved = None  # the step the failure was solved: from then on the base acts
                for t in range(horizon):
                    a_b = np.asarray(base.act(obs)[0], dtype=float)
                    if solved is None and judge(state):
                        solved = t
                    if name == "base" or solved is not None:
                        a = a_b
                    elif name == "recovery":
                        a = np.asarray(actor.act(obs)[0], dtype=float)
                    else:
                        a = actor.act(state, obs)
                    a = np.clip(a, low, high)
                    obs, *_ = env.step(a.astype(np.float32))
                    state = env.unwrapped.task_state()
                    states.append(_subset(state, keys))
                    actions.append(np.clip(a - a_b, -scale, scale))
                meta = {"task": task, "failure": failure, "seed": int(seed), "behaviour": name,
                        "recovering": bool(judge(state)), "horizon": horizon,
                        "solved_at": solved,
                        "action": "executed residual clip(a - a_b, -scale, scale)",
                        "scale": scale.tolist(), "roles": roles}
                path = out / f"{failure}_{seed}_{name}.npz"
                _write(path, states, actions, meta)
                written.append(path)
    finally:
        env.close()
    if not written:
        raise UsageError(f"expected a scene that shows {failure} among the seeds, found none")
    return written


def _keys(requirements: Iterable[Requirements]) -> list[tuple]:
    keys: set[tuple] = set()
    for r in requirements:
        keys |= set(r.keys)
    return sorted(keys)


def _subset(state: dict, keys: list[tuple]) -> dict:
    out: dict = {}
    for key in keys:
        channel, *names = key
        table = state[channel]
        if len(names) == 1:
            out.setdefault(channel, {})[names[0]] = table[names[0]]
        else:
            a, b = names
            value = table[a][b] if a in table and b in table[a] else table[b][a]
            out.setdefault(channel, {}).setdefault(a, {})[b] = value
    return out


def _write(path: Path, states: list[dict], actions: list, meta: dict) -> None:
    arrays: dict[str, np.ndarray] = {}
    for channel, table in states[0].items():
        for name, value in table.items():
            if isinstance(value, dict):
                for other in value:
                    dtype = bool if channel == "contact" else np.float32
                    arrays[f"{channel}/{name}/{other}"] = np.array(
                        [s[channel][name][other] for s in states], dtype=dtype)
            else:
                arrays[f"{channel}/{name}"] = np.array([s[channel][name] for s in states],
                                                       dtype=np.float32)
    arrays["action"] = np.asarray(actions, dtype=np.float32)
    arrays["meta"] = np.array(json.dumps(meta, sort_keys=True))
    from recospec.train.safe_models import atomic_target

    # an exclusive temporary (random name, O_EXCL), fsynced, renamed: never through a link
    atomic_target(path, lambda tmp: np.savez_compressed(tmp, **arrays))


def _target_top(task: ir.TaskDecl, roles: dict) -> float:
    """The target's declared height (its opening is that far above the target's origin)."""
    name = roles.get("target") or "toolbox"
    for e in task.entities:
        if e.name == name:
            attrs = {a.name: a.value for a in e.attrs}
            return float(attrs.get("height", 0.0))
    return 0.5


def _recovered(spec: ir.Spec, task: str, failure: str, roles: dict):
    """The failure's own definition of recovered, grounded in the roles: placed or closed."""
    if failure == "unclosed_lid":
        expr = ir.Call(func="closed", args=(ir.Ref(name=roles["lid"]),))
    else:
        expr = ir.Call(func="placed", args=(ir.Ref(name=roles["obj"]), ir.Ref(name=roles["target"])))
    bound = Grounder(spec, spec.tasks[task]).bind(expr)

    def judge(state: dict) -> bool:
        from recospec.engine.state import make_view

        return bool(bound.fn(make_view(state, bound.reads.keys, False)))

    return judge
