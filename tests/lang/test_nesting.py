"""How deeply an expression nests (lang/nesting.py), and the rule and diagnostics built on it.

Chains cost no level however long; nesting costs one per level; a call costs the levels of the
body it inlines. Counting uses no recursion (any depth is counted), the lint rule reports each
place once, at the place, and far deeper source is a located ``syntax-too-deep``.
"""

from __future__ import annotations

import pytest

from recospec.errors import RecoSyntaxError
from recospec.lang import ir
from recospec.lang.lint import nesting as rule
from recospec.lang.loader import load
from recospec.lang.lower import parse_module
from recospec.lang.nesting import MAX_NESTING, depth, function_depths, levels


def _body(text: str) -> ir.Expr:
    module, _ = parse_module(f"def f() -> number = {text}\n")
    return module.functions[0].body


def _spec(tmp_path, text: str) -> ir.Spec:
    (tmp_path / "s.reco").write_text(text, encoding="utf-8")
    return load(tmp_path / "s.reco", check=False).spec


@pytest.mark.parametrize(("text", "expected"), [
    ("x", 1),
    (" + ".join(["x"] * 5000), 2),  # a chain: one level, its operands the next
    (" - ".join(["x"] * 50) + " * y / z", 3),
    ("a - (b - (c - d))", 4),
    ("(a + b) * c", 3),
    ("a and b or c and d or e", 3),
    ("- - - x", 4),
    ("abs(abs(x))", 3),
    ("pos(a).x", 3),
    ("max(" + ", ".join(["x"] * 3000) + ")", 2),
])
def test_levels(text, expected):
    assert max(level for _, level in levels(_body(text))) == expected


def test_counting_never_recurses():
    expr: ir.Expr = ir.Num(value=1)
    for _ in range(50000):
        expr = ir.Unary(op="-", operand=expr)
    assert depth(ir.Spec(root="x", modules=()), expr, {}) == 50001


def test_calls_count_the_levels_of_the_body_they_inline(tmp_path):
    spec = _spec(tmp_path, """kind k
def inner(a: k) -> number = -pos(a).x
def outer(a: k) -> number = -inner(a)
def loop_a(a: k) -> number = loop_b(a)
def loop_b(a: k) -> number = -loop_a(a)
""")
    depths = function_depths(spec)
    assert depths["inner"] == 4 and depths["outer"] == 2 + depths["inner"]
    assert depths["loop_a"] >= 1 and depths["loop_b"] >= 2  # a cycle ends (recursion.py reports)


def test_a_long_call_chain_is_measured_without_recursion(tmp_path):
    lines = ["kind k", "def f0(a: k) -> number = pos(a).x"]
    lines += [f"def f{i}(a: k) -> number = f{i - 1}(a)" for i in range(1, 3000)]
    spec = _spec(tmp_path, "\n".join(lines) + "\n")
    assert function_depths(spec)["f2999"] == 3002
    found = rule.diagnose(spec)  # one place: the call where the bound is first passed
    assert len(found) == 1 and "f" in found[0].message and "inlined" in found[0].message


def test_each_place_is_reported_once_at_the_first_level_past_the_bound(tmp_path):
    minus = "-" * (MAX_NESTING + 20)
    spec = _spec(tmp_path, f"kind k\ndef f(a: k) -> number = {minus}pos(a).x + {minus}pos(a).y\n")
    (found,) = rule.diagnose(spec)
    assert found.code == "nesting-too-deep" and found.span.line == 2
    assert found.span.column == len("def f(a: k) -> number = ") + MAX_NESTING  # the 101st level
    assert f"at most {MAX_NESTING} levels" in found.message and found.hint


def test_far_deeper_source_is_a_syntax_error_at_its_deepest_place():
    text = "gate g() = true\n\ngate h() = " + "not " * 3000 + "x\n"
    with pytest.raises(RecoSyntaxError) as info:
        parse_module(text)
    d = info.value.diagnostic
    assert d.code == "syntax-too-deep" and d.span.line == 3 and d.span.column > 1000
    assert f"at most {MAX_NESTING} levels" in d.message and "flatten" in d.hint
