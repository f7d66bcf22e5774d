"""Every example under examples/descriptors/ goes through ``recospec check`` and gets its verdict.

The file names are the expectations (examples/descriptors/README.md):

- ``<task>/accepted_<failure>[_<variant>].json`` is accepted as ``<failure>``, with the
  failure's own mask;
- ``<task>/rejected_<code>[_<detail>][_with_<code>...].json`` is rejected with exactly the
  named codes;
- ``*.jsonl`` are JSON Lines; their per-line verdicts are listed in ``JSONL_EXPECTED``;
- ``specs/*.reco`` are extra specs (passed as ``--search-path``), ``triggers/*.json`` trigger
  states for ``--trigger``.

``too_large`` is the one code without a committed file (a file over 1 MiB does not belong in
the repository): :func:`test_too_large_is_generated` writes it to a temporary directory.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from recospec.cli import main
from recospec.descriptor.rejection import REJECTION_CODES
from recospec.lang.specindex import spec_for

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples" / "descriptors"
SPECS = EXAMPLES / "specs"
TRIGGERS = EXAMPLES / "triggers"
REJECTIONS_DOC = ROOT / "docs" / "rejections.md"
SHIPPED_TASKS = ("sorting_vegetables", "soda_can_disposal", "toolbox_organization")

# line -> None for accepted, else the set of codes that line's rejection must have
JSONL_EXPECTED: dict[str, dict[int, set[str] | None]] = {
    "vlm_replies_mixed.jsonl": {
        1: None,
        2: {"low_confidence"},
        3: None,
        4: {"invalid_json"},
        6: {"unknown_failure"},
        7: None,
    },
}


def _files(pattern: str) -> list[Path]:
    return sorted(p for p in EXAMPLES.rglob(pattern) if p.is_file())


def descriptor_files() -> list[Path]:
    """The single-descriptor examples: ``accepted_*`` and ``rejected_*`` in a task folder."""
    return [p for p in _files("*.json") if p.name.startswith(("accepted_", "rejected_"))]


ACCEPTED = [p for p in descriptor_files() if p.name.startswith("accepted_")]
REJECTED = [p for p in descriptor_files() if p.name.startswith("rejected_")]


def _id(path: Path) -> str:
    return str(path.relative_to(EXAMPLES))


def expected_codes(path: Path) -> set[str]:
    """``rejected_low_confidence_with_mask_length`` -> {"low_confidence", "mask_length"}."""
    stem = path.stem.removeprefix("rejected_")
    codes = set()
    for part in stem.split("_with_"):
        matches = [c for c in REJECTION_CODES if part == c or part.startswith(c + "_")]
        if not matches:
            raise ValueError(f"{path.name}: {part!r} does not start with a rejection code")
        codes.add(max(matches, key=len))
    return codes


def run_check(capsys, *args: str) -> tuple[int, list[dict]]:
    """``recospec check --json --search-path SPECS ARGS`` in-process: exit code, parsed lines."""
    capsys.readouterr()
    rc = main(["check", "--json", "--search-path", str(SPECS), *args])
    out = capsys.readouterr().out
    lines = [json.loads(line) for line in out.splitlines() if line.strip()]
    assert all(isinstance(obj, dict) for obj in lines)
    return rc, lines


def _spec(task: str):
    spec = spec_for(task, search_path=[SPECS])
    assert spec is not None, task
    return spec


# ---- the directory itself ---------------------------------------------------------------------


def test_every_file_is_an_example_a_spec_or_a_trigger():
    known = set(descriptor_files()) | {EXAMPLES / name for name in JSONL_EXPECTED}
    known |= set(_files("*.reco")) | set(TRIGGERS.glob("*.json")) | {EXAMPLES / "README.md"}
    stray = [_id(p) for p in _files("*") if p not in known]
    assert stray == []
    assert all(p.parent == SPECS for p in _files("*.reco"))
    assert sorted(p.name for p in _files("*.jsonl")) == sorted(JSONL_EXPECTED)


def test_every_failure_of_the_three_tasks_has_an_accepted_example():
    for task in SHIPPED_TASKS:
        failures = [f.name for f in _spec(task).tasks[task].failures]
        names = [p.stem for p in ACCEPTED if p.parent.name == task]
        missing = [f for f in failures if not any(n.startswith(f"accepted_{f}") for n in names)]
        assert missing == [], task


def test_every_rejection_code_has_an_example():
    covered = set().union(*(expected_codes(p) for p in REJECTED))
    assert covered == set(REJECTION_CODES) - {"too_large"}  # too_large: generated below


def test_unknown_stage_examples_cover_vocabulary_and_failure(capsys):
    messages = []
    for path in REJECTED:
        if "unknown_stage" in expected_codes(path):
            _, (out,) = run_check(capsys, str(path))
            messages += [r["message"] for r in out["reasons"] if r["code"] == "unknown_stage"]
    assert any("allowed for failure" in m for m in messages)
    assert any("allowed for failure" not in m for m in messages)


# ---- one example at a time --------------------------------------------------------------------


@pytest.mark.parametrize("path", ACCEPTED, ids=_id)
def test_accepted_example(capsys, path: Path):
    rc, lines = run_check(capsys, str(path))
    assert rc == 0
    (out,) = lines
    assert out["accepted"] is True, out.get("reasons")
    plan = out["plan"]
    assert plan["task"] == path.parent.name
    assert path.stem.startswith(f"accepted_{plan['failure']}")
    failure = _spec(plan["task"]).tasks[plan["task"]].failure(plan["failure"])
    assert plan["mask"] == list(failure.mask.vector)  # the failure's own mask
    assert plan["terms"]


@pytest.mark.parametrize("path", REJECTED, ids=_id)
def test_rejected_example(capsys, path: Path):
    rc, lines = run_check(capsys, str(path))
    assert rc == 1
    (out,) = lines
    assert out["accepted"] is False
    assert "plan" not in out
    codes = {r["code"] for r in out["reasons"]}
    assert codes == expected_codes(path)
    for reason in out["reasons"]:
        assert reason["field"].startswith("$")
        assert reason["message"].startswith("expected ")


@pytest.mark.parametrize("name", sorted(JSONL_EXPECTED))
def test_json_lines_example(capsys, name: str):
    rc, lines = run_check(capsys, str(EXAMPLES / name))
    expected = JSONL_EXPECTED[name]
    assert rc == (0 if all(v is None for v in expected.values()) else 1)
    assert [o["line"] for o in lines] == sorted(expected)
    for out in lines:
        codes = expected[out["line"]]
        assert out["accepted"] is (codes is None)
        if codes is not None:
            assert {r["code"] for r in out["reasons"]} == codes


def test_too_large_is_generated(capsys, tmp_path):
    """A VLM that pastes the camera image into the reply: over 1 MiB, refused unread."""
    blob = "iVBORw0KGgo" + "A" * (1 << 20)
    descriptor = {"task": "soda_can_disposal", "failure": "fallen can", "stage": "reach",
                  "entities": ["gripper", "soda can", blob], "confidence": 0.9,
                  "reward_mask": [1, 1, 1, 0]}
    path = tmp_path / "rejected_too_large.json"
    path.write_text(json.dumps(descriptor), encoding="utf-8")
    rc, (out,) = run_check(capsys, str(path))
    assert rc == 1
    assert [r["code"] for r in out["reasons"]] == ["too_large"]
    assert expected_codes(path) == {"too_large"}


# ---- trigger states ---------------------------------------------------------------------------

HELD = EXAMPLES / "soda_can_disposal" / "accepted_can_held_not_released.json"


def test_trigger_state_settles_the_deferred_role(capsys):
    trigger = TRIGGERS / "soda_can_disposal_one_can_held.json"
    rc, (out,) = run_check(capsys, "--trigger", str(trigger), str(HELD))
    assert rc == 0
    assert out["bindings"] == [{"obj": "can_2", "target": "trash_can"}]


def test_trigger_state_with_two_held_cans_is_ambiguous(capsys):
    """The static check defers `obj`; a trigger state where two cans are held cannot decide."""
    trigger = TRIGGERS / "soda_can_disposal_two_cans_held.json"
    rc, (out,) = run_check(capsys, "--trigger", str(trigger), str(HELD))
    assert rc == 1
    assert [r["code"] for r in out["reasons"]] == ["ambiguous_entity"]
    assert out["reasons"][0]["value"] == ["can_1", "can_2"]


# ---- the command line, as a user runs it ------------------------------------------------------


def test_python_m_recospec_check_over_the_whole_directory():
    inputs = [*descriptor_files(), *(EXAMPLES / name for name in sorted(JSONL_EXPECTED))]
    proc = subprocess.run(
        [sys.executable, "-m", "recospec", "check", "--quiet", "--search-path", str(SPECS),
         *map(str, inputs)],
        check=False, capture_output=True, text=True, cwd=ROOT, timeout=120,
    )
    assert proc.returncode == 1, proc.stderr
    lines_ok = sum(v is None for e in JSONL_EXPECTED.values() for v in e.values())
    lines_bad = sum(v is not None for e in JSONL_EXPECTED.values() for v in e.values())
    accepted, rejected = len(ACCEPTED) + lines_ok, len(REJECTED) + lines_bad
    assert proc.stdout.splitlines()[-1] == f"{accepted} accepted, {rejected} rejected"
    for path in descriptor_files():
        verdict = path.name.split("_", 1)[0]
        assert f"{verdict} {path}" in proc.stdout


# ---- docs/rejections.md shows real output -----------------------------------------------------

_JSON_BLOCK = re.compile(r"^ *```json\n(.*?)^ *```", re.DOTALL | re.MULTILINE)
_EXAMPLE_REF = re.compile(r"`(\w+/(?:accepted|rejected)_\w+\.json)")
_TRIGGER_REF = re.compile(r"--trigger examples/descriptors/(triggers/\w+\.json)")


def _doc_examples() -> list[tuple[str, str | None, dict]]:
    """(example file, trigger file, pasted output) for each JSON block that names its file."""
    text = REJECTIONS_DOC.read_text(encoding="utf-8")
    out, start = [], 0
    for match in _JSON_BLOCK.finditer(text):
        before = text[start:match.start()]
        start = match.end()
        refs = _EXAMPLE_REF.findall(before)
        if refs:
            trigger = _TRIGGER_REF.findall(before)
            out.append((refs[-1], trigger[-1] if trigger else None, json.loads(match.group(1))))
    return out


def test_rejections_doc_has_a_section_per_code():
    text = REJECTIONS_DOC.read_text(encoding="utf-8")
    assert re.findall(r"^### `(\w+)`$", text, re.MULTILINE) == list(REJECTION_CODES)


@pytest.mark.parametrize("ref, trigger, pasted", _doc_examples(), ids=lambda v: str(v)[:60])
def test_rejections_doc_output_is_what_check_prints(capsys, ref, trigger, pasted):
    args = ["--trigger", str(EXAMPLES / trigger)] if trigger else []
    _, (out,) = run_check(capsys, *args, str(EXAMPLES / ref))
    out.pop("source")
    out.pop("line")
    assert out == pasted
