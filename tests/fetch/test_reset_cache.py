"""The reset cache: a restored reset is a fresh reset, bit for bit, and the cache stays bounded.

Every comparison is between two envs of the same code and model, one with the cache and one
without, so the tests hold whatever the initializers or the base policy do.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import recospec.fetch
from recospec.errors import UsageError
from recospec.fetch.failures import UnknownFailureError
from recospec.fetch.reset_cache import ResetCache, SavedReset

DATA_FIELDS = ("qpos", "qvel", "act", "ctrl", "qacc", "qacc_warmstart", "mocap_pos", "mocap_quat",
               "xpos", "xquat", "site_xpos", "cvel", "qfrc_constraint", "time")
CASES = [("soda_can_disposal", "fallen_can_on_table", 4),
         ("sorting_vegetables", "dropped_vegetable_on_ground", 2),
         ("toolbox_organization", "object_grasped_not_inserted", 1),
         ("toolbox_organization", None, 3)]


def make(task: str, cache: ResetCache | None, **kwargs):
    return gym.make(recospec.fetch.ENV_IDS[task], reset_cache=cache, **kwargs).unwrapped


def assert_same(a, b) -> None:
    for name in DATA_FIELDS:
        np.testing.assert_array_equal(getattr(a.data, name), getattr(b.data, name), err_msg=name)
    assert a.data.ncon == b.data.ncon
    np.testing.assert_array_equal(a.model.geom_rgba, b.model.geom_rgba)
    assert a.np_random.bit_generator.state == b.np_random.bit_generator.state


def assert_same_state(a: dict, b: dict) -> None:
    """docs/state.md states: channel -> entity -> array or number, equal everywhere."""
    assert a.keys() == b.keys()
    for channel, values in a.items():
        assert values.keys() == b[channel].keys(), channel
        for entity, value in values.items():
            np.testing.assert_array_equal(value, b[channel][entity], err_msg=f"{channel}/{entity}")


@pytest.mark.parametrize(("task", "failure", "seed"), CASES)
def test_a_hit_restores_the_fresh_reset_and_the_rollout_after_it(task, failure, seed):
    cache = ResetCache()
    cached, fresh = make(task, cache), make(task, None)
    options = {"failure": failure} if failure else None
    cached.reset(seed=seed, options=options)
    for _ in range(25):  # leave the simulation (and the colours) somewhere else
        cached.step(np.array([0.5, -0.3, 0.8, -1.0]))
    cached.reset(seed=seed + 1, options=options)
    obs_hit, info_hit = cached.reset(seed=seed, options=options)
    assert cached.reset_cached and cache.hits == 1 and cache.misses == 2
    obs, info = fresh.reset(seed=seed, options=options)
    assert not fresh.reset_cached
    np.testing.assert_array_equal(obs_hit, obs)
    assert info_hit == info
    assert_same(cached, fresh)
    assert_same_state(cached.task_state(), fresh.task_state())
    rng = np.random.default_rng(seed)
    for _ in range(30):
        action = rng.uniform(-1, 1, 4)
        out_hit, out = cached.step(action), fresh.step(action)
        np.testing.assert_array_equal(out_hit[0], out[0])
        assert out_hit[1:] == out[1:]
    assert_same(cached, fresh)


def test_the_info_of_a_hit_is_a_copy():
    cache = ResetCache()
    env = make("soda_can_disposal", cache)
    _, info = env.reset(seed=0, options={"failure": "fallen_can_on_table"})
    info["object"] = "changed"
    env.reset_info["object"] = "changed too"
    _, again = env.reset(seed=0, options={"failure": "fallen_can_on_table"})
    assert env.reset_cached and again["object"] != "changed"
    assert env.reset_info["object"] == again["object"]


def test_what_is_not_cached():
    cache = ResetCache()
    env = make("soda_can_disposal", cache)
    env.reset(seed=None)  # no seed, no key
    env.reset(seed=0)
    env.reset(seed=0, options={"failure": "fallen_can_on_table"})  # another failure: a miss
    assert not env.reset_cached and len(cache) == 2 and cache.hits == 0
    other = make("soda_can_disposal", cache, collision_filter=False)  # another model
    other.reset(seed=0)
    assert not other.reset_cached and len(cache) == 3
    make("soda_can_disposal", cache).reset(seed=0)  # the same model in a new env: shared
    assert cache.hits == 1
    with pytest.raises(UnknownFailureError):
        env.reset(seed=0, options={"failure": "no_such_failure"})
    with pytest.raises(UnknownFailureError):
        env.reset(seed=0, options={"failure": ["not", "hashable"]})


def entry(i: int) -> SavedReset:
    return SavedReset(np.full(3, float(i)), np.zeros((1, 4)), {}, {"i": i})


def test_the_cache_is_bounded_and_forgets_the_least_recently_used():
    cache = ResetCache(max_entries=2)
    cache.put(("a",), entry(0))
    cache.put(("b",), entry(1))
    assert cache.get(("a",)) is not None  # a is now the most recent
    cache.put(("c",), entry(2))
    assert len(cache) == 2 and cache.get(("b",)) is None and cache.get(("a",)) is not None
    assert cache.hits == 2 and cache.misses == 1 and cache.hit_rate == pytest.approx(2 / 3)
    cache.clear()
    assert len(cache) == 0 and cache.hits == cache.misses == 0
    off = ResetCache(max_entries=0)
    off.put(("a",), entry(0))
    assert len(off) == 0


@pytest.mark.parametrize("bad", [-1, 1.5, True, "10"])
def test_bad_sizes_and_caches_are_usage_errors(bad):
    with pytest.raises(UsageError, match="max_entries"):
        ResetCache(max_entries=bad)


def test_a_cache_that_is_not_one_is_a_usage_error():
    with pytest.raises(UsageError, match="reset_cache"):
        make("soda_can_disposal", {})
