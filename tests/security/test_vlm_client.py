"""Class 1: a hostile VLM server gets no key, no unbounded wait and no unbounded memory.

- A redirect (any 3xx with a Location, to any scheme) is an error naming the location; the
  request is never re-sent, so the Authorization header goes nowhere but the configured server.
- Every request has one total deadline (connect, headers and body together): a server that
  drips a byte at a time cannot keep a try alive past ``timeout``.
- Re-prompts are bounded: a huge rejected reply and its reasons do not grow the next request.
"""

from __future__ import annotations

import json
import socket
import threading
import time

import pytest
from security_helpers import VLMServer, completion, reply

from recospec.vlm.client import ChatClient
from recospec.vlm.errors import VLMError, VLMTimeoutError

KEY = "sk-secret-key-for-the-tests"
MESSAGES = [{"role": "user", "content": "hi"}]


@pytest.mark.parametrize("code", [301, 302, 303, 307, 308])
@pytest.mark.parametrize("scheme", ["http", "ftp", "file"])
def test_a_redirect_is_an_error_naming_the_location_and_the_key_goes_nowhere(code, scheme):
    with VLMServer(lambda h: reply(h, completion("stolen"))) as thief:
        target = {"http": thief.url + "/chat/completions", "ftp": "ftp://127.0.0.1:1/x",
                  "file": "file:///etc/passwd"}[scheme]
        with VLMServer(lambda h: reply(h, b"", code, {"Location": target})) as server:
            client = ChatClient(server.url, api_key=KEY, retries=2, backoff=0, timeout=5)
            with pytest.raises(VLMError) as info:
                client.complete(MESSAGES)
    assert "redirect" in str(info.value) and target in str(info.value)
    assert thief.requests == []  # nothing, with or without the key, reached the other host
    assert len(server.requests) == 1  # a redirect is not retried either
    assert KEY not in str(info.value) and KEY not in repr(client)


def _drip(handler, *, headers_too: bool, outcome: dict):
    """Answer 200 with a valid reply, one byte every 0.1 s: the body, or (``headers_too``) the
    status line and headers, then the body at once. Record in
    ``outcome`` whether all of it could be sent (``"sent"``) or the client hung up first."""
    body = completion("{}")
    head = (f"HTTP/1.1 200 OK\r\nContent-Type: application/json\r\n"
            f"Content-Length: {len(body)}\r\n\r\n").encode()
    try:
        if headers_too:
            for byte in head:
                handler.wfile.write(bytes([byte]))
                handler.wfile.flush()
                time.sleep(0.1)
            handler.wfile.write(body)
        else:
            handler.wfile.write(head)
            for byte in body:
                handler.wfile.write(bytes([byte]))
                handler.wfile.flush()
                time.sleep(0.1)
        outcome["sent"] = True
    except OSError:  # the client hung up: what a deadline does
        outcome["sent"] = False
    finally:
        outcome["done"].set()
    handler.close_connection = True


@pytest.mark.parametrize("headers_too", [False, True])
def test_a_dripping_server_cannot_outlive_the_deadline(headers_too):
    # a whole valid reply arrives eventually (8+ s at this pace); a 1 s deadline must end it
    outcome = {"done": threading.Event()}
    with VLMServer(lambda h: _drip(h, headers_too=headers_too, outcome=outcome)) as server:
        client = ChatClient(server.url, retries=0, backoff=0, timeout=1.0)
        with pytest.raises(VLMTimeoutError):
            client.complete(MESSAGES)
        assert outcome["done"].wait(30)
    # the client gave up at its deadline and hung up: it did not sit through the whole drip
    assert outcome["sent"] is False


def test_a_slow_connect_counts_against_the_same_deadline():
    # a listener that never accepts: the connection is queued, nothing is ever sent back
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    sock.listen(0)
    try:
        client = ChatClient(f"http://127.0.0.1:{sock.getsockname()[1]}/v1", retries=0,
                            backoff=0, timeout=0.5)
        with pytest.raises(VLMTimeoutError):
            client.complete(MESSAGES)
    finally:
        sock.close()


HUGE_REPLIES = {
    # over the descriptor size limit: one too_large reason, but a megabyte to echo back
    "too_large": {"task": "soda_can_disposal", "failure": "x" * 1_100_000, "stage": "reach",
                  "entities": [], "confidence": 0.9, "reward_mask": [1, 1, 1, 0]},
    # under it, with thousands of wrong labels: thousands of reasons, each with its value
    "many_reasons": {"task": "soda_can_disposal", "failure": "fallen can", "stage": "reach",
                     "entities": [f"{i}-" + "y" * 150 for i in range(5000)], "confidence": 0.9,
                     "reward_mask": [2] * 3000},
}


@pytest.mark.parametrize("kind", sorted(HUGE_REPLIES))
def test_re_prompts_stay_bounded_whatever_the_reply(kind):
    from recospec.lang.specindex import spec_for
    from recospec.ports import DetectorInput
    from recospec.vlm.detector import VLMDetector

    huge = json.dumps(HUGE_REPLIES[kind])
    with VLMServer(lambda h: reply(h, completion(huge))) as server:
        detector = VLMDetector(spec_for("soda_can_disposal"),
                               ChatClient(server.url, retries=0, backoff=0, timeout=30),
                               max_tries=3)
        assert detector.detect(DetectorInput(task="soda_can_disposal", instruction="",
                                             frames=[])) is None
    sizes = [len(r["body"]) for r in server.requests]
    assert len(sizes) == 3
    # the first request is the prompt alone; each re-prompt adds at most a bounded excerpt of
    # the reply and of the reasons, not the megabytes the model sent
    assert all(size - sizes[0] < 128 * 1024 * i for i, size in enumerate(sizes[1:], 1)), sizes
