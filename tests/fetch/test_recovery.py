"""Issue 5's "done means", per failure of every spec: reset into it, the detector names it, its
descriptor compiles, the compiled reward is finite on the trigger state, and a scripted recovery
solves it: the Q-score rises and the summed M4 reward over the recovery is positive.

"Over the recovery" is from the trigger until the Q-score first rises above its trigger value,
the moment the failure is solved (a dispatcher hands back to the base policy there). Summed over
a longer fixed horizon the reward of a correct recovery can end negative: after the release the
object leaves the gripper, so the ungated ``dist`` and ``grasp`` potentials fall back.
"""

from __future__ import annotations

import math

import gymnasium as gym
import pytest

import recospec
import recospec.fetch
from recospec.compiler.vocabulary import vocabulary
from recospec.fetch.detector import SimStateDetector
from recospec.fetch.failures import FAILURES
from recospec.fetch.recovery import ScriptedRecovery
from recospec.fetch.spec import task_decl, task_spec
from recospec.fetch.state import task_adapter
from recospec.gym import RecoRewardWrapper
from recospec.lang.labels import normalize_label
from recospec.ports import DetectorInput

CASES = [(task, failure, seed) for task in sorted(FAILURES) for failure in FAILURES[task]
         for seed in (0, 1)]
HORIZON = 140  # the slowest recovery (a can from the floor into the bin) solves in ~110 steps


@pytest.fixture(scope="module")
def wrapped():
    made = {task: gym.make(env_id, max_episode_steps=HORIZON)
            for task, env_id in recospec.fetch.ENV_IDS.items()}
    yield made
    for env in made.values():
        env.close()


def _named(task: str, label: str) -> str:
    return vocabulary(task_decl(task)).failures[normalize_label(label)]


@pytest.mark.parametrize(("task", "failure", "seed"), CASES)
def test_detect_compile_and_recover(wrapped, task, failure, seed):
    env = wrapped[task]
    _, info = env.reset(seed=seed, options={"failure": failure})
    trigger = env.unwrapped.task_state()
    descriptor = SimStateDetector(task, seed=seed).detect(
        DetectorInput(task, task_decl(task).instruction, state=trigger, info=info))
    assert descriptor is not None and _named(task, descriptor["failure"]) == failure

    spec = task_spec(task)
    result = recospec.check(spec, descriptor, trigger_state=trigger)
    assert result.accepted, result.rejection
    reward = recospec.compile_descriptor(spec, descriptor)
    reward.reset(trigger)
    bindings = reward.bindings[0]
    assert bindings.get("obj", bindings.get("lid")) == info["object"]
    assert math.isfinite(reward(trigger, None, trigger).total)

    recovery = ScriptedRecovery(task, failure, bindings)
    shaped = RecoRewardWrapper(env, reward, task_adapter(env.unwrapped.task), residual=None)
    obs, info = shaped.reset(seed=seed, options={"failure": failure})
    q0, total, solved = info["qscore"], 0.0, False
    for _ in range(HORIZON):
        obs, r, *_, info = shaped.step(recovery.act(obs)[0])
        assert math.isfinite(r)
        total += r
        if info["qscore"] > q0:
            solved = True
            break
    assert solved, f"{failure}: Q-score stayed at {q0}"
    assert total > 0.0
