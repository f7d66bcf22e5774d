"""RecoRewardWrapper: the compiled reward in any env, checked against gymnasium's own checker."""

from __future__ import annotations

import ctypes.util
import os
import subprocess
import sys
import warnings

import numpy as np
import pytest

from recospec.errors import BindError, UsageError
from recospec.gym import MujocoAdapter, RecoRewardWrapper, fetch_mujoco_adapter, fetch_obs_adapter
from recospec.gym.fetch_adapters import fetch_goal

gym = pytest.importorskip("gymnasium")
from gymnasium.utils.env_checker import check_env

FETCH = ("FetchPickAndPlace-v4", "FetchPush-v4")


def actions(seed: int, n: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1, 1, (n, 4)).astype(np.float32)


@pytest.fixture(params=FETCH)
def env_id(request):
    return request.param


@pytest.fixture
def wrapped(env_id, fetch_make, compile_fetch):
    env = RecoRewardWrapper(fetch_make(env_id), compile_fetch(env_id), fetch_mujoco_adapter())
    yield env
    env.close()


def test_the_wrapped_fetch_envs_pass_gymnasiums_env_checker(wrapped):
    # The render modes are checked by recreating the env in "human" mode, which needs a screen;
    # rendering is compared frame by frame in test_rendering_is_the_wrapped_envs below.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(wrapped, skip_render_check=True)


def test_the_env_rebuilds_from_its_spec_with_its_own_reward(wrapped):
    rebuilt = wrapped.spec.make()
    assert isinstance(rebuilt, RecoRewardWrapper) and rebuilt.compiled is not wrapped.compiled
    assert rebuilt.compiled.fingerprint == wrapped.compiled.fingerprint
    rebuilt.reset(seed=0)
    wrapped.reset(seed=0)
    for a in actions(0, 5):  # its own normalizers: the same rewards as the original's
        assert rebuilt.step(a)[1] == wrapped.step(a)[1]
    rebuilt.close()


def test_the_returned_reward_is_the_info_total(wrapped):
    wrapped.reset(seed=1)
    for a in actions(1, 20):
        _, reward, _, _, info = wrapped.step(a)
        assert reward == info["reco/total"]
        parts = sum(info[k] for k in info if k.endswith("/contribution"))
        penalties = sum(info[k] for k in info if k.startswith("reco/penalty/"))
        assert reward == pytest.approx(parts - penalties, abs=1e-12)


def test_every_term_gate_and_penalty_is_in_info(wrapped):
    wrapped.reset(seed=2)
    _, _, _, _, info = wrapped.step(actions(2, 1)[0])
    for term in (t.component for t in wrapped.compiled.plan.terms):
        for part in ("delta", "gate", "contribution"):
            assert f"reco/term/{term}/{part}" in info
    for penalty in ("residual", "smoothness", "action_delta", "sign_flip"):
        assert f"reco/penalty/{penalty}" in info
    assert "reco/env_reward" in info and info["reco/active"] is True


def test_the_reward_equals_the_compiled_reward_on_the_adapters_states(env_id, wrapped, compile_fetch):
    """gymnasium-robotics' compute_reward invariant: the reward is a function of recorded data."""
    observer = fetch_mujoco_adapter()
    observer.bind(wrapped, wrapped.compiled.requirements)
    wrapped.reset(seed=3)
    states, rewards = [observer.state(wrapped)], []
    steps = actions(3, 30)
    for a in steps:
        rewards.append(wrapped.step(a)[1])
        states.append(observer.state(wrapped))
    offline = compile_fetch(env_id)
    offline.reset(states[0])
    replayed = [float(offline(s, a, s2).total) for s, a, s2 in zip(states, steps, states[1:])]
    assert replayed == rewards


def test_same_seed_and_actions_give_identical_rewards(env_id, fetch_make, compile_fetch):
    runs = []
    for _ in range(2):
        env = RecoRewardWrapper(fetch_make(env_id), compile_fetch(env_id), fetch_mujoco_adapter())
        env.reset(seed=4)
        runs.append([env.step(a)[1] for a in actions(4, 25)])
    assert runs[0] == runs[1]


def test_spaces_seeding_and_observations_are_the_wrapped_envs(env_id, fetch_make, compile_fetch):
    inner = fetch_make(env_id)
    plain = fetch_make(env_id)
    env = RecoRewardWrapper(inner, compile_fetch(env_id), fetch_mujoco_adapter())
    assert env.observation_space is inner.observation_space
    assert env.action_space is inner.action_space
    assert env.metadata == inner.metadata and env.render_mode == inner.render_mode
    a, _ = env.reset(seed=5)
    b, _ = plain.reset(seed=5)
    for x in actions(5, 5):
        a, *_, info = env.step(x)
        b, env_reward, *_ = plain.step(x)
        assert all(np.array_equal(a[k], b[k]) for k in b) and info["reco/env_reward"] == env_reward


def test_the_observation_adapter_drives_the_wrapper_too(fetch_make, compile_fetch):
    env = RecoRewardWrapper(
        fetch_make("FetchPickAndPlace-v4"), compile_fetch("FetchPickAndPlace-v4"), fetch_obs_adapter()
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(env, skip_render_check=True)


def test_manual_trigger_waits_with_reward_zero(fetch_make, compile_fetch):
    env_id = "FetchPickAndPlace-v4"
    env = RecoRewardWrapper(fetch_make(env_id), compile_fetch(env_id), fetch_mujoco_adapter(),
                            trigger="manual")
    _, info = env.reset(seed=6)
    assert info["reco/active"] is False
    steps = actions(6, 6)
    before = [env.step(a) for a in steps[:3]]
    assert all(r == 0.0 and not info["reco/active"] and "reco/total" not in info
               for _, r, _, _, info in before)
    states = [env.state]
    env.trigger()
    after = []
    for a in steps[3:]:
        after.append(env.step(a)[1])
        states.append(env.state)
    offline = compile_fetch(env_id)
    offline.reset(states[0])
    assert [float(offline(s, a, s2).total) for s, a, s2 in zip(states, steps[3:], states[1:])] == after


def test_residual_none_turns_the_action_penalties_off(fetch_make, compile_fetch):
    env_id = "FetchPickAndPlace-v4"
    env = RecoRewardWrapper(fetch_make(env_id), compile_fetch(env_id), fetch_mujoco_adapter(),
                            residual=None)
    env.reset(seed=7)
    _, reward, _, _, info = env.step(actions(7, 1)[0])
    assert not any(k.startswith("reco/penalty/") for k in info)
    assert reward == pytest.approx(sum(info[k] for k in info if k.endswith("/contribution")))


def test_a_misnamed_entity_gives_the_named_error_not_a_key_error(fetch_make, compile_fetch):
    env_id = "FetchPickAndPlace-v4"
    adapter = MujocoAdapter(
        {"gripper": ("site", "robot0:grip"), "block": ("body", "object1"), "goal": fetch_goal},
        fingers=("robot0:l_gripper_finger_link", "robot0:r_gripper_finger_link"),
    )
    with pytest.raises(BindError) as err:
        RecoRewardWrapper(fetch_make(env_id), compile_fetch(env_id), adapter)
    assert "entity 'block'" in str(err.value) and "object0" in str(err.value)


def test_usage_errors(fetch_make, compile_fetch):
    env_id = "FetchPickAndPlace-v4"
    with pytest.raises(UsageError, match="trigger"):
        RecoRewardWrapper(fetch_make(env_id), compile_fetch(env_id), fetch_mujoco_adapter(),
                          trigger="sometimes")
    with pytest.raises(UsageError, match="CompiledReward"):
        RecoRewardWrapper(fetch_make(env_id), lambda s, a, n: 0.0, fetch_mujoco_adapter())
    env = RecoRewardWrapper(fetch_make(env_id), compile_fetch(env_id), fetch_mujoco_adapter())
    with pytest.raises(UsageError, match="reset"):
        env.step(actions(0, 1)[0])
    with pytest.raises(UsageError, match="reset"):
        env.trigger()


RENDER_SCRIPT = """
import numpy as np, gymnasium as gym, gymnasium_robotics
from recospec.reward.settle import compile_descriptor
from recospec.lang.loader import load_spec
from recospec.gym import RecoRewardWrapper, fetch_mujoco_adapter
gym.register_envs(gymnasium_robotics)
spec = load_spec({spec!r})
make = lambda: gym.make("FetchPickAndPlace-v4", render_mode="rgb_array", width=64, height=64)
wrapped = RecoRewardWrapper(make(), compile_descriptor(spec, {descriptor!r}), fetch_mujoco_adapter())
plain = make()
wrapped.reset(seed=8); plain.reset(seed=8)
a = np.full(4, 0.5, dtype=np.float32)
wrapped.step(a); plain.step(a)
x, y = wrapped.render(), plain.render()
assert x.shape == (64, 64, 3) and np.array_equal(x, y), "frames differ"
print("frames equal")
"""


@pytest.mark.skipif(ctypes.util.find_library("OSMesa") is None, reason="needs libOSMesa to render")
def test_rendering_is_the_wrapped_envs(fetch_descriptor):
    spec, descriptor = fetch_descriptor("FetchPickAndPlace-v4")
    script = RENDER_SCRIPT.format(spec=str(spec), descriptor=descriptor)
    env = {**os.environ, "MUJOCO_GL": "osmesa", "PYOPENGL_PLATFORM": "osmesa"}
    done = subprocess.run([sys.executable, "-c", script], check=False, env=env, capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0 and "frames equal" in done.stdout, done.stderr[-2000:]


def test_info_total_gives_the_same_rewards_and_keeps_the_breakdown_one_call_away(
        fetch_make, compile_fetch):
    env_id = "FetchPickAndPlace-v4"
    full = RecoRewardWrapper(fetch_make(env_id), compile_fetch(env_id), fetch_mujoco_adapter())
    lean = RecoRewardWrapper(fetch_make(env_id), compile_fetch(env_id), fetch_mujoco_adapter(),
                             info="total")
    assert lean.last_output is None
    full.reset(seed=5)
    lean.reset(seed=5)
    for a in actions(5, 15):
        _, r_full, _, _, info_full = full.step(a)
        _, r_lean, _, _, info_lean = lean.step(a)
        assert r_lean == r_full
        assert not any(k.startswith(("reco/term/", "reco/penalty/")) for k in info_lean)
        assert info_lean["reco/total"] == r_lean and "reco/env_reward" in info_lean
        assert info_lean["reco/stage"] == info_full["reco/stage"]
        assert lean.last_output.as_info() == {k: v for k, v in info_full.items()
                                              if k.startswith("reco/") and k not in (
                                                  "reco/env_reward", "reco/active")}
    with pytest.raises(UsageError, match="info"):
        RecoRewardWrapper(fetch_make(env_id), compile_fetch(env_id), fetch_mujoco_adapter(),
                          info="everything")
