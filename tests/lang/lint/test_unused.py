"""Unused-declaration warnings: libraries never warn, task files warn for what no task uses."""

from __future__ import annotations

from pathlib import Path

from recospec.lang.loader import load

from .cases import BASE, codes, vary

ROOT = Path(__file__).resolve().parents[3]


def test_the_stdlib_alone_lints_clean():
    result = load(ROOT / "specs" / "stdlib.reco")
    assert result.diagnostics == []


def test_library_declarations_used_by_no_task_do_not_warn():
    # BASE uses only some of stdlib's gates (on_surface, released, closed ... stay unused)
    assert codes(BASE) == []


def test_a_function_used_through_another_is_used():
    text = vary('import "stdlib.reco"\n', 'import "stdlib.reco"\n'
                "def up(o: object) -> number = pos(o).z\n"
                "gate lifted(o: object) = up(o) > 0.5\n").replace(
        "gate reach: holding(obj)", "gate reach: lifted(obj)")
    assert codes(text) == []


def test_unused_functions_and_kinds_in_a_task_file_warn():
    text = vary('import "stdlib.reco"\n', 'import "stdlib.reco"\nkind shelf\n'
                "def up(o: object) -> number = pos(o).z\n")
    assert codes(text) == ["unused-declaration", "unused-declaration"]


def test_a_role_read_only_by_a_later_filter_is_used():
    assert "unused-role" not in codes(BASE)  # obj is read by target's filter and bound


def test_a_role_read_only_by_its_own_filter_is_unused():
    text = vary("    bind dist(gripper, obj)\n",
                "    role spare: object where spare != obj\n    bind dist(gripper, obj)\n")
    assert codes(text) == ["unused-role"]
