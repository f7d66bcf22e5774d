"""Class 11: large hostile inputs cost bounded work (timings: benchmarks/bench_hostile_inputs.py).

The attacks: 76,000 near-miss labels in one descriptor (a did-you-mean search and three printed
lines each: 4.8 s); JSON Lines of descriptors at about 5 s per MiB (every line checked and its
trace rendered through rich markup, even when it repeats one a line before). Here the inputs
are small and nothing is timed: the tests count the work (hint searches, compiler runs) and
check that the answers are still right, line for line.
"""

from __future__ import annotations

import difflib
import json

import pytest
from security_helpers import GOOD_DESC, TRACE_DESC, cli

from recospec.descriptor.rejection import MAX_REASONS_PER_CODE

N = 3000  # far past the cap, small enough to be quick


@pytest.fixture
def searches(monkeypatch):
    """Count every did-you-mean search (difflib.get_close_matches) made while checking."""
    calls = []
    real = difflib.get_close_matches

    def counted(*args, **kwargs):
        calls.append(args[0])
        return real(*args, **kwargs)

    monkeypatch.setattr(difflib, "get_close_matches", counted)
    return calls


def _near_misses(n: int) -> list[str]:
    return [f"brocoli{i}" for i in range(n)]


def _check_json(capsys, tmp_path, data, *argv):
    path = tmp_path / "d.json"
    path.write_text(json.dumps(data) if not isinstance(data, str) else data)
    code, out, err = cli(capsys, "check", "--json", *argv, path)
    assert err == "" or "Traceback" not in err
    return code, [json.loads(line) for line in out.splitlines()]


def test_near_miss_labels_cost_a_bounded_number_of_hint_searches(tmp_path, capsys, searches):
    data = json.loads(GOOD_DESC.read_text())
    data["entities"] = [*data["entities"], *_near_misses(N)]
    code, [report] = _check_json(capsys, tmp_path, data)
    assert code == 1
    unresolved = [r for r in report["reasons"] if r["code"] == "unresolved_entity"]
    assert len(unresolved) == MAX_REASONS_PER_CODE + 1
    listed, more = unresolved[:-1], unresolved[-1]
    assert [r["value"] for r in listed] == _near_misses(MAX_REASONS_PER_CODE)
    assert all("did you mean" in r["hint"] for r in listed)
    assert more["value"] == N - MAX_REASONS_PER_CODE and more["field"] == "$.entities"
    assert f"$.entities[{4 + MAX_REASONS_PER_CODE}] .. $.entities[{3 + N}]" in more["message"]
    assert len(searches) <= MAX_REASONS_PER_CODE


def test_hints_are_remembered_across_descriptors(tmp_path, capsys, searches):
    lines = []
    for i in range(200):
        data = json.loads(GOOD_DESC.read_text())
        data["entities"] = [*data["entities"], *_near_misses(10)]
        data["confidence"] = 0.9 + i / 10_000  # no two lines equal
        lines.append(json.dumps(data))
    code, reports = _check_json(capsys, tmp_path, "\n".join(lines) + "\n")
    assert code == 1 and len(reports) == 200
    assert all(len(r["reasons"]) == 10 for r in reports)
    assert len(searches) <= 10


def test_thousands_of_bad_fields_are_listed_to_the_cap_and_counted(tmp_path, capsys, searches):
    data = json.loads(GOOD_DESC.read_text())
    data["entities"] = list(range(N))  # numbers, not labels
    data.update({f"key{i}": 0 for i in range(N)})  # unknown keys, each with a hint search
    code, [report] = _check_json(capsys, tmp_path, data)
    assert code == 1
    schema = [r for r in report["reasons"] if r["code"] == "schema"]
    unknown = [r for r in schema if r["field"].startswith("$.key")]
    entities = [r for r in schema if r["field"].startswith("$.entities")]
    assert len(unknown) == MAX_REASONS_PER_CODE and len(entities) == MAX_REASONS_PER_CODE + 1
    summaries = [r for r in schema if r["value"] == N - MAX_REASONS_PER_CODE and
                 "more" in r["message"]]
    assert [r["field"] for r in summaries] == ["$", "$.entities"]
    assert len(searches) <= MAX_REASONS_PER_CODE


def test_a_mask_of_thousands_of_non_binary_entries_is_bounded(tmp_path, capsys):
    data = json.loads(GOOD_DESC.read_text())
    data["reward_mask"] = [2] * 4  # the right length, every entry wrong
    code, [few] = _check_json(capsys, tmp_path, data)
    assert [r["code"] for r in few["reasons"]] == ["mask_not_binary"] * 4
    data["reward_mask"] = [2] * N
    code, [report] = _check_json(capsys, tmp_path, data)
    assert code == 1
    codes = [r["code"] for r in report["reasons"]]
    assert codes.count("mask_not_binary") <= MAX_REASONS_PER_CODE + 1
    assert len(report["reasons"]) <= 2 * MAX_REASONS_PER_CODE


def test_json_lines_are_checked_once_per_distinct_descriptor_and_reported_per_line(
        tmp_path, capsys, monkeypatch):
    from recospec.cli.commands import _common

    runs = []
    real = _common.check
    monkeypatch.setattr(_common, "check", lambda *a, **k: runs.append(1) or real(*a, **k))
    good = json.loads(GOOD_DESC.read_text())
    low = {**good, "confidence": 0.01}  # the same but for a confidence under the threshold
    lines = []
    for i in range(300):
        lines.append(json.dumps({**good, "confidence": round(0.9 + i / 10_000, 4)}))
        if i % 100 == 50:
            lines.append(json.dumps(low))
        if i % 7 == 0:
            lines.append(TRACE_DESC.read_text().strip())
    path = tmp_path / "many.jsonl"
    path.write_text("\n".join(lines) + "\n")
    code, out, err = cli(capsys, "check", "--json", path)
    assert code == 1, err
    reports = [json.loads(line) for line in out.splitlines()]
    assert [r["line"] for r in reports] == list(range(1, len(lines) + 1))
    for line, report in zip(lines, reports):
        confidence = json.loads(line)["confidence"]
        if confidence < 0.5:
            assert [r["code"] for r in report["reasons"]] == ["low_confidence"]
        else:
            assert report["accepted"] and report["plan"]["confidence"] == confidence
    assert len(runs) <= 6  # the three distinct descriptors (and a low one), not every line
    # the text report agrees with the JSON one, line for line
    code, out, err = cli(capsys, "check", "--quiet", path)
    verdicts = [ln.split()[0] for ln in out.splitlines() if ln.startswith(("accepted", "rejected"))]
    assert verdicts == ["accepted" if r["accepted"] else "rejected" for r in reports]
