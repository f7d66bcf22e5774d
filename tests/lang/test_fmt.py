"""The canonical formatter: idempotent, meaning-preserving, comment-preserving; ``recospec fmt``."""

from __future__ import annotations

import os
import re
import stat
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from strategies import STRINGS, expressions, modules

from recospec.cli import main
from recospec.errors import RecoSyntaxError, SpecError
from recospec.lang import ir
from recospec.lang.fmt import FormatError, format_module, format_text, ir_equal
from recospec.lang.fmt.comments import scan
from recospec.lang.fmt.expr import NUMBER_RE, number, string
from recospec.lang.lower import parse_module
from recospec.lang.lower_expr import decode_string

ROOT = Path(__file__).resolve().parents[2]
SPEC_FILES = sorted((ROOT / "specs").glob("*.reco")) + sorted((ROOT / "examples").rglob("*.reco"))
FAST = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def roundtrip(text: str, filename: str = "t.reco") -> str:
    """Format ``text`` and check the two properties every output must have."""
    out = format_text(text, filename)
    assert format_text(out, filename) == out, "not idempotent"
    before, _ = parse_module(text, filename)
    after, _ = parse_module(out, filename)
    assert ir.strip_spans(before) == ir.strip_spans(after)
    assert ir_equal(before, after)
    return out


def body_of(expr_source: str) -> str:
    """The printed body of ``gate g() = EXPR``."""
    out = roundtrip(f"gate g() = {expr_source}\n")
    return out.split("= ", 1)[1].rstrip("\n")


# ---- shipped specs and examples ----------------------------------------------------------------


@pytest.mark.parametrize("path", SPEC_FILES, ids=lambda p: str(p.relative_to(ROOT)))
def test_shipped_files_roundtrip(path):
    out = roundtrip(path.read_text(encoding="utf-8"), str(path))
    assert [c.text for c in scan(out)] == [c.text for c in scan(path.read_text(encoding="utf-8"))]
    assert all(len(line) <= 100 or '"' in line for line in out.splitlines())


def test_stdlib_is_already_canonical():
    text = (ROOT / "specs" / "stdlib.reco").read_text(encoding="utf-8")
    assert format_text(text, "stdlib.reco") == text


# ---- expressions -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "source, printed",
    [
        ("a - (b - c)", "a - (b - c)"),
        ("(a - b) - c", "a - b - c"),
        ("a / (b * c)", "a / (b * c)"),
        ("(a / b) * c", "a / b * c"),
        ("(a + b) * c", "(a + b) * c"),
        ("a + (b * c)", "a + b * c"),
        ("(a < b) == c", "(a < b) == c"),
        ("a < (b == c)", "a < (b == c)"),
        ("(a + b) < c", "a + b < c"),
        ("-(a * b)", "-(a * b)"),
        ("(-a) * b", "-a * b"),
        ("-(a.x)", "-a.x"),
        ("(-a).x", "(-a).x"),
        ("- -a", "- -a"),
        ("-(-a)", "- -a"),
        ("x - -2", "x - -2"),
        ("x - (-2)", "x - -2"),
        ("(-2).x", "(-2).x"),
        ("(2).x", "(2).x"),
        ("-(2).x", "-(2).x"),
        ("-2 * x", "-2 * x"),
        ("not (a < b)", "not a < b"),
        ("(not a) < b", "(not a) < b"),
        ("not (a and b)", "not (a and b)"),
        ("not not a", "not not a"),
        ("(a or b) and c", "(a or b) and c"),
        ("a or (b and c)", "a or b and c"),
        ("a and (b or c)", "a and (b or c)"),
        ("(a and b) and c", "a and b and c"),
        ("a and (b and c)", "a and (b and c)"),
        ("((a)).b.c", "a.b.c"),
        ("(a + b).x", "(a + b).x"),
        ("f((a), [1, (2), -3], all(x in c: (x)))", "f(a, [1, 2, -3], all(x in c: x))"),
        ("at_trigger(norm(pos(a) - pos(b)))", "at_trigger(norm(pos(a) - pos(b)))"),
        ("true or false", "true or false"),
    ],
)
def test_minimal_parentheses(source, printed):
    assert body_of(source) == printed


@pytest.mark.parametrize(
    "source, printed",
    [
        ("1.0", "1"),
        ("0.50", "0.5"),
        ("0.40", "0.4"),
        (".5", "0.5"),
        ("2.5E3", "2500"),
        ("1e-9", "1e-09"),
        ("1e16", "1e+16"),
        ("-0", "-0"),
        ("007", "7"),
        ("-1.5", "-1.5"),
    ],
)
def test_numbers_print_shortest(source, printed):
    assert body_of(source) == printed


def test_a_literal_that_overflows_a_float_is_refused_not_formatted_as_infinity():
    # 1e999 used to lower to inf (and print back as 1e999); it is an out-of-range error now
    with pytest.raises(SpecError, match="out-of-range"):
        body_of("1e999")


def test_number_refuses_nan():
    with pytest.raises(ValueError):
        number(float("nan"))


@given(st.floats(allow_nan=False))
def test_every_float_prints_as_a_number_literal(value):
    text = number(value)
    assert NUMBER_RE.fullmatch(text.removeprefix("-"))
    assert float(text) == value


@given(STRINGS)
def test_strings_are_reescaped(value):
    literal = string(value)
    assert re.fullmatch(r'"([^"\\\n]|\\["\\nt])*"', literal)
    assert decode_string(literal) == value


@FAST
@given(expressions())
def test_expression_roundtrip(expr):
    module = ir.Module(
        path="<string>",
        functions=(ir.FunctionDecl(category="def", name="f", returns="number", body=expr),),
    )
    text = format_module(module)
    again, _ = parse_module(text)
    assert ir.strip_spans(again) == ir.strip_spans(module)
    assert ir_equal(again, module)


def test_long_chains_format_without_recursion():
    text = "gate g() = " + " + ".join(["x"] * 3000) + " > 0 and " + " and ".join(["y"] * 3000)
    out = format_text(text + "\n")
    assert format_text(out) == out
    assert ir_equal(parse_module(out)[0], parse_module(text)[0])


# ---- whole modules -----------------------------------------------------------------------------


@settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
@given(modules())
def test_module_roundtrip(module):
    text = format_module(module)
    again, diagnostics = parse_module(text)
    assert diagnostics == []
    assert ir.strip_spans(again) == ir.strip_spans(module)
    assert ir_equal(again, module)
    assert format_module(again, text) == text


# Whitespace between tokens: a space or newline outside strings and comments.
_GAP = re.compile(r'"(?:[^"\\\n]|\\.)*"|#[^\n]*|[ \n]')
SOURCES = [p.read_text(encoding="utf-8") for p in SPEC_FILES]


def with_comments(draw, text: str) -> str:
    """``text`` with comments, blank lines and spaces put between random tokens."""
    gaps = [m.start() for m in _GAP.finditer(text) if m.group() in " \n"]
    chosen = sorted(set(draw(st.lists(st.sampled_from(gaps), max_size=10)))) if gaps else []
    out, last = [], 0
    for k, pos in enumerate(chosen):
        note = draw(st.text(st.characters(codec="ascii", exclude_characters="\n\r\x00"),
                            max_size=6))
        gap = draw(st.sampled_from([f" # t{k} {note}\n", f"\n# c{k} {note}\n", "\n\n", "\n",
                                    "  ", f"  # t{k}\n\n"]))
        out += [text[last:pos], gap]
        last = pos + 1
    return "".join(out) + text[last:]


@st.composite
def commented_modules(draw):
    return with_comments(draw, format_module(draw(modules())))


@st.composite
def commented_specs(draw):
    return with_comments(draw, draw(st.sampled_from(SOURCES)))


@settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.one_of(commented_modules(), commented_specs()))
def test_comments_survive_anywhere(text):
    out = roundtrip(text)
    for c in scan(text):
        assert c.text in out
    assert "\n\n\n" not in out


# ---- layout and comments -----------------------------------------------------------------------


def test_layout_and_comment_placement():
    source = """\
# header

import "stdlib.reco"   # why
kind k { a: number = 1  # attr
  b: bool }
gate g(x: k) "doc # not a comment" = x.a > 1 and   # after and
  # inside the body
  x.b
task t {  # task
  # before instruction
  instruction "hi \\"there\\"\\n"
  entity e: k { aliases "e" a = 2.50 }  # entity
  stage s {aliases "x"}
  failure f1 {
    role r: k where r.a > 0
      # before choose
      choose lowest -(r.a) * 2
    bind d(r) {
      # only a comment
    }
  }


  # before rubric
  rubric {}
}
# the end
"""
    assert roundtrip(source) == """\
# header

import "stdlib.reco"  # why

kind k {
  a: number = 1  # attr
  b: bool
}

gate g(x: k)
  "doc # not a comment"
  = x.a > 1  # after and
    # inside the body
    and x.b

task t {  # task
  # before instruction
  instruction "hi \\"there\\"\\n"

  entity e: k {
    aliases "e"
    a = 2.5
  }  # entity

  stage s { aliases "x" }

  # before rubric
  rubric {}

  failure f1 {
    role r: k where r.a > 0
      # before choose
      choose lowest -r.a * 2
    bind d(r) {
      # only a comment
    }
  }
}
# the end
"""


def test_comment_inside_a_joined_expression_moves_before_its_item():
    out = roundtrip("task t {\n  success f(a,\n    # why\n    b)\n}\n")
    assert out == "task t {\n  # why\n  success f(a, b)\n}\n"


def test_comment_only_file_and_empty_file():
    assert roundtrip("# just a note\n\n# another\n") == "# just a note\n\n# another\n"
    assert roundtrip("") == ""
    assert roundtrip("\n\n  \n") == ""


def test_long_statements_wrap():
    names = ", ".join(f'"alias number {k}"' for k in range(8))
    chain = " and ".join(f"inside(item_{k}, box)" for k in range(6))
    out = roundtrip(f"task t {{\n failure f {{ aliases {names} }}\n success {chain}\n}}\n")
    lines = out.splitlines()
    assert all(len(line) <= 100 for line in lines)
    assert "  success inside(item_0, box)" in lines
    assert "    and inside(item_5, box)" in lines
    k = next(i for i, line in enumerate(lines) if line.startswith("    aliases "))
    assert lines[k].endswith(",") and lines[k + 1].startswith('      "alias')


def test_author_breaks_are_kept_and_crlf_is_normalized():
    source = "gate g(o: k)\r\n  = a\r\n    and b\r\n"
    assert roundtrip(source) == "gate g(o: k)\n  = a\n    and b\n"


def test_merged_lines_and_fixed_order():
    source = """task t {
  failure f { role r: k  aliases "a"  aliases "b" }
  regularize lambda1 = 0.01
  mask a = 1
  regularize lambda2 = 0.02
  class c[2]: k
  entity e: k
  instruction "i"
}
"""
    assert roundtrip(source) == """task t {
  instruction "i"

  class c[2]: k
  entity e: k

  mask a = 1
  regularize lambda1 = 0.01, lambda2 = 0.02

  failure f {
    aliases "a", "b"
    role r: k
  }
}
"""


def test_lowering_errors_are_refused():
    with pytest.raises(SpecError):
        format_text('task t {\n  instruction "a"\n  instruction "b"\n}\n')
    with pytest.raises(RecoSyntaxError):
        format_text("task t {\n")


def test_unprintable_ir_is_refused():
    bad = ir.Module(path="x", tasks=(ir.TaskDecl(name="t", mask=ir.Mask(entries=())),))
    with pytest.raises(ValueError):
        format_module(bad)


def test_verification_failure_is_a_format_error(monkeypatch):
    from recospec.lang.fmt import printer as fmt

    monkeypatch.setattr(fmt, "format_module", lambda module, source=None: "kind other\n")
    with pytest.raises(FormatError):
        fmt.format_text("kind k\n")


# ---- the command -------------------------------------------------------------------------------

UGLY = "kind k {a: number}\n"
PRETTY = "kind k {\n  a: number\n}\n"


def test_check_reports_and_never_writes(tmp_path, capsys):
    ugly, pretty = tmp_path / "ugly.reco", tmp_path / "pretty.reco"
    ugly.write_text(UGLY)
    pretty.write_text(PRETTY)
    assert main(["fmt", "--check", str(pretty)]) == 0
    assert main(["fmt", "--check", str(ugly), str(pretty)]) == 1
    assert f"would reformat {ugly}" in capsys.readouterr().out
    assert ugly.read_text() == UGLY


def test_fmt_rewrites_files_and_directories(tmp_path):
    (tmp_path / "sub").mkdir()
    a, b = tmp_path / "a.reco", tmp_path / "sub" / "b.reco"
    a.write_text(UGLY)
    b.write_text(UGLY)
    a.chmod(0o640)
    assert main(["fmt", str(tmp_path)]) == 0
    assert a.read_text() == PRETTY and b.read_text() == PRETTY
    assert stat.S_IMODE(a.stat().st_mode) == 0o640
    assert main(["fmt", "--check", str(tmp_path)]) == 0
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["a.reco", "b.reco", "sub"]


def test_missing_file_is_a_usage_error(tmp_path, capsys):
    good = tmp_path / "good.reco"
    good.write_text(UGLY)
    assert main(["fmt", str(tmp_path / "absent.reco"), str(good)]) == 2
    assert "absent.reco" in capsys.readouterr().err
    assert good.read_text() == PRETTY


def test_syntax_error_is_reported_and_file_left_alone(tmp_path, capsys):
    bad, bad_bytes = tmp_path / "bad.reco", tmp_path / "bytes.reco"
    bad.write_text("kind k {\n  a number\n}\n")
    bad_bytes.write_bytes(b"kind \xff\n")
    assert main(["fmt", str(bad), str(bad_bytes)]) == 1
    err = capsys.readouterr().err
    assert f"{bad}:2:5: error[syntax-unexpected-token]" in err
    assert "syntax-bad-encoding" in err
    assert bad.read_text() == "kind k {\n  a number\n}\n"
    assert bad_bytes.read_bytes() == b"kind \xff\n"


def test_interrupted_write_keeps_the_original(tmp_path, monkeypatch):
    path = tmp_path / "a.reco"
    path.write_text(UGLY)

    def interrupted(src, dst):
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "replace", interrupted)
    assert main(["fmt", str(path)]) == 130
    assert path.read_text() == UGLY
    assert [p.name for p in tmp_path.iterdir()] == ["a.reco"]


def test_write_goes_through_a_temp_file_in_the_same_directory(tmp_path, monkeypatch):
    path = tmp_path / "a.reco"
    path.write_text(UGLY)
    calls = []
    real = os.replace

    def spy(src, dst):
        calls.append((Path(src), Path(dst), Path(src).read_text()))
        real(src, dst)

    monkeypatch.setattr(os, "replace", spy)
    assert main(["fmt", str(path)]) == 0
    [(src, dst, text)] = calls
    assert src.parent == tmp_path and dst == path and text == PRETTY


def test_symlink_is_followed(tmp_path):
    target = tmp_path / "real.reco"
    target.write_text(UGLY)
    link = tmp_path / "link.reco"
    link.symlink_to(target)
    assert main(["fmt", str(link)]) == 0
    assert link.is_symlink() and target.read_text() == PRETTY


def test_internal_failure_leaves_the_file_alone(tmp_path, monkeypatch, capsys):
    from recospec.lang.fmt import printer as fmt

    path = tmp_path / "a.reco"
    path.write_text(UGLY)
    monkeypatch.setattr(fmt, "format_module", lambda module, source=None: "kind other\n")
    assert main(["fmt", str(path)]) == 1
    assert "fmt-internal" in capsys.readouterr().err
    assert path.read_text() == UGLY
