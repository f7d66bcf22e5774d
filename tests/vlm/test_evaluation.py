"""Detector evaluation over live failure resets, and the live observations behind it."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco")

from recospec.errors import UsageError
from recospec.lang.specindex import spec_for
from recospec.vlm.confusion import NONE
from recospec.vlm.evaluation import evaluate
from recospec.vlm.live import env_id, make_env, observe_failure, task_for

ENV = "recospec/SodaCanDisposal-v0"


class Oracle:
    """Names the failure the env was reset into (its reset info says which)."""

    def detect(self, observation):
        return {"failure": observation.info["failure"]}


class Blind:
    def detect(self, observation):
        return None


def test_env_names():
    assert env_id("soda_can_disposal") == ENV and env_id(ENV) == ENV
    assert task_for(ENV) == "soda_can_disposal"
    with pytest.raises(UsageError, match="expected a Fetch env"):
        env_id("CartPole-v1")


def test_observe_failure_frames_and_state():
    env = make_env(ENV, frames=3, interval=2, width=24, height=16)
    try:
        obs = observe_failure(env, "can_held_not_released", 1, frames=3, interval=2)
    finally:
        env.close()
    assert obs.task == "soda_can_disposal"
    assert len(obs.frames) == 3
    assert all(f.shape == (16, 24, 3) and f.dtype == np.uint8 for f in obs.frames)
    assert obs.info["failure"] == "can_held_not_released"
    assert "can_1" in obs.state["pos"]


def test_no_frames_means_no_rendering():
    env = make_env(ENV, frames=0)
    try:
        assert env.unwrapped.render_mode is None
        obs = observe_failure(env, "fallen_can_on_table", 0, frames=0)
    finally:
        env.close()
    assert obs.frames == ()


def test_an_oracle_gives_the_identity_and_a_blind_detector_none():
    spec = spec_for("soda_can_disposal")
    matrix, detections = evaluate([ENV], lambda task: spec, lambda s, t, e: Oracle(), resets=2,
                                  seed=3)
    assert [d.seed for d in detections] == [3, 4] * 3
    for i, rates in enumerate(matrix.rates()):
        assert rates[i] == 1.0 and matrix.support(i) == 2
    assert matrix.summary()["aggregate_accuracy"] == 1.0
    blind, _ = evaluate([ENV], lambda task: spec, lambda s, t, e: Blind(), resets=1,
                        failures=["dropped_can_on_ground"])
    assert len(blind.rows) == 1 and blind.count(0, NONE) == 1


def test_evaluation_usage_errors():
    spec = spec_for("soda_can_disposal")
    with pytest.raises(UsageError, match="at least 1 reset"):
        evaluate([ENV], lambda task: spec, lambda s, t, e: Oracle(), resets=0)
    with pytest.raises(UsageError, match="failures of"):
        evaluate([ENV], lambda task: spec, lambda s, t, e: Oracle(), resets=1,
                 failures=["unclosed_lid"])
