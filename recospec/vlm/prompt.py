"""The recovery-analysis prompt, derived from a task's spec and nothing else.

The paper's VLM gets "the instruction and a recovery-analysis prompt q" (section 3.1) and
answers with the descriptor ``(c, z, E, rho, m)``. Everything q must say is already in the
spec: the instruction, the failure catalog (names, aliases, ``description`` lines, allowed
stages, the roles its entities fill, its reward mask), the stage vocabulary, the entities and
their labels, the goals, the components and what the mask means, the confidence threshold, and
the output keys. Writing q by hand per task would let it drift from what the compiler accepts;
building it here means a spec change shows up as a prompt diff (tests/golden/prompts/).

The conversation (OpenAI chat-completions messages):

1. ``system``: :func:`system_prompt`, the whole of q.
2. ``user``: :func:`frames_text`, then the frames as ``image_url`` parts, each labelled.
3. After a rejection: the model's reply as ``assistant``, then :func:`rejection_message`, the
   compiler's reasons as JSON, and the model answers again.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from recospec.descriptor.schema import task_output_schema
from recospec.vlm.frames import frame_offsets, image_part

if TYPE_CHECKING:  # pragma: no cover
    from recospec.descriptor.rejection import Rejection
    from recospec.lang import ir

SCHEMA_NAME_CHARS = 64  # OpenAI's limit on json_schema.name (^[a-zA-Z0-9_-]{1,64}$)


def _quoted(labels: Sequence[str]) -> str:
    return ", ".join(json.dumps(a) for a in labels)


def _mask_vector(task: ir.TaskDecl, mask: ir.Mask | None) -> list[int] | None:
    if mask is None:
        return None
    by_name = {e.component: e.value for e in mask.entries}
    return [int(by_name.get(c, 0)) for c in task.component_names]


def _expr(e: ir.Expr) -> str:
    from recospec.lang.fmt.expr import expr

    return expr(e)


def _entities_section(task: ir.TaskDecl) -> list[str]:
    lines = ["Entities of the scene. Name them in \"entities\" by name or by any quoted label:"]
    decls = sorted([*task.entities, *task.classes],
                   key=lambda d: (d.span.line, d.span.column) if d.span else (0, 0))
    for d in decls:
        labels = f": {_quoted(d.aliases)}" if d.aliases else ""
        if hasattr(d, "instances"):
            inst = ", ".join(d.instances)
            lines.append(f"- {d.name}: {d.count} entities of kind {d.kind.name} ({inst}){labels}."
                         f" The label {json.dumps(d.name)} or an alias means all {d.count}; an instance "
                         "name means that one.")
        else:
            lines.append(f"- {d.name} (kind {d.kind.name}){labels}")
    if task.goals:
        goals = "; ".join(f"{g.source.name} -> {g.target.name}" for g in task.goals)
        lines.append(f"Goals (where each object belongs): {goals}.")
    return lines


def _stages_section(task: ir.TaskDecl) -> list[str]:
    lines = [("Stages of the task. Write the name in \"stage\": the stage the robot is in "
             "(or was in when it failed), which is where the recovery starts:")]
    for s in task.stages:
        lines.append(f"- {s.name}" + (f" (also {_quoted(s.aliases)})" if s.aliases else ""))
    return lines


def _components_section(spec: ir.Spec, task: ir.TaskDecl) -> list[str]:
    names = task.component_names
    functions = spec.functions
    lines = [(f"Reward components, in mask order ({len(names)}). \"reward_mask\" has one 0/1 "
             "entry per component in this order: 1 activates the component in the recovery "
             "reward, 0 leaves it out:")]
    for i, name in enumerate(names, 1):
        fn = functions.get(name)
        params = ", ".join(f"{p.name}: {' | '.join(k.name for k in p.kinds)}"
                           for p in fn.params) if fn else ""
        doc = f" {fn.doc}" if fn is not None and fn.doc else ""
        lines.append(f"{i}. {name}({params}).{doc}")
    return lines


def _failures_section(task: ir.TaskDecl) -> list[str]:
    order = ", ".join(task.component_names)
    lines = [("Failure catalog. Write the name in \"failure\"; these are the only failures a "
             "recovery exists for:")]
    for f in task.failures:
        lines.append(f"- {f.name}: {f.description or '(no description)'}")
        if f.aliases:
            lines.append(f"  Also called: {_quoted(f.aliases)}.")
        if f.stages:
            lines.append(f"  Allowed stages: {', '.join(s.name for s in f.stages)}.")
        roles = []
        for r in f.roles:
            text = f"{r.name} ({' | '.join(k.name for k in r.kinds)}"
            text += f", one of {r.source.name})" if r.source is not None else ")"
            if r.where is not None:
                text += f" where {_expr(r.where)}"
            roles.append(text)
        if roles:
            lines.append(f"  Entities to name, by role: {'; '.join(roles)}.")
        vector = _mask_vector(task, f.mask)
        if vector is not None:
            lines.append(f"  Reward mask: {json.dumps(vector)} ({order}).")
    return lines


def system_prompt(spec: ir.Spec, task: ir.TaskDecl) -> str:
    """The recovery-analysis prompt q for ``task``: plain text, deterministic, from the spec."""
    k = len(task.component_names)
    threshold = (f" Reports below {task.min_confidence:g} are ignored: no recovery starts."
                 if task.min_confidence is not None else "")
    parts = [
        [
            ("You are the failure analyzer of a robot manipulation system. You watch the "
            "robot's camera and report whether it is in a recoverable failure, so that a "
            "recovery policy can take over. Your report is a recovery descriptor: a JSON object "
            "that a deterministic compiler checks against the task's specification and turns "
            "into a reward. It rejects anything outside the vocabulary below."),
        ],
        [f"Task: {task.name}",
         f"Instruction: {task.instruction or '(none given)'}"],
        _failures_section(task),
        _stages_section(task),
        _entities_section(task),
        _components_section(spec, task),
        [
            ("Confidence: a number from 0 to 1, how sure you are that the frames show this "
            f"failure.{threshold} If the frames show no failure from the catalog, report the "
            "closest one with confidence 0."),
        ],
        [
            ("Answer with exactly one JSON object and nothing else (no prose, no code fence), "
            "with these keys:"),
            f"- \"task\": {json.dumps(task.name)}",
            "- \"failure\": a failure name from the catalog",
            "- \"stage\": a stage name allowed for that failure",
            ("- \"entities\": the labels of the entities involved in the failure and its "
            "recovery (the gripper, the object, its target); extra ones are harmless"),
            "- \"confidence\": a number from 0 to 1",
            (f"- \"reward_mask\": {k} integers, each 0 or 1, in the order "
            f"{', '.join(task.component_names)}"),
        ],
    ]
    return "\n\n".join("\n".join(p) for p in parts) + "\n"


def frames_text(task: ir.TaskDecl, count: int, interval_s: float | None) -> str:
    """The user turn's text before the images: what the frames are and what to do."""
    if count == 0:
        return (f"No camera frames are available for task {task.name}. Report the failure "
                "as one JSON object; with nothing to see, use confidence 0.")
    spacing = f", {interval_s:g} s apart" if interval_s is not None and count > 1 else ""
    return (f"The last {count} camera frame{'s' if count != 1 else ''} of task {task.name}, "
            f"oldest first{spacing}; the last one is now. Which failure from the catalog, if "
            "any, do they show? Answer with one JSON object.")


def user_message(task: ir.TaskDecl, frames: Sequence[Any], interval_s: float | None,
                 instruction: str | None = None) -> dict:
    """The user turn: the text, then each frame as a PNG ``image_url`` part after its label.

    ``instruction`` is the one the robot was given; it is repeated here only when it differs
    from the spec's (the system prompt already holds that one).
    """
    text = frames_text(task, len(frames), interval_s)
    if instruction and instruction.strip() != (task.instruction or "").strip():
        text = f"The robot's instruction this episode: {instruction.strip()}\n{text}"
    content: list[dict] = [{"type": "text", "text": text}]
    for label, frame in zip(frame_offsets(len(frames), interval_s), frames):
        content.append({"type": "text", "text": f"Frame {label}:"})
        content.append(image_part(frame))
    return {"role": "user", "content": content}


def messages(spec: ir.Spec, task: ir.TaskDecl, frames: Sequence[Any],
             interval_s: float | None) -> list[dict]:
    """The first request's messages: the system prompt and the frames."""
    return [{"role": "system", "content": system_prompt(spec, task)},
            user_message(task, frames, interval_s)]


MAX_REASONS = 20  # reasons sent back per re-prompt; the rest are counted, not sent
MAX_REASON_CHARS = 1000  # a reason's JSON beyond this has its long strings cut
MAX_ECHO_CHARS = 16_000  # the model's rejected reply, as resent in the assistant turn


def _cut(text: str, limit: int) -> str:
    if len(text) <= limit:
        return text
    return text[:limit] + f"... [cut: {len(text) - limit} more characters]"


def _bounded(reason: dict) -> dict:
    if len(json.dumps(reason)) <= MAX_REASON_CHARS:
        return reason
    out = {}
    for key, value in reason.items():
        if not isinstance(value, (str, int, float, bool, type(None))):
            value = json.dumps(value)
        out[key] = _cut(value, 200) if isinstance(value, str) else value
    return out


def echo_message(reply: str) -> dict:
    """The model's rejected reply as the assistant turn of the re-prompt, cut to
    :data:`MAX_ECHO_CHARS` so a huge reply cannot grow every later request."""
    return {"role": "assistant", "content": _cut(reply, MAX_ECHO_CHARS)}


def rejection_message(rejection: Rejection) -> dict:
    """The follow-up user turn after the compiler rejected the model's descriptor.

    The reasons go back as JSON, as the compiler produced them (code, field, value, message,
    hint): docs/rejections.md says a loop may hand them back verbatim, and must not repair the
    reply itself. Bounded: at most :data:`MAX_REASONS` reasons, each at most about
    :data:`MAX_REASON_CHARS` characters (long strings cut), the rest counted.
    """
    reasons = [_bounded(r.model_dump(mode="json")) for r in rejection.reasons[:MAX_REASONS]]
    more = len(rejection.reasons) - len(reasons)
    text = (
        "The compiler rejected your descriptor. "
        + ("Every reason" if not more else f"The first {len(reasons)} reasons") +
        ", as JSON (code, field, value, message, hint):\n" + json.dumps(reasons, indent=1) + "\n"
        + (f"({more} more reasons of the same kinds are not shown.)\n" if more else "")
        + "Answer again with one corrected JSON object in the same format, using only the "
        "names and labels of the instructions."
    )
    return {"role": "user", "content": text}


def response_format(task: ir.TaskDecl) -> dict:
    """The structured-output format: the task's descriptor JSON Schema, strict."""
    name = f"recovery_descriptor_{task.name}"[:SCHEMA_NAME_CHARS]
    return {"type": "json_schema",
            "json_schema": {"name": name, "schema": task_output_schema(task), "strict": True}}


def prompt_text(spec: ir.Spec, task: ir.TaskDecl, count: int, interval_s: float | None) -> str:
    """The whole first request as text, images shown as placeholders (golden files, docs)."""
    user = [frames_text(task, count, interval_s)]
    user += [f"Frame {label}: [image]" for label in frame_offsets(count, interval_s)]
    return (f"=== system ===\n{system_prompt(spec, task)}\n=== user ===\n" + "\n".join(user)
            + "\n")


__all__ = [
    "frames_text",
    "messages",
    "prompt_text",
    "rejection_message",
    "response_format",
    "system_prompt",
    "user_message",
]
