"""RecoRewardVectorWrapper: a vector env of N copies gives the rewards of N single envs."""

from __future__ import annotations

import numpy as np
import pytest

from recospec.errors import UsageError
from recospec.gym import (
    RecoRewardVectorWrapper,
    RecoRewardWrapper,
    fetch_mujoco_adapter,
    fetch_obs_adapter,
)

gym = pytest.importorskip("gymnasium")
ENV = "FetchPickAndPlace-v4"
SEEDS = [10, 11, 12]
ADAPTERS = {"mujoco": fetch_mujoco_adapter, "obs": fetch_obs_adapter}


def actions(steps: int, n: int) -> np.ndarray:
    return np.random.default_rng(0).uniform(-1, 1, (steps, n, 4)).astype(np.float32)


def run_vector(venv, steps, disabled=False):
    venv.reset(seed=SEEDS)
    rewards, infos = [], []
    for a in steps:
        _, r, terminated, truncated, info = venv.step(a)
        rewards.append(r)
        infos.append(info)
        if disabled and (terminated | truncated).any():
            venv.reset(options={"reset_mask": terminated | truncated})
    return np.array(rewards), infos


def run_singles(make_single, steps, next_step_autoreset: bool) -> np.ndarray:
    """Each copy alone; an ended episode resets before the next action (costing that action
    and giving reward 0 under NEXT_STEP autoreset, as the vector env does)."""
    out = np.zeros(steps.shape[:2])
    for i, seed in enumerate(SEEDS):
        env = make_single(i)
        env.reset(seed=seed)
        ended = False
        for t, a in enumerate(steps[:, i]):
            if ended:
                env.reset()
                ended = False
                if next_step_autoreset:
                    continue
            _, out[t, i], terminated, truncated, _ = env.step(a)
            ended = terminated or truncated
    return out


@pytest.mark.parametrize("adapter", sorted(ADAPTERS))
def test_n_copies_give_the_rewards_of_n_single_envs_across_an_episode_end(
    adapter, fetch_make, compile_fetch
):
    steps = actions(55, len(SEEDS))  # Fetch episodes end at 50 steps: one autoreset inside
    venv = gym.make_vec(ENV, num_envs=len(SEEDS), vectorization_mode="sync")
    vector, infos = run_vector(RecoRewardVectorWrapper(venv, compile_fetch(ENV), ADAPTERS[adapter]()), steps)
    singles = run_singles(
        lambda i: RecoRewardWrapper(fetch_make(ENV), compile_fetch(ENV), ADAPTERS[adapter]()),
        steps, next_step_autoreset=True,
    )
    assert np.array_equal(vector, singles)
    assert np.array_equal(infos[50]["_reco/total"], [False] * 3) and infos[51]["_reco/total"].all()
    assert infos[0]["reco/term/place/gate"].shape == (3,)


def staggered(mode: str, fetch_make):
    """Sub-envs whose episodes end at different steps (5, 7, 9), so resets are row by row."""
    return gym.vector.SyncVectorEnv(
        [lambda k=k: fetch_make(ENV, max_episode_steps=k) for k in (5, 7, 9)], autoreset_mode=mode
    )


CASES = [("NextStep", "mujoco"), ("NextStep", "obs"), ("SameStep", "obs"), ("Disabled", "mujoco"),
         ("Disabled", "obs")]


@pytest.mark.parametrize("mode, adapter", CASES)
def test_row_by_row_resets_match_single_envs(mode, adapter, fetch_make, compile_fetch):
    steps = actions(22, len(SEEDS))
    venv = RecoRewardVectorWrapper(
        staggered(mode, fetch_make), compile_fetch(ENV), ADAPTERS[adapter](), residual=None
    )
    vector, _ = run_vector(venv, steps, disabled=mode == "Disabled")
    singles = run_singles(
        lambda i: RecoRewardWrapper(fetch_make(ENV, max_episode_steps=(5, 7, 9)[i]),
                                    compile_fetch(ENV), ADAPTERS[adapter](), residual=None),
        steps, next_step_autoreset=mode == "NextStep",
    )
    assert np.array_equal(vector, singles)


def test_row_by_row_resets_keep_the_other_rows_action_history(fetch_make, compile_fetch):
    steps = actions(12, len(SEEDS))
    venv = RecoRewardVectorWrapper(staggered("NextStep", fetch_make), compile_fetch(ENV),
                                   fetch_obs_adapter())
    vector, _ = run_vector(venv, steps)
    singles = run_singles(
        lambda i: RecoRewardWrapper(fetch_make(ENV, max_episode_steps=(5, 7, 9)[i]),
                                    compile_fetch(ENV), fetch_obs_adapter()),
        steps, next_step_autoreset=True,
    )
    assert np.array_equal(vector, singles)


def test_an_async_vector_env_works_through_observations(compile_fetch):
    venv = gym.make_vec(ENV, num_envs=2, vectorization_mode="async")
    try:
        wrapped = RecoRewardVectorWrapper(venv, compile_fetch(ENV), fetch_obs_adapter())
        wrapped.reset(seed=[0, 1])
        _, rewards, *_, info = wrapped.step(actions(1, 2)[0])
        assert rewards.shape == (2,) and np.array_equal(rewards, info["reco/total"])
    finally:
        venv.close()


def test_a_simulator_adapter_needs_sub_envs_in_this_process(compile_fetch, fetch_make):
    venv = gym.make_vec(ENV, num_envs=2, vectorization_mode="async")
    try:
        with pytest.raises(UsageError, match="SyncVectorEnv"):
            RecoRewardVectorWrapper(venv, compile_fetch(ENV), fetch_mujoco_adapter())
    finally:
        venv.close()
    with pytest.raises(UsageError, match="SAME_STEP"):
        RecoRewardVectorWrapper(staggered("SameStep", fetch_make), compile_fetch(ENV),
                                fetch_mujoco_adapter())


def test_step_before_reset_is_a_usage_error(fetch_make, compile_fetch):
    venv = RecoRewardVectorWrapper(staggered("NextStep", fetch_make), compile_fetch(ENV),
                                   fetch_obs_adapter())
    with pytest.raises(UsageError, match="reset"):
        venv.step(actions(1, 3)[0])


def test_info_total_gives_the_same_rewards_without_the_term_arrays(fetch_make, compile_fetch):
    def make(info):
        venv = gym.make_vec(ENV, num_envs=len(SEEDS), vectorization_mode="sync")
        return RecoRewardVectorWrapper(venv, compile_fetch(ENV), fetch_obs_adapter(), info=info)

    steps = actions(12, len(SEEDS))
    full, full_infos = run_vector(make("terms"), steps)
    lean_env = make("total")
    lean, lean_infos = run_vector(lean_env, steps)
    np.testing.assert_array_equal(full, lean)
    for a, b in zip(full_infos, lean_infos):
        assert not any(k.startswith(("reco/term/", "reco/penalty/")) for k in b)
        np.testing.assert_array_equal(a["reco/total"], b["reco/total"])
    assert lean_env.last_output is not None
    with pytest.raises(UsageError, match="info"):
        make("everything")
