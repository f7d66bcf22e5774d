"""How much recovery a residual of bounded authority can buy at all: the ceiling of a setup.

A trained residual can do no better than the best residual, so before reading a training
result it helps to know what the best one achieves. This script runs, from the same failure
states ``recospec evaluate`` uses (env seed ``seed0 + i``), three controllers with no learning
in them, each behind the same deployment rule as the evaluation (the exact simulator-state
detector asked every ``--interval`` steps, ``recospec.train.dispatcher.Dispatcher``; beta = 1
while it reports the failure with enough confidence, else the base acts alone):

- ``base``: the frozen scripted base alone (M1; beta is always 0);
- ``oracle residual``: the residual that steers towards the hand-written recovery
  (``recospec.fetch.recovery.ScriptedRecovery``) as hard as Eq. 1 allows,
  ``a_r = clip((a_recovery - a_b) / scale, -1, 1)``, composed exactly as in training
  (``recospec.train.residual.compose_action``);
- ``recovery alone``: the hand-written recovery in place of the base while beta = 1
  (unbounded authority).

Run: ``python examples/residual_ceiling.py [--task soda_can_disposal] [--failure F ...]
[--trials 10] [--horizon 300] [--xyz-scale 0.25] [--gripper-scale 0.5]``. It prints a
Markdown table of success rate and mean Q-score per failure and controller.
"""

from __future__ import annotations

import argparse

import numpy as np

from recospec.fetch.detector import SimStateDetector
from recospec.fetch.recovery import ScriptedRecovery
from recospec.lang.specindex import load_task_spec
from recospec.ports import DetectorInput
from recospec.reward.metrics import TaskMetrics
from recospec.train.descriptors import compile_reward
from recospec.train.dispatcher import Dispatcher
from recospec.train.evaluation import failure_reset
from recospec.train.residual import ResidualScales, compose_action
from recospec.train.trainer import make_task_env, scripted_base

CONTROLLERS = ("base", "oracle residual", "recovery alone")


class _Switch:
    """What the dispatcher switches on: it only has to exist in the trained set."""

    def act(self, latent):  # pragma: no cover - the loop below composes the action itself
        raise NotImplementedError


def run_trial(env, spec, task: str, failure: str, controller: str, env_seed: int,
              horizon: int, scales: np.ndarray, metrics: TaskMetrics, interval: int,
              threshold: float) -> tuple[bool, float, int]:
    obs, info, env_seed = failure_reset(env, failure, env_seed)
    decl = spec.tasks[task]
    reward = compile_reward(spec, task, failure, "M4")
    reward.reset(env.unwrapped.task_state())  # settles the roles the recovery needs
    base = scripted_base(env.unwrapped)
    base.reset(seed=env_seed, info=info)
    recovery = ScriptedRecovery(task, failure, reward.bindings[0])
    detector = SimStateDetector(task, confusion=False, seed=env_seed)
    dispatcher = Dispatcher(decl, {failure: _Switch()}, threshold, interval)
    low, high = env.action_space.low.astype(np.float64), env.action_space.high.astype(np.float64)

    def ask():
        return detector.detect(DetectorInput(task, decl.instruction or "",
                                             state=env.unwrapped.task_state(), info=info))

    active = 0
    for t in range(horizon):
        a_b = np.asarray(base.act(obs)[0], dtype=np.float64)
        a_rec = np.asarray(recovery.act(obs)[0], dtype=np.float64)  # keeps its plan in step
        beta = dispatcher.step(t, ask).beta if controller != "base" else 0
        if not beta:
            action = a_b
        elif controller == "recovery alone":
            action = np.clip(a_rec, low, high)
        else:
            a_r = np.clip((a_rec - a_b) / np.maximum(scales, 1e-9), -1.0, 1.0)
            action = compose_action(a_b, a_r, 1, scales, low, high)
        active += beta
        obs, _, terminated, _, _ = env.step(action.astype(np.float32))
        if metrics.success(env.unwrapped.task_state()) or terminated:
            break
    state = env.unwrapped.task_state()
    return bool(metrics.success(state)), float(metrics.qscore(state)), active


def ceiling(task: str, failures: list[str], trials: int, horizon: int, xyz: float,
            gripper: float, seed0: int = 10_000, interval: int = 10) -> list[dict]:
    spec = load_task_spec(task)
    threshold = float(spec.tasks[task].min_confidence or 0.5)
    metrics = TaskMetrics(spec, task)
    env = make_task_env(task, horizon)
    scales = ResidualScales.for_space(env.action_space, xyz, gripper).array()
    rows = []
    for failure in failures:
        for controller in CONTROLLERS:
            results = [run_trial(env, spec, task, failure, controller, seed0 + i, horizon,
                                 scales, metrics, interval, threshold) for i in range(trials)]
            rows.append({"failure": failure, "controller": controller, "trials": trials,
                         "success": sum(r[0] for r in results) / trials,
                         "qscore": sum(r[1] for r in results) / trials,
                         "active": sum(r[2] for r in results) / trials})
    env.close()
    return rows


def markdown(rows: list[dict]) -> str:
    lines = ["| Failure | Controller | Trials | Success rate | Q-score | steps with beta = 1 |",
             "| --- | --- | --- | --- | --- | --- |"]
    lines += [f"| {r['failure']} | {r['controller']} | {r['trials']} | {r['success']:.2f} | "
              f"{r['qscore']:.2f} | {r['active']:.0f} |" for r in rows]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="soda_can_disposal")
    parser.add_argument("--failure", nargs="+",
                        default=["fallen_can_on_table", "can_held_not_released"])
    parser.add_argument("--trials", type=int, default=10)
    parser.add_argument("--horizon", type=int, default=300)
    parser.add_argument("--xyz-scale", type=float, default=0.25)
    parser.add_argument("--gripper-scale", type=float, default=0.5)
    parser.add_argument("--interval", type=int, default=10)
    args = parser.parse_args(argv)
    rows = ceiling(args.task, args.failure, args.trials, args.horizon, args.xyz_scale,
                   args.gripper_scale, interval=args.interval)
    print(f"{args.task}: residual scales xyz {args.xyz_scale}, gripper {args.gripper_scale}; "
          f"{args.trials} trials per failure and controller, horizon {args.horizon}\n")
    print(markdown(rows), end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
