"""The VLM detector end to end over HTTP, against a scripted loopback server.

Each scenario of issue 7 gives its documented behaviour (recospec/vlm/detector.py): a valid
descriptor is returned; malformed JSON, a schema-violating object and a rejected descriptor are
re-prompted with the compiler's reasons; a slow server, a 500 and a refused connection give
None after the client's bounded retries, and the detector never raises for them.
"""

from __future__ import annotations

import json
import logging

import pytest
from vlm_helpers import MODEL, TASK, VALID, detector_for
from vlm_server import ScriptedServer, closed_port, raw, reply, slow, status

from recospec.descriptor.schema import task_output_schema
from recospec.ports import Detector, DetectorInput


def observe(frames, state=None) -> DetectorInput:
    return DetectorInput(task=TASK, instruction="", frames=frames, state=state)


def server_for(task, script, **kwargs) -> ScriptedServer:
    return ScriptedServer(script, model=MODEL, schema=task_output_schema(task), frames=5, **kwargs)


def followup(request: dict) -> tuple[dict, list[dict]]:
    """The assistant turn and the reasons (parsed) in a re-prompt request's last two messages."""
    assistant, user = request["messages"][-2], request["messages"][-1]
    assert assistant["role"] == "assistant" and user["role"] == "user"
    text = user["content"]
    reasons = json.loads(text[text.index("["): text.rindex("]") + 1])
    return assistant, reasons


def test_the_detector_is_a_detector(spec):
    assert isinstance(detector_for(spec, "http://127.0.0.1:1/v1"), Detector)


def test_valid_descriptor_is_returned(spec, task, frames, caplog):
    caplog.set_level(logging.INFO, logger="recospec.vlm")
    with server_for(task, [reply(VALID)]) as server:
        detector = detector_for(spec, server.base_url)
        out = detector.detect(observe(frames))
    assert server.problems == []
    assert out == VALID
    assert [a.status for a in detector.attempts] == ["accepted"]
    assert detector.last_result.accepted
    assert len(server.requests) == 1
    body = server.requests[0]
    assert body["model"] == MODEL
    assert body["response_format"]["json_schema"]["name"] == f"recovery_descriptor_{TASK}"
    assert "try 1/3: accepted" in caplog.text


def test_malformed_json_is_reprompted_then_given_up(spec, task, frames):
    fenced = "```json\n" + json.dumps(VALID) + "\n```"
    with server_for(task, [reply(fenced)]) as server:
        detector = detector_for(spec, server.base_url, max_tries=2)
        out = detector.detect(observe(frames))
    assert server.problems == []
    assert out is None
    assert [a.status for a in detector.attempts] == ["rejected", "rejected"]
    assert detector.attempts[0].reasons[0]["code"] == "invalid_json"
    assistant, reasons = followup(server.requests[1])
    assert assistant["content"] == fenced
    assert [r["code"] for r in reasons] == ["invalid_json"]
    assert len(server.requests) == 2


def test_schema_violation_is_reprompted_with_every_reason(spec, task, frames):
    bad = {**VALID, "confidence": "high", "explanation": "the can rolled"}
    with server_for(task, [reply(bad), reply(VALID)]) as server:
        detector = detector_for(spec, server.base_url)
        out = detector.detect(observe(frames))
    assert server.problems == []
    assert out == VALID
    assert [a.status for a in detector.attempts] == ["rejected", "accepted"]
    _, reasons = followup(server.requests[1])
    assert {(r["code"], r["field"]) for r in reasons} == {
        ("schema", "$.confidence"), ("schema", "$.explanation")}
    assert all(r["message"] for r in reasons)


def test_rejected_then_corrected(spec, task, frames):
    wrong = {**VALID, "entities": ["gripper", "soda cann", "trash can"]}
    with server_for(task, [reply(wrong), reply(VALID)]) as server:
        detector = detector_for(spec, server.base_url)
        out = detector.detect(observe(frames))
    assert server.problems == []
    assert out == VALID
    first, second = detector.attempts
    assert (first.status, second.status) == ("rejected", "accepted")
    assert "unresolved_entity" in {r["code"] for r in first.reasons}
    assistant, reasons = followup(server.requests[1])
    assert json.loads(assistant["content"]) == wrong
    assert reasons == list(first.reasons)  # the compiler's reasons, verbatim
    unresolved = next(r for r in reasons if r["code"] == "unresolved_entity")
    assert unresolved["field"] == "$.entities[1]" and unresolved["value"] == "soda cann"
    assert unresolved["hint"]
    # the re-prompt carries the whole conversation: system, frames, reply, reasons
    assert [m["role"] for m in server.requests[1]["messages"]] == [
        "system", "user", "assistant", "user"]


def test_low_confidence_is_no_failure_and_not_reprompted(spec, task, frames):
    unsure = {**VALID, "confidence": 0.0}
    with server_for(task, [reply(unsure)]) as server:
        detector = detector_for(spec, server.base_url)
        out = detector.detect(observe(frames))
    assert out is None
    assert [a.status for a in detector.attempts] == ["not_confident"]
    assert len(server.requests) == 1


def test_slow_answer_times_out_and_gives_none(spec, task, frames):
    with server_for(task, [slow(30.0, VALID)]) as server:
        detector = detector_for(spec, server.base_url,
                                client_options={"timeout": 0.3, "retries": 1})
        out = detector.detect(observe(frames))
    assert out is None
    (attempt,) = detector.attempts
    assert attempt.status == "error" and attempt.http_tries == 2
    assert "within 0.3 s" in attempt.error
    assert len(server.requests) == 2  # timeouts are retried


def test_server_error_is_retried_then_given_up(spec, task, frames):
    with server_for(task, [status(500, "internal: out of KV cache")]) as server:
        detector = detector_for(spec, server.base_url, client_options={"retries": 2})
        out = detector.detect(observe(frames))
    assert server.problems == []
    assert out is None
    (attempt,) = detector.attempts
    assert attempt.status == "error" and attempt.http_tries == 3
    assert "HTTP 500" in attempt.error and "out of KV cache" in attempt.error
    assert len(server.requests) == 3


def test_server_error_then_success(spec, task, frames):
    with server_for(task, [status(503), reply(VALID)]) as server:
        detector = detector_for(spec, server.base_url, client_options={"retries": 2})
        out = detector.detect(observe(frames))
    assert out == VALID
    assert detector.attempts[0].http_tries == 2


def test_client_error_is_not_retried(spec, task, frames):
    with server_for(task, [status(400, "bad schema")]) as server:
        detector = detector_for(spec, server.base_url, client_options={"retries": 2})
        assert detector.detect(observe(frames)) is None
    assert len(server.requests) == 1
    assert "HTTP 400" in detector.attempts[0].error


def test_malformed_body_gives_none_without_retry(spec, task, frames):
    with server_for(task, [raw(b"<html>502 proxy</html>")]) as server:
        detector = detector_for(spec, server.base_url, client_options={"retries": 2})
        assert detector.detect(observe(frames)) is None
    assert len(server.requests) == 1
    assert "expected a JSON chat completion" in detector.attempts[0].error


def test_refused_connection_gives_none(spec, frames, caplog):
    port = closed_port()
    detector = detector_for(spec, f"http://127.0.0.1:{port}/v1", client_options={"retries": 1})
    with caplog.at_level(logging.WARNING, logger="recospec.vlm"):
        assert detector.detect(observe(frames)) is None
    (attempt,) = detector.attempts
    assert attempt.status == "error" and attempt.http_tries == 2
    assert "found none" in attempt.error
    assert "try 1/3: error" in caplog.text


def test_trigger_state_settles_deferred_roles(spec, task, frames):
    """With a state, a rejection that only the trigger state reveals is re-prompted too."""
    pytest.importorskip("mujoco")
    import gymnasium as gym

    import recospec.fetch  # noqa: F401 - registers the envs

    env = gym.make("recospec/SodaCanDisposal-v0")
    try:
        env.reset(seed=0, options={"failure": "fallen_can_on_table"})
        state = env.unwrapped.task_state()
    finally:
        env.close()
    # no can is held, so "can held, not released" finds no object for its role
    held = {**VALID, "failure": "can_held_not_released", "stage": "release",
            "reward_mask": [0, 0, 1, 0]}
    with server_for(task, [reply(held), reply(VALID)]) as server:
        detector = detector_for(spec, server.base_url)
        out = detector.detect(observe(frames, state=state))
    assert server.problems == []
    assert out == VALID
    assert detector.attempts[0].status == "rejected"
    assert "missing_role" in {r["code"] for r in detector.attempts[0].reasons}
    assert detector.last_result.bindings
