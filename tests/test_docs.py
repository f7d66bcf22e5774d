"""The user documentation's examples are real: every ```reco block lints, the tutorial's files load.

Every block is a whole file and must load (parse, resolve its imports, pass the semantic
checks) with no error. Two markers on the line before a block relax that:
``<!-- fragment -->`` (a tutorial step showing one piece: it must parse) and
``<!-- expect-error: CODE -->`` (a deliberately broken example: it must fail, with errors of
that diagnostic code and no other, so the example shows exactly the mistake the text means).
The language reference must also show every construct of the grammar, so a grammar rule that
no example exercises fails here. Output the tutorial pastes (lint diagnostics, rejections, the
fmt diff) is regenerated and compared, so the docs cannot drift from the tools.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

import pytest
from lark import Tree

from recospec.errors import RecoSyntaxError
from recospec.lang.diagnostics import has_errors
from recospec.lang.fmt import format_text
from recospec.lang.loader import load, load_spec
from recospec.lang.lower import parse_module
from recospec.lang.parser import get_parser, parse_text
from recospec.reward.settle import check

ROOT = Path(__file__).resolve().parent.parent
DOCS = ("docs/language.md", "docs/tutorial.md")
TUTORIAL_DIR = ROOT / "examples" / "tutorial"

_FENCE = re.compile(r"^```reco[ \t]*\n(.*?)^```[ \t]*$", re.DOTALL | re.MULTILINE)
_MARKER = re.compile(r"<!-- (fragment|expect-error: ([a-z-]+)) -->")


@dataclass(frozen=True)
class Block:
    doc: str
    line: int
    text: str
    marker: str  # "whole" (must load cleanly), "fragment" (must parse) or "expect-error"
    code: str | None = None  # the diagnostic code an expect-error block must produce

    @property
    def name(self) -> str:
        return f"{self.doc}:{self.line}"


def _blocks(doc: str) -> list[Block]:
    text = (ROOT / doc).read_text(encoding="utf-8")
    out = []
    for match in _FENCE.finditer(text):
        before = text[: match.start()].rstrip().rsplit("\n", 1)[-1].strip()
        line = text.count("\n", 0, match.start()) + 1
        marker = _MARKER.fullmatch(before)
        kind = "whole" if marker is None else marker.group(1).split(":")[0]
        out.append(Block(doc, line, match.group(1), kind, marker and marker.group(2)))
    return out


BLOCKS = [b for doc in DOCS for b in _blocks(doc)]


def test_each_doc_has_examples():
    counts = {doc: sum(1 for b in BLOCKS if b.doc == doc) for doc in DOCS}
    assert counts["docs/language.md"] >= 20, counts
    assert counts["docs/tutorial.md"] >= 3, counts


def _load_block(block: Block):
    """Load a block as if it were a file beside the tutorial's, so its imports resolve."""
    return load(TUTORIAL_DIR / "_doc_block.reco", [TUTORIAL_DIR], text=block.text)


def _rendered(result) -> list[str]:
    return [d.render(result.sources.get(d.span.file) if d.span else None)
            for d in result.diagnostics if d.level == "error"]


@pytest.mark.parametrize("block", [b for b in BLOCKS if b.marker == "whole"], ids=lambda b: b.name)
def test_block_loads_cleanly(block: Block):
    result = _load_block(block)
    assert result.spec is not None and not has_errors(result.diagnostics), _rendered(result)


@pytest.mark.parametrize(
    "block", [b for b in BLOCKS if b.marker == "fragment"], ids=lambda b: b.name
)
def test_fragment_parses(block: Block):
    _module, diagnostics = parse_module(block.text, block.name)
    assert not has_errors(diagnostics), [d.render(block.text) for d in diagnostics]


@pytest.mark.parametrize(
    "block", [b for b in BLOCKS if b.marker == "expect-error"], ids=lambda b: b.name
)
def test_broken_block_fails_as_the_text_says(block: Block):
    try:
        parse_module(block.text, block.name)
    except RecoSyntaxError as exc:
        codes = {exc.diagnostic.code}
    else:
        result = _load_block(block)
        codes = {d.code for d in result.diagnostics if d.level == "error"}
    assert codes == {block.code}, f"{block.name}: expected only {block.code}, found {codes}"


# Rules that the grammar always inlines (``?rule`` whose every alternative is a single child
# or carries an alias), so no syntax tree ever holds a node of that name.
_INLINED = {"item", "task_item", "failure_item", "entity_item", "rubric_item", "bind_item", "reg_item", "expr",
            "not_expr", "unary", "postfix", "atom", "start_item"}


def _grammar_rule_names() -> set[str]:
    names = set()
    for rule in get_parser().rules:
        names.add(rule.alias or rule.origin.name)
    return {n for n in names if not n.startswith("_")} - _INLINED


def test_reference_exercises_every_grammar_rule():
    seen: set[str] = set()
    for block in BLOCKS:
        if block.doc == "docs/language.md" and block.marker != "expect-error":
            tree = parse_text(block.text, block.name)
            seen.update(t.data for t in tree.iter_subtrees() if isinstance(t, Tree))
    missing = _grammar_rule_names() - seen
    assert not missing, f"docs/language.md has no example of: {sorted(missing)}"


TUTORIAL_FILES = sorted(TUTORIAL_DIR.glob("*.reco"))


def test_tutorial_files_exist():
    names = {p.name for p in TUTORIAL_FILES}
    assert {"mug_stowing.reco", "stowing_gates.reco"} <= names


@pytest.mark.parametrize("path", TUTORIAL_FILES, ids=lambda p: p.name)
def test_tutorial_file_loads_cleanly(path: Path):
    result = load(path)
    assert result.spec is not None and not has_errors(result.diagnostics), _rendered(result)


# ---- the tutorial shows real files and real output ---------------------------------------------

TUTORIAL_MD = (ROOT / "docs" / "tutorial.md").read_text(encoding="utf-8")
TASK_FILE = "examples/tutorial/mug_stowing.reco"

# (what the finished file says, the tutorial's deliberate mistake, the code the linter reports)
MISTAKES = [
    ("gate release, close: not holding(obj)", "gate release close: not holding(obj)",
     "syntax-unexpected-token"),
    ("gate *: not any(m in mug: in_doorway(m, cabinet)) and contact_before_articulation(door)",
     "gate *: inside(obj, target) and contact_before_articulation(door)",
     "gate-unbound-role"),
]


def test_tutorial_shows_the_gate_file_as_shipped():
    shipped = (TUTORIAL_DIR / "stowing_gates.reco").read_text(encoding="utf-8")
    assert any(b.text == shipped for b in BLOCKS if b.doc == "docs/tutorial.md")


@pytest.mark.parametrize("good, bad, code", MISTAKES, ids=[m[2] for m in MISTAKES])
def test_tutorial_shows_the_linters_real_diagnostics(monkeypatch, good, bad, code):
    monkeypatch.chdir(ROOT)  # the tutorial runs the linter from the repository root
    source = (ROOT / TASK_FILE).read_text(encoding="utf-8")
    assert source.count(good) == 1
    broken = source.replace(good, bad)
    result = load(TASK_FILE, text=broken)
    errors = [d for d in result.diagnostics if d.level == "error"]
    assert {d.code for d in errors} == {code}
    for d in errors:
        assert d.render(broken) in TUTORIAL_MD, d.render(broken)


def _descriptor(**changes) -> dict:
    data = json.loads((TUTORIAL_DIR / "door_closed_on_mug.json").read_text(encoding="utf-8"))
    return {**data, **changes}


def test_tutorial_descriptor_is_accepted_and_the_trigger_state_picks_the_blocking_mug():
    spec = load_spec(ROOT / TASK_FILE)
    static = check(spec, _descriptor())
    assert static.accepted and static.plan.deferred == ("obj",)
    trigger = json.loads((TUTORIAL_DIR / "door_closed_on_mug_trigger.json").read_text())
    settled = check(spec, _descriptor(), trigger_state=trigger)
    assert settled.accepted and settled.bindings[0]["obj"] == "mug_2"
    door_shut = check(spec, _descriptor(), trigger_state={**trigger, "angle": {"cabinet_door": 0}})
    assert door_shut.rejection.codes == ("missing_role",)  # the scene shows no such failure
    assert f'"{door_shut.rejection.reasons[0].hint}"' in TUTORIAL_MD


@pytest.mark.parametrize(
    "changes",
    [{"stage": "transport"}, {"confidence": 0.3}, {"reward_mask": [1, 1, 1]},
     {"entities": ["gripper", "mug", "cabinet door"]}],
    ids=["unknown_stage", "low_confidence", "mask_length", "missing_role"],
)
def test_tutorial_shows_the_real_rejections(changes):
    result = check(load_spec(ROOT / TASK_FILE), _descriptor(**changes))
    assert not result.accepted
    for reason in result.rejection.reasons:
        assert f"[{reason.code}] {reason.field}: {reason.message}" in TUTORIAL_MD


def _diff_hunks(markdown: str) -> list[tuple[str, str]]:
    """(removed lines, added lines) of each run of -/+ lines in the tutorial's ```diff block."""
    block = re.search(r"^```diff\n(.*?)^```$", markdown, re.DOTALL | re.MULTILINE).group(1)
    hunks, minus, plus = [], [], []
    for line in [*block.splitlines(), " "]:
        if line[:1] in "-+":
            (minus if line[0] == "-" else plus).append(line[1:])
        elif minus or plus:
            hunks.append(("\n".join(minus), "\n".join(plus)))
            minus, plus = [], []
    return hunks


def test_tutorial_files_are_formatted_and_the_fmt_diff_is_real():
    finished = (ROOT / TASK_FILE).read_text(encoding="utf-8")
    for path in TUTORIAL_FILES:
        text = path.read_text(encoding="utf-8")
        assert format_text(text, str(path)) == text, f"{path.name}: run recospec fmt"
    hand_written = finished
    hunks = _diff_hunks(TUTORIAL_MD)
    assert len(hunks) == 2
    steps = "\n".join(b.text for b in BLOCKS if b.doc == "docs/tutorial.md")
    for before, after in hunks:
        assert all(line in steps for line in before.splitlines()), before  # as steps wrote it
        assert hand_written.count(after) == 1, after
        hand_written = hand_written.replace(after, before)
    assert format_text(hand_written, TASK_FILE) == finished


def _console_blocks(markdown: str, command: str) -> list[list[str]]:
    """The output lines of each ```console block that runs ``command`` (``...`` elides lines)."""
    blocks = re.findall(r"^```console\n(.*?)^```$", markdown, re.DOTALL | re.MULTILINE)
    out = []
    for block in blocks:
        lines = block.splitlines()
        if lines and lines[0].startswith(f"$ {command}"):
            first = 1
            while lines[first - 1].endswith("\\"):  # the command continues on the next line
                first += 1
            out.append(lines[first:])
    return out


def test_tutorial_check_output_is_the_real_output(monkeypatch, capsys):
    """Both `recospec check` blocks print what the command prints (the trigger one elided)."""
    from recospec.cli import main

    monkeypatch.chdir(ROOT)
    monkeypatch.setenv("COLUMNS", "400")
    blocks = _console_blocks(TUTORIAL_MD, "recospec check --spec examples/tutorial/mug_stowing.reco")
    assert len(blocks) == 2
    argv = ["check", "--spec", TASK_FILE, "examples/tutorial/door_closed_on_mug.json"]
    trigger = ["--trigger", "examples/tutorial/door_closed_on_mug_trigger.json"]
    for shown, extra in zip(blocks, ([], trigger)):
        assert main([*argv[:3], *extra, argv[3]]) == 0
        real = capsys.readouterr().out.splitlines()
        printed = [line for line in shown if line.strip() != "..."]
        if len(printed) == len(shown):  # nothing elided: the whole output, line for line
            assert printed == real
        else:
            assert all(line in real for line in printed), [x for x in printed if x not in real]
