"""ResidualRecoveryEnv: failure-state resets, Dict observations, Eq. 1 actions, penalties wired."""

import numpy as np
import pytest
from train_helpers import HoverPolicy

import recospec
from recospec.errors import UsageError
from recospec.reward.metrics import TaskMetrics
from recospec.train.descriptors import canonical_descriptor, compile_reward
from recospec.train.env import ResidualRecoveryEnv
from recospec.train.residual import ResidualScales
from recospec.train.trainer import make_task_env

SPEC = recospec.load_spec("specs/soda_can_disposal.reco")
TASK = "soda_can_disposal"


def make(failure="fallen_can_on_table", variant="M4", steps=20, base=None):
    reward = compile_reward(SPEC, TASK, failure, variant)
    env = ResidualRecoveryEnv(make_task_env(TASK, steps), base or HoverPolicy(), reward,
                              failure=failure, metrics=TaskMetrics(SPEC, TASK))
    return env, reward


def test_canonical_descriptor_is_accepted_for_every_failure_and_variant():
    for failure in SPEC.tasks[TASK].failures:
        desc = canonical_descriptor(SPEC, TASK, failure.name)
        assert desc["failure"] == failure.name and desc["stage"] == failure.stages[0].name
        for variant in ("M2", "M3", "M4", "potential"):
            assert compile_reward(SPEC, TASK, failure.name, variant).plan.terms


@pytest.mark.parametrize("failure", ["fallen_can_on_table", "can_held_not_released"])
def test_episodes_start_from_the_failure_state(failure):
    env, _ = make(failure)
    base = env.base
    obs, info = env.reset(seed=3)
    assert info["failure"] == failure
    assert base.resets == 1
    assert set(obs) == {"latent", "state"}
    assert env.observation_space.contains(obs)
    # the latent is the base's, the state the simulator's observation
    np.testing.assert_array_equal(obs["latent"], obs["state"][:8])


def test_action_is_eq1_and_penalties_read_the_executed_residual():
    env, reward = make()
    env.reset(seed=1)
    rng = np.random.default_rng(0)
    prev = np.zeros(4)
    scale = env.scales.array()
    for _ in range(5):
        a_r = rng.uniform(-2, 2, 4)  # outside [-1, 1]: clipped before it is scaled and penalized
        _, r, _, _, info = env.step(a_r)
        clipped = scale * np.clip(a_r, -1, 1)  # beta * scale * a_r: what Eq. 1 adds to a_b
        assert info["reco/penalty/residual"] == pytest.approx(reward.penalties.lambda1 * np.sum(clipped**2))
        assert info["reco/penalty/smoothness"] == pytest.approx(
            reward.penalties.lambda2 * np.sum((clipped - prev) ** 2))
        assert info["reco/penalty/action_delta"] == pytest.approx(
            reward.penalties.action_delta * np.sum(np.abs(clipped - prev)))
        assert info["reco/penalty/sign_flip"] == pytest.approx(
            reward.penalties.sign_flip * np.sum(clipped * prev < 0))
        terms = sum(v for k, v in info.items() if k.endswith("/contribution"))
        penalties = sum(v for k, v in info.items() if k.startswith("reco/penalty/"))
        assert r == pytest.approx(terms + info.get("reco/stage_reward", 0.0) - penalties)
        assert penalties > 0
        prev = clipped


def test_the_composed_action_reaches_the_env():
    env, _ = make()
    env.reset(seed=2)
    sent = []
    inner_step = env.inner.env.step

    def spy(action):
        sent.append(np.array(action))
        return inner_step(action)

    env.inner.env.step = spy
    env.step(np.array([1.0, -1.0, 0.5, -1.0]))
    scales = ResidualScales.fetch().array()
    np.testing.assert_allclose(sent[0], np.clip(scales * [1.0, -1.0, 0.5, -1.0], -1, 1), atol=1e-6)


def test_episode_end_reports_qscore():
    env, _ = make(steps=3)
    env.reset(seed=0)
    for _ in range(3):
        _, _, _term, trunc, info = env.step(np.zeros(4))
    assert trunc and "episode/qscore" in info and "episode/success" in info


def test_non_policy_base_is_refused():
    reward = compile_reward(SPEC, TASK, "fallen_can_on_table")
    with pytest.raises(UsageError, match="BasePolicy"):
        ResidualRecoveryEnv(make_task_env(TASK, 5), object(), reward, failure="fallen_can_on_table")


class RejectFirst:
    """A scene check that rejects the first scene it sees, as a role filter would."""

    def __init__(self, reward):
        self.reward, self.requirements, self.seen = reward, reward.requirements, []

    def reset(self, state):
        from recospec.errors import DescriptorError

        self.seen.append(state)
        if len(self.seen) == 1:
            raise DescriptorError("the scene does not show the failure")
        self.reward.reset(state)


def test_m2_redraws_the_scenes_the_failure_check_rejects():
    failure = "fallen_can_on_table"
    check = RejectFirst(compile_reward(SPEC, TASK, failure, "M3"))
    env = ResidualRecoveryEnv(make_task_env(TASK, 20), HoverPolicy(),
                              compile_reward(SPEC, TASK, failure, "M2"), failure=failure,
                              scene_check=check)
    _, info = env.reset(seed=5)
    assert len(check.seen) == 2 and info["residual/reset_seed"] != 5
    assert "can_1" in check.seen[1]["pos"]  # the check reads its own adapter's state


def test_the_trainer_gives_m2_the_failure_check_and_the_others_none():
    from recospec.train.config import TrainConfig
    from recospec.train.trainer import env_factory

    def built(variant):
        cfg = TrainConfig(task=TASK, failure="fallen_can_on_table", variant=variant, steps=8,
                          progress=False)
        return env_factory(cfg, SPEC, 0, "train_helpers:make_hover")().env

    m2, m4 = built("M2"), built("M4")
    assert m2.scene_check is not None and m2.scene_check.variant == "M3"
    assert m4.scene_check is None


# ---- the pool of training scenes and the reset cache ----------------------------------------

def test_episodes_draw_their_scenes_from_the_training_pool():
    from recospec.train.env import TRAINING_SCENE_SEEDS

    env, _ = make()
    seeds = []
    for k in range(3):
        _, info = env.reset(seed=11) if k == 0 else env.reset()
        seeds.append(info["residual/reset_seed"])
    assert all(s in TRAINING_SCENE_SEEDS for s in seeds)
    again, _ = make()
    assert again.reset(seed=11)[1]["residual/reset_seed"] == seeds[0]  # seeded: reproducible


def test_without_a_pool_the_seed_is_the_scene():
    reward = compile_reward(SPEC, TASK, "fallen_can_on_table")
    env = ResidualRecoveryEnv(make_task_env(TASK, 5), HoverPolicy(), reward,
                              failure="fallen_can_on_table", scene_seeds=None)
    assert env.reset(seed=5)[1]["residual/reset_seed"] == 5


def test_a_refused_scene_is_not_drawn_again():
    failure = "fallen_can_on_table"
    check = RejectFirst(compile_reward(SPEC, TASK, failure, "M3"))
    env = ResidualRecoveryEnv(make_task_env(TASK, 20), HoverPolicy(),
                              compile_reward(SPEC, TASK, failure, "M2"), failure=failure,
                              scene_check=check, scene_seeds=[7, 8])
    _, info = env.reset(seed=0)
    refused = {7, 8} - {info["residual/reset_seed"]}
    assert env._refused == refused
    assert all(env.reset()[1]["residual/reset_seed"] not in refused for _ in range(3))


@pytest.mark.parametrize("bad", [[], "123", [1, -2], [1.5], range(-3, 2), 7])
def test_bad_scene_pools_are_usage_errors(bad):
    reward = compile_reward(SPEC, TASK, "fallen_can_on_table")
    with pytest.raises(UsageError, match="scene"):
        ResidualRecoveryEnv(make_task_env(TASK, 5), HoverPolicy(), reward,
                            failure="fallen_can_on_table", scene_seeds=bad)


def test_the_training_pool_is_disjoint_from_the_evaluation_scenes():
    from recospec.train.env import TRAINING_SCENE_SEEDS
    from recospec.train.evaluation import RESEED, EvalJob

    seed0 = EvalJob.__dataclass_fields__["seed0"].default
    highest = seed0 + 100_000 + 3 * RESEED  # 100k trials, every substitute tried
    assert highest < min(TRAINING_SCENE_SEEDS)


@pytest.mark.parametrize("failure", ["fallen_can_on_table", "can_held_not_released"])
def test_a_cache_hit_gives_the_same_episode_as_a_miss(failure):
    """Observation, info and the rollout after it, bit for bit, behind the scripted base."""
    import gymnasium as gym

    from recospec.fetch.base_policy import ScriptedBasePolicy
    from recospec.fetch.registration import ENV_IDS
    from recospec.fetch.reset_cache import ResetCache

    def build(cache):
        inner = gym.make(ENV_IDS[TASK], max_episode_steps=30, reset_cache=cache)
        return ResidualRecoveryEnv(inner, ScriptedBasePolicy(TASK, rates={}),
                                   compile_reward(SPEC, TASK, failure, "M4"), failure=failure,
                                   metrics=TaskMetrics(SPEC, TASK), scene_seeds=[3])

    cache = ResetCache()
    hit, miss = build(cache), build(None)
    hit.reset(seed=0)
    for _ in range(10):
        hit.step(np.ones(4))
    obs_hit, info_hit = hit.reset(seed=1)
    assert hit.inner.unwrapped.reset_cached and cache.hits == 1
    obs, info = miss.reset(seed=1)
    assert not miss.inner.unwrapped.reset_cached
    for key in obs:
        np.testing.assert_array_equal(obs_hit[key], obs[key])
    assert info_hit == info
    assert (hit.inner.unwrapped.np_random.bit_generator.state
            == miss.inner.unwrapped.np_random.bit_generator.state)
    assert hit.np_random.bit_generator.state == miss.np_random.bit_generator.state
    rng = np.random.default_rng(0)
    for _ in range(30):
        a_r = rng.normal(0.0, 0.5, 4)
        out_hit, out = hit.step(a_r), miss.step(a_r)
        for key in out[0]:
            np.testing.assert_array_equal(out_hit[0][key], out[0][key])
        assert out_hit[1:] == out[1:]


def test_qscore_and_success_read_through_their_own_adapter_equal_the_full_state():
    env, _ = make(steps=3)
    env.reset(seed=2)
    full = env.inner.unwrapped.task_state()
    assert env._qscore() == env.metrics.qscore(full)
    for _ in range(3):
        *_, info = env.step(np.zeros(4))
    full = env.inner.unwrapped.task_state()
    assert info["episode/qscore"] == env.metrics.qscore(full)
    assert info["episode/success"] == float(env.metrics.success(full))
