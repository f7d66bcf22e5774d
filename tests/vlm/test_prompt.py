"""The recovery-analysis prompt: golden per shipped task, complete, and from the spec alone.

``tests/golden/prompts/<task>.txt`` is the whole first request as text (images as
placeholders). Regenerate after a deliberate change with
``RECOSPEC_UPDATE_GOLDEN=1 python -m pytest tests/vlm/test_prompt.py`` and review the diff.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from recospec.descriptor.rejection import REJECTION_CODES, Reason, Rejection
from recospec.descriptor.schema import entity_labels, task_output_schema
from recospec.lang.loader import load, shipped_specs_dir
from recospec.vlm import prompt

GOLDEN = Path(__file__).resolve().parents[1] / "golden" / "prompts"
UPDATE = os.environ.get("RECOSPEC_UPDATE_GOLDEN") == "1"


def shipped_tasks():
    out = []
    for path in sorted(shipped_specs_dir().glob("*.reco")):
        if path.name == "stdlib.reco":
            continue
        result = load(path)
        assert result.ok, path
        out += [(name, result.spec) for name in result.spec.tasks]
    return out


TASKS = shipped_tasks()


@pytest.mark.parametrize(("name", "spec"), TASKS, ids=[n for n, _ in TASKS])
def test_golden_prompt(name, spec):
    text = prompt.prompt_text(spec, spec.tasks[name], 5, 15.0)
    golden = GOLDEN / f"{name}.txt"
    if UPDATE:
        GOLDEN.mkdir(parents=True, exist_ok=True)
        golden.write_text(text, encoding="utf-8")
    assert golden.is_file(), "no golden prompt; run with RECOSPEC_UPDATE_GOLDEN=1"
    assert text == golden.read_text(encoding="utf-8")


def test_every_golden_prompt_is_a_shipped_task():
    assert {p.stem for p in GOLDEN.glob("*.txt")} == {n for n, _ in TASKS}


@pytest.mark.parametrize(("name", "spec"), TASKS, ids=[n for n, _ in TASKS])
def test_prompt_names_the_whole_vocabulary(name, spec):
    task = spec.tasks[name]
    text = prompt.system_prompt(spec, task)
    assert task.instruction in text
    for f in task.failures:
        assert f"- {f.name}: {f.description}" in text
        for alias in f.aliases:
            assert json.dumps(alias) in text
        assert f"Allowed stages: {', '.join(s.name for s in f.stages)}." in text
    for s in task.stages:
        assert f"- {s.name}" in text
        for alias in s.aliases:
            assert json.dumps(alias) in text
    for label in entity_labels(task):
        assert label in text
    for i, c in enumerate(task.component_names, 1):
        assert f"{i}. {c}(" in text
    assert f"{len(task.component_names)} integers, each 0 or 1" in text
    for key in ("task", "failure", "stage", "entities", "confidence", "reward_mask"):
        assert f'- "{key}":' in text
    if task.min_confidence is not None:
        assert f"below {task.min_confidence:g}" in text


def test_a_spec_change_is_a_prompt_change():
    path = shipped_specs_dir() / "soda_can_disposal.reco"
    source = path.read_text(encoding="utf-8")
    old = "The gripper holds a can above or beside the trash can but never lets go."
    assert old in source
    edited = source.replace(old, "A can is stuck in the closed gripper.")
    result = load(path, text=edited)
    assert result.ok
    text = prompt.system_prompt(result.spec, result.spec.tasks["soda_can_disposal"])
    assert "- can_held_not_released: A can is stuck in the closed gripper." in text
    assert old not in text


def test_response_format_is_the_task_schema_strict():
    name, spec = next(t for t in TASKS if t[0] == "sorting_vegetables")
    task = spec.tasks[name]
    fmt = prompt.response_format(task)
    assert fmt == {"type": "json_schema", "json_schema": {
        "name": "recovery_descriptor_sorting_vegetables", "schema": task_output_schema(task),
        "strict": True}}


def test_user_message_labels_each_frame_and_images_are_png(frames):
    name, spec = next(t for t in TASKS if t[0] == "soda_can_disposal")
    msg = prompt.user_message(spec.tasks[name], frames, 15.0)
    parts = msg["content"]
    labels = [p["text"] for p in parts[1::2]]
    assert labels == ["Frame t-60s:", "Frame t-45s:", "Frame t-30s:", "Frame t-15s:",
                      "Frame t (now):"]
    urls = [p["image_url"]["url"] for p in parts[2::2]]
    assert len(urls) == 5 and all(u.startswith("data:image/png;base64,") for u in urls)
    assert "15 s apart" in parts[0]["text"]


def test_a_different_instruction_is_repeated(frames):
    name, spec = next(t for t in TASKS if t[0] == "soda_can_disposal")
    task = spec.tasks[name]
    same = prompt.user_message(task, frames, 15.0, task.instruction)
    other = prompt.user_message(task, frames, 15.0, "Put only the red can in the bin.")
    assert "instruction" not in same["content"][0]["text"]
    assert "Put only the red can in the bin." in other["content"][0]["text"]


reasons = st.builds(
    Reason,
    code=st.sampled_from(REJECTION_CODES),
    field=st.sampled_from(["$", "$.failure", "$.entities[1]", "$.reward_mask[3]"]),
    value=st.none() | st.text(max_size=20) | st.integers() | st.lists(st.text(max_size=5), max_size=3),
    message=st.text(min_size=1, max_size=40),
    hint=st.none() | st.text(max_size=40),
)


@given(st.lists(reasons, min_size=1, max_size=5))
def test_rejection_message_carries_every_reason_as_json(items):
    msg = prompt.rejection_message(Rejection(reasons=tuple(items)))
    text = msg["content"]
    back = json.loads(text[text.index("["): text.rindex("]") + 1])
    assert back == [r.model_dump(mode="json") for r in items]
    assert msg["role"] == "user"
