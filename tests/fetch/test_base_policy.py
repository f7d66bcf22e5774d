"""The scripted base policies: the BasePolicy protocol, a soft action, nominal success, failure
injection that produces the catalog's failures, and no self-recovery from a failure state (its
weaknesses: tests/fetch/test_weakness.py)."""

from __future__ import annotations

import numpy as np
import pytest
from fetch_geometry import inside, lid_angle

from recospec.errors import UsageError
from recospec.fetch.base_policy import DEFAULT_RATES, ScriptedBasePolicy
from recospec.fetch.controllers import GRIP_COMMAND, MAX_SPEED, PHASES
from recospec.fetch.detector import SimStateDetector
from recospec.fetch.failures import FAILURES
from recospec.ports import BasePolicy

TASKS = sorted(FAILURES)
LATENT = {"sorting_vegetables": 50, "soda_can_disposal": 38, "toolbox_organization": 36}


def _rollout(env, policy, steps: int, seed: int, options=None, until=None):
    obs, info = env.reset(seed=seed, options=options)
    policy.reset(seed=seed, info=info)
    actions, latents, seen = [], [], []
    for _ in range(steps):
        action, latent = policy.act(obs)
        actions.append(action)
        latents.append(latent)
        seen.append(obs)
        obs, _, _, _, info = env.step(action)
        if until is not None and until(policy, info):
            break
    policy.observations = np.array(seen)
    return np.array(actions), np.array(latents), info


@pytest.mark.parametrize("task", TASKS)
def test_it_is_a_base_policy_with_a_fixed_latent(envs, task):
    policy = ScriptedBasePolicy(task, rates={})
    assert isinstance(policy, BasePolicy)
    assert policy.latent_dim == LATENT[task]
    actions, latents, _ = _rollout(envs[task], policy, 40, seed=0)
    assert latents.shape == (40, LATENT[task]) and np.isfinite(latents).all()
    phase = latents[:, 5:5 + len(PHASES)]
    assert (phase.sum(axis=1) == 1).all()  # one-hot
    obs, parts = policy.observations, envs[task].obs_slices
    first = next(iter(envs[task].task.objects))
    np.testing.assert_array_equal(latents[:, 0:3], obs[:, parts["grip_pos"]])
    np.testing.assert_allclose(latents[:, 29:32], obs[:, parts[f"{first}:pos"]]
                               - obs[:, parts["grip_pos"]])
    assert actions.dtype == np.float32 and actions.shape == (40, 4)


@pytest.mark.parametrize("task", TASKS)
def test_same_seed_and_observations_give_the_same_actions_and_latents(envs, task):
    first = _rollout(envs[task], ScriptedBasePolicy(task), 60, seed=4)
    second = _rollout(envs[task], ScriptedBasePolicy(task, seed=99), 60, seed=4)
    np.testing.assert_array_equal(first[0], second[0])
    np.testing.assert_array_equal(first[1], second[1])


@pytest.mark.parametrize("task", TASKS)
def test_its_commands_leave_the_residual_room(envs, task):
    actions, _, _ = _rollout(envs[task], ScriptedBasePolicy(task, rates={}), 120, seed=1)
    assert np.abs(actions[:, :3]).max() <= MAX_SPEED + 1e-6 < 1.0
    assert np.abs(actions[:, 3]).max() <= GRIP_COMMAND + 1e-6  # a sign (or a set opening)
    assert (actions[:, 3] < 0).any() and (actions[:, 3] > 0).any()  # it does close and open


def test_a_quarter_scaled_residual_moves_the_resting_base_and_flips_its_gripper(envs):
    env = envs["toolbox_organization"]
    policy = ScriptedBasePolicy("toolbox_organization", rates={})
    obs, info = env.reset(seed=0, options={"failure": "unclosed_lid"})
    policy.reset(seed=0, info=info)  # believes the task done: goes home and idles, fingers open
    for _ in range(40):
        obs, *_ = env.step(policy.act(obs)[0])
    home = obs[env.obs_slices["grip_pos"]].copy()
    residual = np.array([0.25, 0.0, 0.0, -0.25])
    for _ in range(40):
        obs, *_ = env.step(np.clip(policy.act(obs)[0] + residual, -1, 1))
    moved = obs[env.obs_slices["grip_pos"]] - home
    assert moved[0] > 0.025  # gain 8: 0.25 / 8 = 3.1 cm; a stiff gain-10 base allows 2.5 cm
    assert obs[env.obs_slices["fingers"]].max() < 0.01  # the base's "open" was overridden


@pytest.mark.parametrize("task", TASKS)
def test_nominal_rollouts_without_injection_solve_the_task(envs, task):
    env = envs[task]
    steps = {"sorting_vegetables": 600, "soda_can_disposal": 300, "toolbox_organization": 400}
    wins = [_rollout(env, ScriptedBasePolicy(task, rates={}), steps[task], seed=s,
                     until=lambda p, i: i["success"])[2]["success"] for s in (0, 1)]
    assert any(wins)


INJECTED = [(task, f) for task in TASKS for f in FAILURES[task]]


@pytest.mark.parametrize(("task", "failure"), INJECTED)
def test_injection_produces_that_failure_state(envs, task, failure):
    """The injected failure shows in the state (to the detector judging every object) within
    30 steps of happening; a closed-loop base may then go back for the object (and meet its
    weakness there), so the state is judged on each of those steps."""
    env = envs[task]
    policy = ScriptedBasePolicy(task, rates={failure: 1.0})
    judge = SimStateDetector(task, scope="all")
    seen: list[bool] = []

    def shown(p, info):
        if p.occurred():
            obj = p.occurred()[0].obj
            seen.append(any(f.failure == failure and (obj is None or f.obj == obj)
                            for f in judge.findings(env.task_state())))
        return any(seen) or len(seen) > 30

    _rollout(env, policy, 400, seed=0, until=shown)
    happened = policy.occurred()
    assert happened and happened[0].failure == failure
    assert any(seen)


def test_default_injection_rates_make_failures_happen(envs):
    env = envs["soda_can_disposal"]
    policy = ScriptedBasePolicy("soda_can_disposal")
    assert policy.rates == DEFAULT_RATES["soda_can_disposal"]
    seen = []
    for seed in range(4):
        _rollout(env, policy, 300, seed=seed, until=lambda p, i: bool(p.occurred()))
        seen += [i.failure for i in policy.occurred()]
    assert seen and set(seen) <= set(FAILURES["soda_can_disposal"])


def _still_failed(env, failure: str, info: dict) -> bool:
    if failure == "unclosed_lid":
        return abs(lid_angle(env)) > 0.1
    obj = info["object"]
    return not inside(env, obj, env.task.goals[obj])


@pytest.mark.parametrize(("task", "failure"), INJECTED)
def test_from_a_failure_state_it_goes_on_but_its_weakness_keeps_it_from_recovering(
        envs, task, failure):
    env = envs[task]
    _, _, info = _rollout(env, ScriptedBasePolicy(task, rates={}), 150, seed=0,
                          options={"failure": failure})
    assert not info["success"]
    assert _still_failed(env, failure, env.reset_info)


def test_bad_rates_are_usage_errors_naming_the_problem():
    with pytest.raises(UsageError, match="unknown failure 'nope'"):
        ScriptedBasePolicy("soda_can_disposal", rates={"nope": 0.1})
    with pytest.raises(UsageError, match="not a probability"):
        ScriptedBasePolicy("soda_can_disposal", rates={"fallen_can_on_table": 1.5})
    with pytest.raises(UsageError, match="sum to"):
        ScriptedBasePolicy("soda_can_disposal", rates={"fallen_can_on_table": 0.6,
                                                       "dropped_can_on_ground": 0.6})
    with pytest.raises(UsageError, match="expected a task"):
        ScriptedBasePolicy("bowl_stacking")
