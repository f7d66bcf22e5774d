"""A failure's ``start`` block: lowered into ``ir.StartDecl`` with spans, formatted back the same,
its lines singletons, and the lint rule quiet on a block that says enough (lang/lint/start.py)."""

from __future__ import annotations

from recospec.lang.fmt import format_text
from recospec.lang.lint import start as start_rule
from recospec.lang.loader import load_spec
from recospec.lang.lower import parse_module
from recospec.lang.shipped import shipped_specs_dir

BLOCK = """
task t {
  failure f {
    start {
      entity can
      beside bin
      pose lying
      progress 0.25
      hook "mine"
    }
  }
}
"""


def _start(text: str):
    module, diagnostics = parse_module(text, "t.reco")
    return module.tasks[0].failures[0].start, diagnostics


def test_every_line_is_lowered_with_a_span():
    start, diagnostics = _start(BLOCK)
    assert not diagnostics
    assert (start.entity.name, start.where, start.place.name, start.pose, start.progress,
            start.hook) == ("can", "beside", "bin", "lying", 0.25, "mine")
    assert (start.span.line, start.entity.span.line, start.place.span.column) == (4, 5, 14)


def test_held_has_no_place_and_a_second_placement_is_a_duplicate_field():
    start, diagnostics = _start("task t { failure f { start { entity can held on floor } } }")
    assert start.where == "held" and start.place is None
    assert [d.code for d in diagnostics] == ["duplicate-field"]
    assert "on/in/beside/held" in diagnostics[0].message


def test_two_start_blocks_are_a_duplicate_field():
    _, diagnostics = _start("task t { failure f { start { held } start { held } } }")
    assert [d.code for d in diagnostics] == ["duplicate-field"]


def test_the_formatter_keeps_the_block_and_is_idempotent():
    out = format_text(BLOCK, "t.reco")
    assert "    start {\n      entity can\n      beside bin\n" in out
    assert format_text(out, "t.reco") == out
    assert _start(out)[0].hook == "mine"


def test_a_complete_block_over_the_shipped_soda_task_lints_clean():
    path = shipped_specs_dir() / "soda_can_disposal.reco"
    text = path.read_text(encoding="utf-8").replace(
        "failure can_held_not_released {",
        "failure can_held_not_released {\n    start { entity can  held }", 1)
    spec = load_spec(path, text=text)  # raises on any error diagnostic
    assert spec.tasks["soda_can_disposal"].failure("can_held_not_released").start.where == "held"
    assert start_rule.diagnose(spec) == []
