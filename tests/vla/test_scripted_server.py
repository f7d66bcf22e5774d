"""The scripted Fetch policy behind the openpi protocol: the local base, served.

Re-queried every step, the served policy is the local :class:`ScriptedBasePolicy` exactly (its
state is restored at the step the client really reached); with longer chunks it plans
open-loop along a predicted trajectory and honours the actions a pipelined client has already
committed.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco")
pytest.importorskip("gymnasium")

from recospec.fetch.base_policy import ScriptedBasePolicy
from recospec.fetch.observation import obs_layout
from recospec.fetch.spec import task_decl
from recospec.fetch.tasks import TASKS
from recospec.vla.config import parse
from recospec.vla.errors import VLAServerError
from recospec.vla.remote_base import RemoteBasePolicy
from recospec.vla.scripted_server import PREFIX_DIM, ScriptedChunkPolicy, predict, serve

TASK = "soda_can_disposal"


@pytest.fixture(scope="module")
def env():
    from recospec.train.trainer import make_task_env

    env = make_task_env(TASK, 100)
    yield env.unwrapped
    env.close()


def remote(env, port, **chunk):
    doc = {"url": f"ws://127.0.0.1:{port}", "report": False, "observation": {"images": {}},
           "chunk": chunk}
    return RemoteBasePolicy(env, parse(doc, "test"))


@pytest.mark.parametrize(("server_chunk", "client"), [
    (1, {"pipeline": False}),
    (4, {"pipeline": False, "execute": 1}),  # four actions sent, one used: state restored
])
def test_requeried_every_step_the_served_policy_is_the_local_one(env, server_chunk, client):
    server = serve(chunk=server_chunk)
    try:
        base = remote(env, server.port, **client)
        local = ScriptedBasePolicy(TASK, rates={})
        obs, info = env.reset(seed=4, options={"failure": "dropped_can_on_ground"})
        base.reset(seed=4, info=info)
        local.reset(seed=4, info=info)
        for _ in range(80):
            a, latent = base.act(obs)
            b, h = local.act(obs)
            assert np.array_equal(a, b)
            assert np.allclose(latent[:local.latent_dim], h, atol=1e-5)
            obs, *_ = env.step(a)
        base.close()
    finally:
        server.stop()


def _request(obs, step, delay, episode=None):
    msg = {"prompt": task_decl(TASK).instruction, "observation/state": obs,
           "recospec/step": step, "recospec/delay": delay}
    if episode is not None:
        msg["recospec/episode"] = episode
    return msg


def test_a_pipelined_request_repeats_the_committed_actions(env):
    obs, info = env.reset(seed=1)
    policy = ScriptedChunkPolicy(chunk=8)
    first = policy.infer(_request(obs, 0, 0, {"seed": 1, "info": info}))["actions"]
    for _ in range(6):
        obs, *_ = env.step(first[_])
    second = policy.infer(_request(obs, 6, 2))["actions"]
    assert second.shape == (8, 4)
    assert np.array_equal(second[:2], first[6:8])  # the client runs these meanwhile


def test_prefix_and_metadata(env):
    obs, info = env.reset(seed=0)
    policy = ScriptedChunkPolicy(chunk=5)
    assert policy.metadata["prefix_dim"] == PREFIX_DIM
    reply = policy.infer(_request(obs, 0, 0, {"seed": 0, "info": info}))
    assert reply["actions"].shape == (5, 4) and reply["prefix"].shape == (PREFIX_DIM,)
    assert "prefix" not in ScriptedChunkPolicy(prefix=False).infer(_request(obs, 0, 0))
    assert "prefix_dim" not in ScriptedChunkPolicy(prefix=False).metadata


def test_the_prediction_moves_the_grip_and_bounds_the_fingers():
    layout = obs_layout(TASKS[TASK])
    obs = np.zeros(max(s.stop for s in layout.values()))
    obs[layout["fingers"]] = 0.04
    out = predict(obs, np.array([1.0, -0.5, 0.0, 1.0]), layout)
    assert out[layout["grip_pos"]].tolist() == pytest.approx([0.032, -0.016, 0.0])
    assert out[layout["fingers"]].tolist() == pytest.approx([0.05, 0.05])  # open, capped
    out = predict(obs, np.array([0, 0, 0, -1.0]), layout)
    assert out[layout["fingers"]].tolist() == pytest.approx([0.02, 0.02])  # 2 cm a step


@pytest.mark.parametrize(("prompt", "state", "match"), [
    ("make coffee", np.zeros(49), "prompt among"),
    (None, np.zeros(49), "prompt among"),
    ("instruction", np.zeros(12), r"shape \(49,\)"),
    ("instruction", np.full(49, np.nan), "finite"),
])
def test_what_the_server_refuses_reaches_the_client_as_our_error(env, prompt, state, match):
    server = serve(chunk=2)
    try:
        base = remote(env, server.port)
        base.prompt = task_decl(TASK).instruction if prompt == "instruction" else prompt
        with pytest.raises(VLAServerError, match=match):
            base.act(state)
        base.close()
    finally:
        server.stop()
