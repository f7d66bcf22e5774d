"""Class 8: inputs that used to end in a Python traceback end in one error line of ours.

The attacks: integers such as 10^400 and 100k-deep nesting in traces, trigger states and
``meta.json``; 5000-digit integers in a spec (Python refuses to read more than 4300 digits);
an import chain of 1,000 files; ``eval -t`` given a directory; 0-d arrays in an ``.npz``;
wrongly typed ``meta.json`` fields; rich markup in names and paths; ``library ls`` on a library
the user may only read; ``train --task`` with a name that matches a task only once normalized.
Library folders here are tiny fakes (a ``meta.json``, no policy); nothing trains.
"""

from __future__ import annotations

import errno
import json
import os

import numpy as np
import pytest
from security_helpers import SPECS, TRACE_DESC, cli, fake_entry, one_error_line, trace_lines

BIG_INT = "1" + "0" * 400  # 10^400: overflows a float
DEEP = "[" * 100_000 + "]" * 100_000
TRIGGER = SPECS.parent / "examples/descriptors/triggers/soda_can_disposal_one_can_held.json"


def _no_traceback(code: int, out: str, err: str) -> None:
    assert code in (0, 1, 2), err
    assert "Traceback" not in out + err


def _listed_as_unreadable(capsys, lib) -> None:
    """``library ls`` (text and JSON) lists the fake entry as unreadable; ``show`` refuses it."""
    for extra in ([], ["--json"]):
        code, out, err = cli(capsys, "library", "ls", "--library", lib, *extra)
        _no_traceback(code, out, err)
        assert code == 0 and "unreadable" in out
    code, _out, err = cli(capsys, "library", "show", "soda_can_disposal", "fallen_can_on_table",
                          "M4", "0", "--library", lib)
    assert code in (1, 2)
    one_error_line(err)


@pytest.mark.parametrize("poison", ["big_int", "deep"])
def test_huge_integers_and_deep_nesting_in_a_trace_are_our_error(tmp_path, capsys, poison):
    lines = trace_lines()
    state = json.loads(lines[1])
    text = json.dumps(state)
    if poison == "big_int":
        text = text.replace(json.dumps(state["pos"]["gripper"][0]), BIG_INT, 1)
    else:
        text = text.replace('"pos": {', f'"junk": {DEEP}, "pos": {{', 1)
    trace = tmp_path / "trace.jsonl"
    trace.write_text("\n".join([lines[0], text, *lines[2:]]) + "\n")
    code, _out, err = cli(capsys, "eval", "-d", TRACE_DESC, "-t", trace)
    assert code == 2
    assert "trace.jsonl:2" in one_error_line(err)


@pytest.mark.parametrize("poison", ["big_int", "deep"])
def test_huge_integers_and_deep_nesting_in_a_trigger_state_are_our_error(tmp_path, capsys,
                                                                         poison):
    state = json.loads(TRIGGER.read_text())
    text = json.dumps(state)
    text = text.replace("0.93", BIG_INT) if poison == "big_int" else \
        text.replace('"pos": {', f'"junk": {DEEP}, "pos": {{', 1)
    trigger = tmp_path / "trigger.json"
    trigger.write_text(text)
    code, _out, err = cli(capsys, "check", "--trigger", trigger, TRACE_DESC)
    assert code == 2
    assert "trigger.json" in one_error_line(err)


@pytest.mark.parametrize("poison", ["big_int", "deep", "big_seed"])
def test_huge_integers_and_deep_nesting_in_meta_json_are_listed_as_unreadable(tmp_path, capsys,
                                                                              poison):
    lib = tmp_path / "lib"
    good = json.dumps({"task": "soda_can_disposal", "failure": "fallen_can_on_table",
                       "variant": "M4", "seed": 0, "steps": 32})
    text = {"big_int": good.replace('"steps": 32', f'"steps": {BIG_INT}'),
            "deep": good.replace('"steps": 32', f'"steps": 32, "junk": {DEEP}'),
            "big_seed": good.replace('"seed": 0', f'"seed": {"9" * 5000}')}[poison]
    fake_entry(lib, text)
    _listed_as_unreadable(capsys, lib)


@pytest.mark.parametrize("where", ["class count", "mask entry", "number"])
def test_a_5000_digit_integer_in_a_spec_is_an_out_of_range_diagnostic(tmp_path, capsys, where):
    source = (SPECS / "soda_can_disposal.reco").read_text()
    digits = "3" * 5000
    old, new = {"class count": ("class can[3]", f"class can[{digits}]"),
                "mask entry": ("mask dist = 1,", f"mask dist = {digits},"),
                "number": ("radius = 0.11", f"radius = {digits}")}[where]
    spec = tmp_path / "big.reco"
    spec.write_text(source.replace(old, new, 1))
    code, out, err = cli(capsys, "lint", spec)
    _no_traceback(code, out, err)
    assert code == 1 and "out-of-range" in out
    assert digits not in out.split("\n")[0]  # the message names its size, not 5000 digits
    code, out, err = cli(capsys, "check", "--spec", spec, TRACE_DESC)
    assert code == 2
    one_error_line(err)


def test_an_import_chain_of_1000_files_loads(tmp_path, capsys):
    chain = tmp_path / "chain"
    chain.mkdir()
    for i in range(1000):
        imports = f'import "f{i + 1}.reco"\n' if i < 999 else ""
        (chain / f"f{i}.reco").write_text(f"{imports}kind k{i}\n")
    code, out, err = cli(capsys, "lint", chain / "f0.reco")
    _no_traceback(code, out, err)
    assert code == 0, out
    task = (SPECS / "soda_can_disposal.reco").read_text().replace(
        'import "stdlib.reco"', 'import "stdlib.reco"\nimport "chain/f0.reco"', 1)
    (tmp_path / "task.reco").write_text(task)
    code, out, err = cli(capsys, "check", "--spec", tmp_path / "task.reco", TRACE_DESC)
    _no_traceback(code, out, err)
    assert code == 0, out + err


def test_eval_given_a_directory_as_its_trace_is_our_error(tmp_path, capsys):
    code, _out, err = cli(capsys, "eval", "-d", TRACE_DESC, "-t", tmp_path)
    assert code == 2
    assert "directory" in one_error_line(err)


def test_zero_dimensional_arrays_in_an_npz_are_our_error(tmp_path, capsys):
    npz = tmp_path / "zero_d.npz"
    np.savez(npz, **{"pos/gripper": np.array(1.0), "pos/can_1": np.array(2.0),
                     "action": np.array(0.5)})
    code, _out, err = cli(capsys, "eval", "-d", TRACE_DESC, "-t", npz)
    assert code == 2
    assert "zero_d.npz" in one_error_line(err)


WRONG_TYPES = [
    {"evaluation": {"closed_loop": {"success_rate": "high", "qscore": 0.5}}},
    {"evaluation": {"closed_loop": {"success_rate": 0.5, "qscore": [1]}}},
    {"evaluation": {"closed_loop": {"success_rate": 7.0}}},
    {"evaluation": {"closed_loop": {"trials": True}}},
    {"evaluation": {"closed_loop": []}},
    {"learner": {"name": "ppo"}},
    {"steps": "32"},
    {"seed": 0.5},
    {"residual_scales": {"xyz": "big"}},
    {"reward_gamma": None},
]


@pytest.mark.parametrize("meta", WRONG_TYPES, ids=lambda m: json.dumps(m)[:40])
def test_wrongly_typed_meta_json_fields_are_reported_not_crashed_on(tmp_path, capsys, meta):
    lib = tmp_path / "lib"
    fake_entry(lib, meta)
    _listed_as_unreadable(capsys, lib)


@pytest.mark.parametrize("markup", ["[/]", "[bold]", "[/bold red]", "[link=x]"])
def test_rich_markup_in_names_and_paths_is_text(tmp_path, capsys, monkeypatch, markup):
    monkeypatch.setenv("COLUMNS", "400")  # one table row per entry, nothing wrapped
    lib = tmp_path / f"lib{markup}"  # "[/]" makes a folder "lib[" holding "]"
    lib.mkdir(parents=True)
    fake_entry(lib, {"learner": f"ppo{markup}"}, task=f"t{markup.replace('/', '')}")
    code, out, err = cli(capsys, "library", "ls", "--library", lib)
    _no_traceback(code, out, err)
    assert code == 0
    assert f"ppo{markup}" in out and str(lib) in out  # shown as written, not read as markup
    descriptor = lib / "descriptor.json"
    descriptor.write_bytes(TRACE_DESC.read_bytes())
    code, out, err = cli(capsys, "check", descriptor)
    _no_traceback(code, out, err)
    assert code == 0 and str(descriptor) in out


def test_library_ls_on_a_library_the_user_may_only_read(tmp_path, capsys, monkeypatch):
    lib = tmp_path / "lib"
    fake_entry(lib)
    busy = fake_entry(lib, seed=1)
    (busy / ".lock").write_text("")
    (lib / "soda_can_disposal" / "fallen_can_on_table" / "M4" / "seed-2" / "checkpoints").mkdir(
        parents=True)
    real_open, real_mkdir = os.open, os.mkdir
    write = os.O_WRONLY | os.O_RDWR | os.O_CREAT | os.O_TRUNC | os.O_APPEND

    def read_only_open(path, flags, *args, **kwargs):
        if str(path).startswith(str(lib)) and flags & write:
            raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(path))
        return real_open(path, flags, *args, **kwargs)

    def read_only_mkdir(path, *args, **kwargs):
        if str(path).startswith(str(lib)):
            raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(path))
        return real_mkdir(path, *args, **kwargs)

    monkeypatch.setattr(os, "open", read_only_open)
    monkeypatch.setattr(os, "mkdir", read_only_mkdir)
    for extra in ([], ["--json"]):
        code, out, err = cli(capsys, "library", "ls", "--library", lib, *extra)
        _no_traceback(code, out, err)
        assert code == 0 and "seed-2" in out and "fallen_can" in out


def test_train_task_matching_only_after_normalization_names_the_task(tmp_path, capsys):
    pytest.importorskip("gymnasium")
    code, _out, err = cli(capsys, "train", "--task", "Soda-Can Disposal", "--failure",
                         "fallen_can_on_table", "--steps", "1", "--library", tmp_path / "lib")
    assert code == 2
    assert "did you mean soda_can_disposal" in one_error_line(err)
    assert not (tmp_path / "lib").exists()  # refused before anything was made
