"""``RemoteBasePolicy`` on a Fetch env against loopback servers: chunks, pipelining, latents,
recospec's episode keys, and replies that break the protocol."""

from __future__ import annotations

import numpy as np
import pytest
from vla_servers import Loopback, echo_policy, metadata_then

pytest.importorskip("mujoco")
pytest.importorskip("gymnasium")

from recospec.vla.config import parse
from recospec.vla.errors import VLAConfigError, VLAProtocolError
from recospec.vla.packing import pack
from recospec.vla.remote_base import CONTEXT, RemoteBasePolicy


@pytest.fixture(scope="module")
def env():
    from recospec.train.trainer import make_task_env

    env = make_task_env("soda_can_disposal", 100)
    yield env.unwrapped
    env.close()


def base_for(server, env, *, observation=None, **tables):
    doc = {"url": server.url, "connect_timeout_s": 2.0, "request_timeout_s": 2.0,
           "report": False, "observation": {"images": {}, **(observation or {})}, **tables}
    return RemoteBasePolicy(env, parse(doc, "test"), instruction="put the cans in the bin")


def run(base, env, steps, seed=0, info=None):
    obs, reset_info = env.reset(seed=seed)
    base.reset(seed=seed, info=info if info is not None else reset_info)
    out = []
    for _ in range(steps):
        action, latent = base.act(obs)
        out.append((action, latent))
        run.observations.append(obs)
        obs, *_ = env.step(action)
    return out


run.observations = []


def steps_run(out):
    """Which step each executed action was meant for (echo_policy encodes it in dim 0)."""
    return [round(float(a[0]) * 1000) for a, _ in out]


def test_chunks_are_executed_and_requeried_when_they_run_out(env):
    with Loopback(echo_policy(steps=4)) as server:
        base = base_for(server, env, chunk={"pipeline": False})
        out = run(base, env, 10)
        assert steps_run(out) == list(range(10))
        assert [r["recospec/step"] for r in server.requests] == [0, 4, 8]
        assert all(r["recospec/delay"] == 0 for r in server.requests)
        base.close()


def test_requery_every_k_steps(env):
    with Loopback(echo_policy(steps=4)) as server:
        base = base_for(server, env, chunk={"pipeline": False, "execute": 3})
        assert steps_run(run(base, env, 7)) == list(range(7))
        assert [r["recospec/step"] for r in server.requests] == [0, 3, 6]
        base.close()


@pytest.mark.parametrize(("lead", "execute"), [(0, 0), (1, 0), (2, 0), (1, 2), (3, 1)])
def test_pipelined_chunks_stay_in_time_with_their_observations(env, lead, execute):
    with Loopback(echo_policy(steps=8)) as server:
        base = base_for(server, env, chunk={"lead": lead, "execute": execute})
        assert steps_run(run(base, env, 30)) == list(range(30))
        requests = server.requests
        assert requests[0]["recospec/delay"] == 0  # the episode's first query waits
        assert all(r["recospec/delay"] == lead + 1 for r in requests[1:] if execute == 0)
        assert execute or len(requests) < 30
        base.close()


def test_a_chunk_too_short_for_the_lead_is_a_config_error(env):
    with Loopback(echo_policy(steps=2)) as server:
        base = base_for(server, env, chunk={"lead": 1})
        with pytest.raises(VLAConfigError, match="lower \\[chunk\\] lead"):
            run(base, env, 6)
        base.close()


def test_the_prefix_is_the_latent_source_with_fresh_context(env):
    with Loopback(echo_policy(steps=4)) as server:
        base = base_for(server, env, chunk={"pipeline": False})
        assert base.prefix_dim == 3 and base.latent_dim == 3 + CONTEXT
        out = run(base, env, 6)
        prefixes = [latent[:3].tolist() for _, latent in out]
        assert prefixes == [[0.0] * 3] * 4 + [[4.0] * 3] * 2  # one prefix per query
        seen = run.observations[-6:]
        for (_, latent), obs in zip(out, seen, strict=True):  # the context is each step's own
            assert np.allclose(latent[3:6], obs[0:3]) and np.allclose(latent[6:8], obs[6:8])
        assert [round(float(latent[-1]), 2) for _, latent in out[:4]] == [0, 0.25, 0.5, 0.75]
        assert all(np.array_equal(latent[8:12], action) for action, latent in out)
        base.close()


def test_a_token_prefix_is_mean_pooled(env):
    reply = pack({"actions": np.zeros((4, 4), np.float32),
                  "prefix": np.array([[1, 2, 3], [3, 4, 5]], np.float32)})
    with Loopback(metadata_then(reply)) as server:
        base = base_for(server, env)
        assert run(base, env, 1)[0][1][:3].tolist() == [2.0, 3.0, 4.0]
        base.close()


def test_without_a_prefix_the_fallback_latent_embeds_the_last_frame(env):
    with Loopback(echo_policy(metadata={"policy": "no prefix"}, prefix=None)) as server:
        base = base_for(server, env, chunk={"pipeline": False})
        assert base.prefix_dim is None and base.latent_dim == CONTEXT  # no images: context only
        base.close()
        images = {"images": {"observation/image": "scene",
                             "observation/wrist_image": "gripper_camera_rgb"},
                  "render_size": [24, 32], "image_size": [16, 16]}
        base = base_for(server, env, observation=images, chunk={"pipeline": False})
        assert base.latent_dim == 192 + CONTEXT
        out = run(base, env, 5)
        first = server.requests[-2]
        for key in ("observation/image", "observation/wrist_image"):
            assert first[key].shape == (16, 16, 3) and first[key].dtype == np.uint8
        embedding = out[0][1][:192]
        assert 0 <= embedding.min() and embedding.max() <= 1 and embedding.std() > 0
        # zero padding: a 24x32 frame fits 16x16 as 12x16, rows 2..13
        assert first["observation/image"][:2].max() == 0 and first["observation/image"][14:].max() == 0
        base.close()


def test_a_prefix_the_metadata_did_not_announce_is_ignored(env):
    with Loopback(echo_policy(metadata={"policy": "silent about it"})) as server:
        base = base_for(server, env)
        assert base.latent_dim == CONTEXT
        run(base, env, 3)
        base.close()


def test_episode_keys_go_once_per_episode_and_a_reset_drops_the_chunk(env):
    with Loopback(echo_policy(steps=8)) as server:
        base = base_for(server, env, chunk={"pipeline": False})
        run(base, env, 3, seed=7, info={"failure": "fallen_can_on_table", "q": np.float64(0.5)})
        run(base, env, 2, seed=8, info={"failure": None})
        episodes = [r.get("recospec/episode") for r in server.requests]
        assert episodes == [{"seed": 7, "info": {"failure": "fallen_can_on_table", "q": 0.5}},
                            {"seed": 8, "info": {"failure": None}}]
        assert [r["recospec/step"] for r in server.requests] == [0, 0]
        assert server.requests[0]["prompt"] == "put the cans in the bin"
        assert server.requests[0]["observation/state"].shape == (49,)
        base.close()


def test_proprio_state_padded_and_no_recospec_keys(env):
    with Loopback(echo_policy()) as server:
        observation = {"state": "proprio", "state_size": 8, "recospec_keys": False}
        base = base_for(server, env, observation=observation)
        run(base, env, 2)
        request = server.requests[0]
        assert request["observation/state"].shape == (8,)
        assert not [k for k in request if k.startswith("recospec/")]
        base.close()


def test_the_codec_maps_a_libero_style_chunk(env):
    chunk = np.zeros((4, 7), np.float32)
    chunk[:, 0], chunk[:, 6] = 0.01, 1.0  # 1 cm forward, gripper closed (LIBERO: +1 close)
    with Loopback(metadata_then(pack({"actions": chunk}), metadata={})) as server:
        action = {"dims": 7, "gripper": 6, "position_scale": 20.0, "gripper_scale": -0.2}
        base = base_for(server, env, action=action)
        a, _ = run(base, env, 1)[0]
        assert a.tolist() == pytest.approx([0.2, 0.0, 0.0, -0.2])
        base.close()


BAD_REPLIES = [
    (pack([1, 2]), "reply map"),
    (pack({"prefix": np.zeros(3, np.float32)}), "'actions' array"),
    (pack({"actions": [[0.0] * 4]}), "'actions' array"),  # a list, not an array
    (pack({"actions": np.zeros((4, 5), np.float32)}), r"shape \(steps, 4\)"),
    (pack({"actions": np.full((4, 4), np.nan, np.float32)}), "finite"),
    (pack({"actions": np.zeros((2000, 4), np.float32)}), "at most 1024"),
    (pack({"actions": np.zeros((4, 4), np.float32)}), "'prefix' array"),  # announced, missing
    (pack({"actions": np.zeros((4, 4), np.float32), "prefix": np.zeros(5)}), r"shape \(3,\)"),
    (pack({"actions": np.zeros((4, 4), np.float32), "prefix": np.full(3, np.inf)}), "finite"),
]


@pytest.mark.parametrize(("reply", "match"), BAD_REPLIES)
def test_replies_that_break_the_protocol_are_our_errors(env, reply, match):
    with Loopback(metadata_then(reply)) as server:
        base = base_for(server, env)
        with pytest.raises(VLAProtocolError, match=match):
            run(base, env, 1)
        base.close()


@pytest.mark.parametrize("size", [0, -1, 1.5, "3", True, 10**9])
def test_a_bad_prefix_size_in_the_metadata_is_our_error(env, size):
    with Loopback(echo_policy(metadata={"prefix_dim": size})) as server, \
            pytest.raises(VLAProtocolError, match="prefix_dim"):
        base_for(server, env)


def test_timing_and_one_summary_on_close(env, capsys):
    with Loopback(echo_policy(steps=4)) as server:
        doc = {"url": server.url, "observation": {"images": {}}}
        base = RemoteBasePolicy(env, parse(doc, "test"), instruction="x")
        run(base, env, 9)
        timing = base.timing()
        # step 0 waits; 2, 4, 6 and 8 are pipelined (lead 1); the one sent at 8 is in flight
        assert timing["requests"] == 5 and timing["replies"] == 4 and timing["steps"] == 9
        assert 0 <= timing["rtt_ms_median"] <= timing["rtt_ms_p95"]
        assert timing["reconnects"] == 0 and timing["wait_ms_per_step"] >= 0
        base.close()
        base.close()
        err = capsys.readouterr().err
        assert err.count("recospec: openpi base ws://127.0.0.1:") == 1
        assert "round trip median" in err


def test_a_reset_with_a_reply_in_flight_keeps_the_next_episode_aligned(env):
    with Loopback(echo_policy(steps=8)) as server:
        base = base_for(server, env)  # pipelined: the query at step 6 is in flight after 7
        run(base, env, 7, seed=1)
        assert base._pending is not None
        assert steps_run(run(base, env, 10, seed=2)) == list(range(10))
        episodes = [r["recospec/episode"]["seed"] for r in server.requests
                    if "recospec/episode" in r]
        assert episodes == [1, 2]
        base.close()
