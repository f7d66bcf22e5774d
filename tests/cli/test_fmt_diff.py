"""``recospec fmt --diff``: the change as a unified diff on stdout, nothing written, exit 1."""

from __future__ import annotations

import shutil
import subprocess

import pytest

from recospec.cli import main

UGLY = "kind k {a: number}\n"
PRETTY = "kind k {\n  a: number\n}\n"


def test_diff_prints_a_unified_diff_and_writes_nothing(tmp_path, capsys):
    ugly, pretty = tmp_path / "ugly.reco", tmp_path / "pretty.reco"
    ugly.write_text(UGLY)
    pretty.write_text(PRETTY)
    assert main(["fmt", "--diff", str(ugly), str(pretty)]) == 1
    out, err = capsys.readouterr()
    assert out == (f"--- {ugly}\n+++ {ugly}\n@@ -1 +1,3 @@\n-kind k {{a: number}}\n"
                   "+kind k {\n+  a: number\n+}\n")
    assert "1 file(s) would be reformatted, 1 unchanged, 0 failed" in err
    assert ugly.read_text() == UGLY


def test_diff_of_formatted_files_is_empty_and_exits_zero(tmp_path, capsys):
    (tmp_path / "pretty.reco").write_text(PRETTY)
    assert main(["fmt", "--diff", str(tmp_path)]) == 0
    assert capsys.readouterr().out == ""


def test_a_missing_final_newline_is_marked(tmp_path, capsys):
    path = tmp_path / "k.reco"
    path.write_text("kind k")
    assert main(["fmt", "--diff", str(path)]) == 1
    assert capsys.readouterr().out.splitlines()[-3:] == [
        "-kind k", "\\ No newline at end of file", "+kind k"]


@pytest.mark.skipif(shutil.which("patch") is None, reason="needs the patch tool")
def test_the_diff_applies_with_patch(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "a.reco").write_text("kind  a\ntask t {instruction \"x\"\n components c}")
    assert main(["fmt", "--diff", "a.reco"]) == 1
    diff = capsys.readouterr().out
    subprocess.run(["patch", "-p0", "-s"], input=diff, text=True, check=True, cwd=tmp_path)
    assert main(["fmt", "--check", "a.reco"]) == 0


def test_a_file_that_does_not_parse_fails_without_a_diff(tmp_path, capsys):
    bad = tmp_path / "bad.reco"
    bad.write_text("kind {\n")
    assert main(["fmt", "--diff", str(bad)]) == 1
    out, err = capsys.readouterr()
    assert out == "" and "error[syntax-unexpected-token]" in err
