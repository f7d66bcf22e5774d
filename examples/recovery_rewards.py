"""What the compiled M4 reward pays a scripted recovery: the table of docs/fetch.md.

For each failure of the three Fetch tasks and each seed, exactly the procedure of
tests/fetch/test_recovery.py: reset into the failure, let the simulator-state detector describe
it (confusion off), compile its descriptor, reset the reward on the trigger state and run the
hand-written recovery (:class:`recospec.fetch.ScriptedRecovery`) under
:class:`recospec.gym.RecoRewardWrapper` (M4, no action penalty). "Solved" is the Q-score rising
above its trigger value; the reward is summed up to that step and over the whole horizon.

Run: ``python examples/recovery_rewards.py [--seeds 0 1 2 3 4] [--horizon 150]``.
"""

from __future__ import annotations

import argparse

import gymnasium as gym

import recospec
import recospec.fetch
from recospec.fetch.detector import SimStateDetector
from recospec.fetch.failures import FAILURES
from recospec.fetch.recovery import ScriptedRecovery
from recospec.fetch.spec import task_decl, task_spec
from recospec.fetch.state import task_adapter
from recospec.gym import RecoRewardWrapper
from recospec.ports import DetectorInput


def run(task: str, failure: str, seed: int, env, horizon: int) -> tuple[int | None, float, float]:
    """(step the Q-score first rose, or None; reward up to it; reward over the horizon)."""
    _, info = env.reset(seed=seed, options={"failure": failure})
    trigger = env.unwrapped.task_state()
    descriptor = SimStateDetector(task, seed=seed).detect(
        DetectorInput(task, task_decl(task).instruction, state=trigger, info=info))
    reward = recospec.compile_descriptor(task_spec(task), descriptor)
    reward.reset(trigger)
    recovery = ScriptedRecovery(task, failure, reward.bindings[0])
    shaped = RecoRewardWrapper(env, reward, task_adapter(env.unwrapped.task), residual=None)
    obs, info = shaped.reset(seed=seed, options={"failure": failure})
    q0, total, solved, to_solve = info["qscore"], 0.0, None, 0.0
    for t in range(horizon):
        obs, r, *_, info = shaped.step(recovery.act(obs)[0])
        total += r
        if solved is None and info["qscore"] > q0:
            solved, to_solve = t + 1, total
    return solved, to_solve, total


def span(values) -> str:
    return f"{min(values):+.2f} to {max(values):+.2f}" if values else "-"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4])
    parser.add_argument("--horizon", type=int, default=150)
    args = parser.parse_args(argv)
    print(f"| failure | solved | steps to solve | reward to solve | reward over {args.horizon} "
          f"steps |\n| --- | --- | --- | --- | --- |")
    for task, env_id in recospec.fetch.ENV_IDS.items():
        env = gym.make(env_id, max_episode_steps=args.horizon)
        for failure in FAILURES[task]:
            runs = [run(task, failure, s, env, args.horizon) for s in args.seeds]
            solved = [r for r in runs if r[0] is not None]
            steps = [r[0] for r in solved]
            print(f"| {failure} | {len(solved)}/{len(runs)} | "
                  f"{f'{min(steps)}-{max(steps)}' if steps else '-'} | "
                  f"{span([r[1] for r in solved])} | {span([r[2] for r in runs])} |", flush=True)
        env.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
