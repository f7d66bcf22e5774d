"""Class 12: nothing someone else wrote reaches the terminal as a control sequence or as markup.

The attacks: an ESC sequence (recolour, clear the screen, set the window title), a ``\\r``
that overwrites the line before it, a BEL, a bidi override, in a spec's source lines (shown in
excerpts), a descriptor's labels, a VLM reply, a library entry's names, a path, a command-line
value; and rich markup (``[bold]``, ``[/]``, ``:emoji:`` codes) in the same places. Every
command prints them through recospec/cli/output.py: control characters shown as visible
escapes (``\\x1b``), markup shown as written.
"""

from __future__ import annotations

import ast
import json
import os
from pathlib import Path

import pytest
from PIL import Image
from security_helpers import (
    ROOT,
    SPECS,
    TRACE_DESC,
    VLMServer,
    cli,
    completion,
    fake_entry,
    reply,
)

# what an attacker would send: clear screen + home, a title change, a hidden "\r" rewrite, BEL
NASTY = "\x1b[2J\x1b[H\x1b]0;owned\x07\rRESET\x9b31m\u202eevil"
MARKUP = "[bold red]LOUD[/] :thumbs_up: [/]"
RAW = ("\x1b", "\x07", "\r", "\x9b", "\u202e")


def assert_clean(*texts: str) -> None:
    """No raw control or bidi character in what was printed; they appear as escapes."""
    for text in texts:
        for ch in RAW:
            assert ch not in text, f"raw {ch!r} printed: {text[:300]!r}"
    assert "\\x1b" in "".join(texts), texts


def test_spec_source_lines_in_excerpts_are_escaped(tmp_path, capsys):
    source = (SPECS / "soda_can_disposal.reco").read_text()
    spec = tmp_path / "s.reco"
    # a line the lint rejects (it is shown) and a broken line in a second file
    spec.write_text(source.replace("class can[3]: object {", f"class can[0]: object {{ # {NASTY}\n",
                                   1))
    code, out, err = cli(capsys, "lint", spec)
    assert code == 1
    assert_clean(out, err)
    broken = tmp_path / "broken.reco"  # the task check looks up, with a syntax error
    broken.write_text(source.replace("min_confidence 0.5", f"min_confidence ? # {NASTY}", 1))
    for argv in (["lint", broken], ["check", "--spec", broken, TRACE_DESC], ["fmt", broken]):
        code, out, err = cli(capsys, *argv)
        assert code in (1, 2)
        assert_clean(out, err)


def test_fmt_diff_shows_escaped_source(tmp_path, capsys):
    spec = tmp_path / "s.reco"
    spec.write_text(f"kind   a  # {NASTY}\n")
    code, out, err = cli(capsys, "fmt", "--diff", spec)
    assert code == 1
    assert_clean(out, err)


@pytest.mark.parametrize("command", ["check", "explain"])
def test_descriptor_labels_are_escaped_and_markup_is_text(tmp_path, capsys, command):
    data = json.loads(TRACE_DESC.read_text())
    data["entities"] = [*data["entities"], "x" + NASTY]
    data["stage"] = "reach" + NASTY
    path = tmp_path / f"d{NASTY[:4]}.json"
    path.write_text(json.dumps(data))
    code, out, err = cli(capsys, command, path)
    assert code == 1
    assert_clean(out, err)
    data = json.loads(TRACE_DESC.read_text())
    data["entities"] = [*data["entities"], MARKUP]  # valid characters: an unresolved_entity
    path.write_text(json.dumps(data))
    code, out, err = cli(capsys, command, path)
    assert code == 1
    assert MARKUP in out  # shown as written: no style applied, no emoji substituted


def test_error_lines_quote_paths_and_values_escaped(tmp_path, capsys):
    for argv in (["check", tmp_path / f"missing{NASTY}.json"],
                 ["check", "--variant", f"M9{NASTY}", TRACE_DESC],
                 ["eval", "-d", TRACE_DESC, "-t", tmp_path / f"t{NASTY}.jsonl"],
                 ["check", "--trigger", tmp_path / f"s{NASTY}.json", TRACE_DESC]):
        code, out, err = cli(capsys, *argv)
        assert code == 2
        assert_clean(out, err)


def test_library_names_paths_and_reasons_are_escaped(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "400")
    lib = tmp_path / f"lib{NASTY}"
    lib.mkdir()
    fake_entry(lib, {"learner": f"ppo{NASTY}{MARKUP}"}, failure=f"f{NASTY}")
    fake_entry(lib, f"{{\"task\": \"{NASTY}", failure="broken")  # unreadable: its reason is shown
    (lib / "a" / f"b{NASTY}" / "M4" / "seed-3" / "checkpoints").mkdir(parents=True)
    code, out, err = cli(capsys, "library", "ls", "--library", lib)
    assert code == 0
    assert_clean(out, err)
    assert "ppo\\x1b[2J" in out and MARKUP in out
    for argv in (["library", "ls", "--json", "--library", lib],
                 ["library", "show", "soda_can_disposal", f"f{NASTY}", "M4", "0", "--library", lib]):
        code, out, err = cli(capsys, *argv)
        assert code == 0
        for ch in RAW:
            assert ch not in out + err  # JSON escapes them itself


def test_rank_trace_names_are_escaped(tmp_path, capsys):
    shipped = ROOT / "examples/ranking/fallen_can_on_table"
    trace = tmp_path / f"trace{NASTY[:9]}{MARKUP[:11]}.npz"
    trace.write_bytes((shipped / "fallen_can_on_table_50000_recovery.npz").read_bytes())
    code, out, err = cli(capsys, "rank", trace, "-d", TRACE_DESC, "--variant", "M4",
                         "--require", "M4")
    assert code in (0, 1), err
    assert_clean(out, err)


def test_vlm_replies_are_escaped(tmp_path, capsys):
    frames = tmp_path / "frames"
    frames.mkdir()
    Image.new("RGB", (8, 8)).save(frames / "0.png")
    answer = json.dumps({"task": "soda_can_disposal", "failure": "fallen can" + NASTY,
                         "stage": "reach", "entities": ["gripper", MARKUP], "confidence": 0.9,
                         "reward_mask": [1, 1, 1, 0]}) + NASTY
    with VLMServer(lambda h: reply(h, completion(answer))) as server:
        code, out, err = cli(capsys, "detect", frames, "--task", "soda_can_disposal",
                             "--base-url", server.url, "--tries", "2")
    assert code == 1, err
    assert_clean(out, err)
    assert "reply:" in err


def test_no_command_prints_through_its_own_rich_console_or_escape():
    """Every rich console comes from recospec/cli/output.py (no emoji, no highlighting) and every
    markup escape goes through output.markup (which first makes control characters visible)."""
    offenders = []
    for path in sorted((ROOT / "recospec" / "cli").rglob("*.py")):
        if path.name == "output.py":
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module in ("rich.console",
                                                                     "rich.markup"):
                offenders.append(f"{Path(path).relative_to(ROOT)}:{node.lineno}")
    assert offenders == []


def test_lone_surrogates_are_shown_not_crashed_on(tmp_path, capsys):
    """A "\\ud800" escape in a trace's JSON, an undecodable byte in a file name: UTF-8 cannot
    encode either, so printing them raised UnicodeEncodeError (found by test_cli_fuzz.py)."""
    trace = tmp_path / "trace.jsonl"
    lines = TRACE_DESC.parent.joinpath("fallen_can_recovery.jsonl").read_text().splitlines()
    trace.write_text("\n".join([lines[0].replace('"pos"', '"\\ud800": 1, "pos"', 1), *lines[1:]]))
    code, _out, err = cli(capsys, "eval", "-d", TRACE_DESC, "-t", trace)
    assert code == 2 and "\\ud800" in err
    odd_name = tmp_path / os.fsdecode(b"missing\xff.json")  # str with the surrogate \udcff
    code, _out, err = cli(capsys, "check", odd_name)
    assert code == 2 and "\\udcff" in err
