"""``recospec lint``: every diagnostic shown (text or JSON), the exit status, never a traceback."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from recospec.cli import main
from recospec.lang.parser import MAX_SOURCE_BYTES

ROOT = Path(__file__).resolve().parents[2]
SPECS = sorted(str(p) for p in (ROOT / "specs").glob("*.reco"))

CLEAN = """\
kind gripper
kind object

component reach(g: gripper, o: object) = -norm(pos(g) - pos(o))

task pick {
  instruction "Pick up the cube."
  components reach
  stage reach
  entity hand: gripper
  entity cube: object
  failure missed {
    stages reach
    role g: gripper
    role o: object
    bind reach(g, o)
  }
}
"""


@pytest.fixture(autouse=True)
def _plain_output(monkeypatch):
    monkeypatch.delenv("FORCE_COLOR", raising=False)


def lint(capsys, *args: str) -> tuple[int, str, str]:
    code = main(["lint", *map(str, args)])
    out, err = capsys.readouterr()
    return code, out, err


def write(tmp_path: Path, name: str, text: str | bytes) -> Path:
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    return path


def test_shipped_specs_lint_clean(capsys):
    code, out, _ = lint(capsys, *SPECS)
    assert code == 0, out
    assert out.strip().endswith(f"{len(SPECS)} files checked: 0 errors, 0 warnings"), out


def test_clean_file_exits_zero_with_a_summary(tmp_path, capsys):
    code, out, _ = lint(capsys, write(tmp_path, "ok.reco", CLEAN))
    assert code == 0
    assert out.strip() == "1 file checked: 0 errors, 0 warnings"


def test_text_output_shows_location_code_source_caret_and_hint(tmp_path, capsys):
    path = write(tmp_path, "bad.reco", CLEAN.replace("role o: object", "role o: objekt"))
    code, out, _ = lint(capsys, path)
    assert code == 1
    assert f"{path}:15:13: error[undefined-kind]: expected a declared kind, found 'objekt'" in out
    assert "    15 |     role o: objekt\n       |             ^~~~~~" in out
    assert "  hint: did you mean 'object'?" in out
    assert out.strip().endswith("1 file checked: 1 error, 0 warnings")


def test_warnings_alone_exit_zero_unless_strict(tmp_path, capsys):
    path = write(tmp_path, "w.reco", CLEAN.replace("-norm(pos(g) - pos(o))", "-norm(pos(o))"))
    code, out, _ = lint(capsys, path)
    assert code == 0
    assert "warning[unused-param]" in out and "0 errors, 1 warning" in out
    assert lint(capsys, "--strict", path)[0] == 1


def test_every_independent_problem_is_reported(tmp_path, capsys):
    text = (
        CLEAN.replace("kind object\n", "kind object\nkind object\n")  # duplicate-name
        .replace('instruction "Pick up the cube."\n', "min_confidence 2\n")  # two problems
        .replace("stages reach", "stages reach, lift")  # undefined-stage
        .replace("role g: gripper", "role g: gripper where pos(g)")  # type-mismatch
        .replace("bind reach(g, o)", "bind reach(g)")  # wrong-arity
        .replace("entity cube: object", "entity cube: object\n  goal cube -> cube")  # bad-goal
    )
    code, out, _ = lint(capsys, "--json", write(tmp_path, "many.reco", text))
    assert code == 1
    codes = sorted(d["code"] for d in json.loads(out)[0]["diagnostics"])
    assert codes == sorted(
        [
            "duplicate-name",
            "missing-field",
            "out-of-range",
            "undefined-stage",
            "type-mismatch",
            "wrong-arity",
            "bad-goal",
            "unused-role",  # o is no longer bound: a consequence, reported as a warning
        ]
    )


def test_json_output_is_data(tmp_path, capsys):
    bad = write(tmp_path, "bad.reco", CLEAN.replace("stages reach", "stages lift"))
    good = write(tmp_path, "good.reco", CLEAN)
    code, out, _ = lint(capsys, "--json", bad, good)
    assert code == 1
    data = json.loads(out)
    assert [f["file"] for f in data] == [str(bad), str(good)]
    assert data[1] == {"file": str(good), "errors": 0, "warnings": 0, "diagnostics": []}
    assert data[0]["errors"] == 1 and data[0]["warnings"] == 0
    (diag,) = data[0]["diagnostics"]
    assert set(diag) == {"code", "level", "message", "span", "hint", "notes"}
    assert diag["notes"] == []
    assert diag["code"] == "undefined-stage" and diag["level"] == "error"
    assert diag["message"] == "expected a stage of task 'pick' (reach), found 'lift'"
    assert diag["span"] == {
        "file": str(bad), "line": 13, "column": 12, "end_line": 13, "end_column": 16
    }
    assert diag["hint"] == "declare 'stage lift' in the task"


def test_a_problem_in_a_shared_import_is_shown_once(tmp_path, capsys):
    write(tmp_path, "lib.reco", "kind object\nkind object\n")
    a = write(tmp_path, "a.reco", 'import "lib.reco"\n')
    b = write(tmp_path, "b.reco", 'import "lib.reco"\n')
    code, out, _ = lint(capsys, a, b)
    assert code == 1
    assert out.count("error[duplicate-name]") == 1
    assert "2 files checked: 1 error, 0 warnings" in out


def test_import_cycle_is_surfaced(tmp_path, capsys):
    a = write(tmp_path, "a.reco", 'import "b.reco"\nkind gripper\n')
    write(tmp_path, "b.reco", 'import "a.reco"\nkind object\n')
    code, out, _ = lint(capsys, a)
    assert code == 1
    assert "error[import-cycle]: expected imports without a cycle, found a.reco -> b.reco" in out


def test_search_path_option(tmp_path, capsys):
    lib = tmp_path / "lib"
    lib.mkdir()
    write(lib, "kinds.reco", "kind gripper\nkind object\n")
    main_file = write(tmp_path, "t.reco", 'import "kinds.reco"\n' + CLEAN.split("\n", 2)[2])
    assert lint(capsys, main_file)[0] == 1  # import-not-found
    assert lint(capsys, "-I", lib, main_file)[0] == 0


def test_directory_stands_for_its_reco_files(tmp_path, capsys):
    write(tmp_path, "a.reco", CLEAN)
    write(tmp_path, "notes.txt", "not a spec")
    code, out, _ = lint(capsys, tmp_path)
    assert code == 0 and "1 file checked" in out


# ---- usage errors: exit 2 -------------------------------------------------------------------


def test_no_files_is_a_usage_error(capsys):
    code, out, err = lint(capsys)
    assert code == 2 and out == ""
    assert "expected at least one FILE, found none" in err


def test_missing_file_is_a_usage_error(tmp_path, capsys):
    missing = tmp_path / "missing.reco"
    code, out, err = lint(capsys, missing)
    assert code == 2 and out == ""
    assert f"expected an existing file or directory, found no '{missing}'" in err


def test_directory_without_specs_is_a_usage_error(tmp_path, capsys):
    code, _, err = lint(capsys, tmp_path)
    assert code == 2 and "found none" in err


# ---- syntax errors are diagnostics, shown like any other --------------------------------------

SYNTAX_CASES = {
    "unexpected-token": ('kind k {\n  radius number\n}\n', "syntax-unexpected-token", "2:10"),
    "unexpected-character": ("kind k\n$\n", "syntax-unexpected-character", "2:1"),
    "unexpected-eof": ('task t {\n  instruction "x"\n', "syntax-unexpected-eof", "3:1"),
    "bad-encoding": (b"kind k\n# caf\xe9\n", "syntax-bad-encoding", "2:1"),
    "nul-byte": (b"kind k\n\x00\n", "syntax-bad-character", "2:1"),
}


@pytest.mark.parametrize("name", SYNTAX_CASES)
def test_syntax_error_kinds(name, tmp_path, capsys):
    text, code_name, where = SYNTAX_CASES[name]
    path = write(tmp_path, f"{name}.reco", text)
    code, out, err = lint(capsys, path)
    assert code == 1
    assert f"{path}:{where}: error[{code_name}]: expected " in out
    assert "Traceback" not in out + err
    assert "1 file checked: 1 error, 0 warnings" in out


def test_syntax_error_too_large(tmp_path, capsys):
    path = write(tmp_path, "big.reco", "#" * (MAX_SOURCE_BYTES + 1))
    code, out, err = lint(capsys, "--json", path)
    assert code == 1 and "Traceback" not in err
    (diag,) = json.loads(out)[0]["diagnostics"]
    assert diag["code"] == "syntax-too-large"
    assert diag["message"].startswith(f"expected a spec of at most {MAX_SOURCE_BYTES} bytes")


def test_syntax_error_missing_import(tmp_path, capsys):
    path = write(tmp_path, "t.reco", 'import "nowhere.reco"\n')
    code, out, _ = lint(capsys, path)
    assert code == 1
    assert f"{path}:1:1: error[import-not-found]: expected an importable file, found no " in out


def test_python_dash_m_lint(tmp_path):
    bad = write(tmp_path, "bad.reco", CLEAN.replace("components reach", "components rech"))
    ok = subprocess.run(
        [sys.executable, "-m", "recospec", "lint", str(ROOT / "specs" / "stdlib.reco")],
        capture_output=True,
        text=True,
        check=False,
    )
    assert ok.returncode == 0, ok.stdout + ok.stderr
    assert "1 file checked: 0 errors, 0 warnings" in ok.stdout
    failed = subprocess.run(
        [sys.executable, "-m", "recospec", "lint", str(bad)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert failed.returncode == 1
    assert "error[undefined-component]" in failed.stdout and failed.stderr == ""


# ---- one diagnostic per cause, -q -----------------------------------------------------------

STDLIB_TASK = (ROOT / "specs" / "soda_can_disposal.reco").read_text(encoding="utf-8")


def test_a_missing_import_is_one_diagnostic_whose_hint_is_the_import(tmp_path, capsys):
    spec = write(tmp_path, "task.reco", STDLIB_TASK.replace('import "stdlib.reco"\n', ""))
    code, out, _ = lint(capsys, "--json", spec)
    assert code == 1
    (diag,) = json.loads(out)[0]["diagnostics"]  # 52 undefined-* before folding
    assert diag["code"] == "undefined-component"
    assert diag["hint"].startswith('add import "stdlib.reco"')
    notes = diag["notes"]
    assert [n["message"].split(":")[1].split()[0] for n in notes] == ["components", "kinds",
                                                                      "gates"]
    assert all(n["span"]["file"] == str(spec) for n in notes)
    assert "grasp_before_place" in notes[2]["message"]


def test_a_misspelled_import_gets_a_did_you_mean_and_takes_the_follow_ons(tmp_path, capsys):
    spec = write(tmp_path, "task.reco", STDLIB_TASK.replace('"stdlib.reco"', '"stdlb.reco"'))
    code, out, _ = lint(capsys, "--json", spec)
    (diag,) = json.loads(out)[0]["diagnostics"]
    assert code == 1 and diag["code"] == "import-not-found"
    assert diag["hint"].startswith('did you mean "stdlib.reco"?')
    assert len(diag["notes"]) == 3


def test_a_library_beside_the_file_is_suggested(tmp_path, capsys):
    write(tmp_path, "gates.reco", "kind object\ngate up(o: object) = pos(o).z > 0.5\n")
    spec = write(tmp_path, "task.reco", CLEAN.replace('  components reach\n',
                                                       '  components reach\n  success up(cube)\n'))
    code, out, _ = lint(capsys, "--json", spec)
    (diag,) = json.loads(out)[0]["diagnostics"]
    assert code == 1 and diag["code"] == "undefined-function"
    assert diag["hint"] == "add import \"gates.reco\", which declares 'up'"


def test_a_typo_in_the_components_list_is_one_diagnostic(tmp_path, capsys):
    text = STDLIB_TASK.replace("components dist, grasp, place, close",
                               "components dist, grsp, place, close")
    spec = write(tmp_path, "task.reco", text)
    code, out, _ = lint(capsys, "--json", spec)
    (diag,) = json.loads(out)[0]["diagnostics"]  # 8 before folding: masks and binds of grasp
    assert diag["code"] == "undefined-component"
    assert diag["hint"].startswith("did you mean 'grasp'?")
    messages = [n["message"] for n in diag["notes"]]
    assert sum(m.startswith("the mask of ") and m.endswith(" lists 'grasp'") for m in messages) == 4
    assert sum(m.endswith(" binds 'grasp'") for m in messages) == 3
    code, text_out, _ = lint(capsys, spec)
    assert code == 1 and text_out.count("  note: ") == 7
    assert "1 file checked: 1 error, 0 warnings" in text_out


def test_quiet_prints_only_errors_one_line_each(tmp_path, capsys):
    bad = CLEAN.replace("stages reach", "stages lift").replace("    role o: object\n",
                                                               "    role o: object\n    role x: object\n")
    spec = write(tmp_path, "bad.reco", bad)
    code, out, _ = lint(capsys, "-q", spec)
    assert code == 1
    lines = out.strip().splitlines()
    assert len(lines) == 2, out
    assert "error[undefined-stage]" in lines[0] and "|" not in out and "hint:" not in out
    assert lines[1] == "1 file checked: 1 error, 1 warning"  # the warning counts, unshown
    assert lint(capsys, "-q", "--strict", spec)[0] == 1


def test_quiet_with_json_is_a_usage_error(tmp_path, capsys):
    spec = write(tmp_path, "good.reco", CLEAN)
    code, _, err = lint(capsys, "-q", "--json", spec)
    assert code == 2 and "--json or -q" in err


def test_a_library_linked_from_outside_the_folder_is_never_read(tmp_path, capsys):
    outside = tmp_path / "outside"
    outside.mkdir()
    write(outside, "gates.reco", "kind object\ngate up(o: object) = pos(o).z > 0.5\n")
    project = tmp_path / "project"
    project.mkdir()
    (project / "gates.reco").symlink_to(outside / "gates.reco")
    spec = write(project, "task.reco", CLEAN.replace('  components reach\n',
                                                      '  components reach\n  success up(cube)\n'))
    code, out, _ = lint(capsys, "--json", spec)
    (diag,) = json.loads(out)[0]["diagnostics"]
    assert code == 1 and diag["code"] == "undefined-function"
    assert diag["hint"] == "declare it, or import the file that does"  # not gates.reco
