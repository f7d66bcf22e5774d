"""The VLM failure detector: frames in, a checked recovery descriptor (or None) out.

One :meth:`VLMDetector.detect` call is a short conversation with the model:

1. The system prompt (from the spec), the frames, and the task's JSON Schema as the
   structured-output format (:mod:`recospec.vlm.prompt`).
2. The reply goes through the compiler (:func:`recospec.compiler.check`, with the trigger state
   when the observation carries one). Accepted: the descriptor is returned.
3. Rejected: the model's reply and the compiler's reasons, as JSON, go back as two more
   messages and the model answers again, up to ``max_tries`` answers in all.

What ends a call with ``None`` (no descriptor: the base policy keeps acting):

- a :class:`~recospec.vlm.errors.VLMError` (server down, HTTP error, timeout, a body that is
  not a chat completion) once the client's own retries are spent;
- a reply whose confidence is below the task's threshold (``low_confidence`` among the
  reasons): the model is not sure there is a failure, and asking again would only push it to
  claim more confidence, so it is not re-prompted;
- ``max_tries`` rejected replies.

Every try is an :class:`Attempt` in :attr:`VLMDetector.attempts` (the last call's) and a log
record on the ``recospec.vlm`` logger.
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

from recospec.compiler.algorithm import VARIANTS
from recospec.compiler.plan import CheckResult
from recospec.errors import UsageError
from recospec.reward.settle import check
from recospec.vlm import prompt
from recospec.vlm.errors import VLMError
from recospec.vlm.frames import DEFAULT_INTERVAL_S

if TYPE_CHECKING:  # pragma: no cover
    from recospec.lang import ir
    from recospec.ports import DetectorInput
    from recospec.vlm.client import ChatClient

log = logging.getLogger("recospec.vlm")

DEFAULT_TRIES = 3

Status = Literal["accepted", "rejected", "not_confident", "error"]


@dataclass(frozen=True)
class Attempt:
    """One answer asked of the model: what came back and what the compiler made of it."""

    index: int  # 1-based
    status: Status
    reply: str | None = None  # the assistant's text, as sent
    reasons: tuple[dict, ...] = ()  # the compiler's rejection reasons (JSON), if rejected
    error: str | None = None  # the VLMError, if the request failed
    http_tries: int = 0
    finish_reason: str | None = None

    def to_json(self) -> dict[str, Any]:
        return {"index": self.index, "status": self.status, "reply": self.reply,
                "reasons": list(self.reasons), "error": self.error,
                "http_tries": self.http_tries, "finish_reason": self.finish_reason}


@dataclass
class VLMDetector:
    """A :class:`~recospec.ports.Detector` backed by a chat-completions VLM.

    ``spec`` holds the tasks it can be asked about (``observation.task`` picks one);
    ``interval_s`` is the spacing of the frames it is given, said in the prompt (the paper's
    15 s; the default frame history in env steps is the same 15 s at 25 steps per second).
    """

    spec: ir.Spec
    client: ChatClient
    max_tries: int = DEFAULT_TRIES
    interval_s: float | None = DEFAULT_INTERVAL_S
    variant: str = "M4"
    use_trigger_state: bool = True  # settle deferred roles on observation.state when given
    attempts: list[Attempt] = field(default_factory=list, init=False)
    last_result: CheckResult | None = field(default=None, init=False)

    needs_frames = True  # detector-eval renders frames only for detectors that look at them

    def __post_init__(self):
        if isinstance(self.max_tries, bool) or not isinstance(self.max_tries, int) or self.max_tries < 1:
            raise UsageError(f"expected max_tries >= 1, found {self.max_tries!r}")
        if self.variant not in VARIANTS:
            raise UsageError(f"expected a variant in {', '.join(VARIANTS)}, found {self.variant!r}")

    def task(self, name: str) -> ir.TaskDecl:
        task = self.spec.tasks.get(name)
        if task is None:
            known = ", ".join(sorted(self.spec.tasks)) or "none"
            raise UsageError(f"expected a task of the detector's spec ({known}), found {name!r}")
        return task

    def detect(self, observation: DetectorInput) -> dict[str, Any] | None:
        """The accepted descriptor as JSON data, or None (see the module docstring)."""
        self.attempts = []
        self.last_result = None
        task = self.task(observation.task)
        frames = list(observation.frames)
        messages = [{"role": "system", "content": prompt.system_prompt(self.spec, task)},
                    prompt.user_message(task, frames, self.interval_s, observation.instruction)]
        response_format = prompt.response_format(task)
        trigger = observation.state if self.use_trigger_state else None
        for index in range(1, self.max_tries + 1):
            try:
                reply = self.client.complete(messages, response_format)
            except VLMError as exc:
                self._record(Attempt(index, "error", error=str(exc), http_tries=exc.tries))
                return None
            result = check(self.spec, reply.content, variant=self.variant, trigger_state=trigger)
            self.last_result = result
            common = {"reply": reply.content, "http_tries": reply.http_tries,
                      "finish_reason": reply.finish_reason}
            if result.accepted:
                self._record(Attempt(index, "accepted", **common))
                return result.descriptor.to_json()
            reasons = tuple(r.model_dump(mode="json") for r in result.rejection.reasons)
            if "low_confidence" in result.rejection.codes:
                self._record(Attempt(index, "not_confident", reasons=reasons, **common))
                return None
            self._record(Attempt(index, "rejected", reasons=reasons, **common))
            messages = [*messages, prompt.echo_message(reply.content),
                        prompt.rejection_message(result.rejection)]
        log.warning("vlm detector: no accepted descriptor for task %s in %d tries", task.name,
                    self.max_tries)
        return None

    def _record(self, attempt: Attempt) -> None:
        self.attempts.append(attempt)
        level = logging.INFO if attempt.status == "accepted" else logging.WARNING
        detail = attempt.error or (
            ", ".join(f"{r['code']} at {r['field']}" for r in attempt.reasons) or "ok")
        log.log(level, "vlm detector try %d/%d: %s (%s); reply %s", attempt.index,
                self.max_tries, attempt.status, detail,
                json.dumps(attempt.reply[:200]) if attempt.reply is not None else "none")


def make_detector(spec: ir.Spec, task: str | None = None, env: Any = None,
                  confusion: Any = None, seed: int | None = None, *,
                  base_url: str | None = None, model: str | None = None,
                  api_key_env: str | None = None, timeout: float | None = None,
                  retries: int | None = None, max_tries: int | None = None,
                  interval_s: float | None = DEFAULT_INTERVAL_S) -> VLMDetector:
    """The factory ``recospec detect``, ``detector-eval`` and ``evaluate`` call.

    Same signature as the simulator detector's (``task``, ``env``, ``confusion`` and ``seed``
    are accepted and unused: the VLM sees only frames). Unset options come from
    ``$RECOSPEC_VLM_BASE_URL`` and ``$RECOSPEC_VLM_MODEL``, then the client's defaults.
    """
    import os

    from recospec.vlm import client as c

    if task is not None and task not in spec.tasks:
        raise UsageError(f"expected a task of the spec ({', '.join(sorted(spec.tasks))}), "
                         f"found {task!r}")
    chat = c.ChatClient(
        base_url or os.environ.get("RECOSPEC_VLM_BASE_URL") or c.DEFAULT_BASE_URL,
        model or os.environ.get("RECOSPEC_VLM_MODEL") or c.DEFAULT_MODEL,
        api_key_env=api_key_env or c.DEFAULT_API_KEY_ENV,
        timeout=c.DEFAULT_TIMEOUT if timeout is None else timeout,
        retries=c.DEFAULT_RETRIES if retries is None else retries,
        seed=seed,
    )
    return VLMDetector(spec, chat, max_tries=DEFAULT_TRIES if max_tries is None else max_tries,
                       interval_s=interval_s)
