"""Class 3: a spec's ``import`` reads only ``.reco`` files under the spec's own folder, the
``-I`` folders and the shipped specs, and never shows a byte of any other file.

The attack: ``import "/proc/self/environ"`` printed the environment (API key included) in the
error excerpt; ``import "../../../etc/shadow"`` a line of it. Here the secret is a file of
ours outside the spec's tree, reached every way an import can name a path.
"""

from __future__ import annotations

import pytest
from security_helpers import cli

SECRET = "RECOSPEC_TEST_SECRET=sk-do-not-print-me"


@pytest.fixture
def layout(tmp_path):
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "secret.txt").write_text(f"{SECRET}\nline two\n")
    (outside / "secret.reco").write_text(f"task {SECRET.split('=')[0].lower()} {{\n")
    tree = tmp_path / "project"
    (tree / "lib").mkdir(parents=True)
    (tree / "notes.txt").write_text(f"{SECRET}\n")
    (tree / "lib" / "link.reco").symlink_to(outside / "secret.reco")
    (tree / "lib" / "link_txt.reco").symlink_to(outside / "secret.txt")
    (tree / "ok.reco").write_text("kind fine\n")
    return tmp_path, tree


IMPORTS = [
    "{outside}/secret.txt",          # an absolute path to a non-.reco file
    "{outside}/secret.reco",         # an absolute path to a .reco file outside the tree
    "../outside/secret.txt",         # climbing out of the tree
    "../outside/secret.reco",
    "notes.txt",                     # inside the tree, but not a .reco file
    "lib/link.reco",                 # a .reco symlink inside the tree pointing outside it
    "lib/link_txt.reco",             # ... to a non-.reco file
    "/proc/self/environ",
    "/etc/passwd",
]


@pytest.mark.parametrize("target", IMPORTS)
def test_an_import_outside_the_allowed_trees_is_refused_and_never_echoed(layout, target, capsys,
                                                                         monkeypatch):
    tmp, tree = layout
    monkeypatch.setenv("RECOSPEC_TEST_SECRET", "sk-do-not-print-me")
    spec = tree / "main.reco"
    spec.write_text(f'import "{target.format(outside=tmp / "outside")}"\nkind a\n')
    code, out, err = cli(capsys, "lint", spec)
    assert code == 1
    assert "import-not-found" in out + err
    assert "sk-do-not-print-me" not in out + err
    assert "line two" not in out + err
    code, out, err = cli(capsys, "lint", "--json", spec)
    assert "sk-do-not-print-me" not in out + err


def test_imports_inside_the_tree_the_search_path_and_the_shipped_specs_still_work(layout, capsys,
                                                                                  tmp_path):
    _, tree = layout
    extra = tmp_path / "extra"
    extra.mkdir()
    (extra / "more.reco").write_text("kind more\n")
    (tree / "lib" / "sub.reco").write_text('import "../ok.reco"\nkind sub\n')
    spec = tree / "main.reco"
    spec.write_text('import "lib/sub.reco"\nimport "more.reco"\nimport "stdlib.reco"\n'
                    "kind a\n")
    code, out, err = cli(capsys, "lint", "-I", extra, spec)
    assert code == 0, out + err
