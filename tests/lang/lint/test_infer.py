"""The type walk: each expression form's type, and robustness on any expression tree."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from recospec.lang import ir
from recospec.lang.diagnostics import sort_key
from recospec.lang.lint import lint
from recospec.lang.lint.infer import ExprChecker
from recospec.lang.lint.scopes import function_scope, task_scope
from recospec.lang.loader import load
from recospec.lang.typesys import BOOL, NUMBER, VECTOR, Type

from .cases import BASE

SPEC = load("case.reco", text=BASE).spec
TASK = SPEC.task("pick")


def infer(text: str) -> tuple[Type, list[str]]:
    """The type of ``text`` written as the pick task's success predicate, and the codes."""
    spec = load("case.reco", text=BASE.replace("all(c in can: inside(c, bin))", text)).spec
    task = spec.task("pick")
    checker = ExprChecker(spec)
    checker.out = []
    found = checker.infer(task.success, task_scope(task, "the test"), False)
    return found, [d.code for d in checker.out]


@pytest.mark.parametrize(
    "text, expected",
    [
        ("1 + 2 * 3", NUMBER),
        ("pos(can_1) - pos(bin)", VECTOR),
        ("2 * pos(can_1)", VECTOR),
        ("pos(can_1) / 2", VECTOR),
        ("-pos(can_1)", VECTOR),
        ("pos(can_1).z", NUMBER),
        ("bin.radius", NUMBER),
        ("goal(can_1).radius", NUMBER),
        ("[1, 2, 3]", VECTOR),
        ("norm(pos(can_1)) < bin.radius", BOOL),
        ("goal(can_1) == bin", BOOL),
        ("count(c in can: held(c) > 0.5)", NUMBER),
        ("sum(c in can: pos(c).z)", NUMBER),
        ("any(c in can: touched(c))", BOOL),
        ("select(touched(bin), pos(bin), pos(can_1))", VECTOR),
        ("min(1, 2, 3, 4)", NUMBER),
        ("clip(q_grasp(gripper, can_1), 0, 1)", NUMBER),
        ("sqrt(abs(angle(bin)))", NUMBER),
        ("contact(gripper, can_1) and not touched(bin) or false", BOOL),
        ("grasp(gripper, can_1)", NUMBER),
        ("inside(can_1, bin)", BOOL),
    ],
)
def test_well_typed(text, expected):
    assert infer(text) == (expected, [])


@pytest.mark.parametrize(
    "text, codes",
    [
        ("true + 1", ["type-mismatch"]),
        ("1 and true", ["type-mismatch"]),
        ("pos(can_1) * pos(bin)", ["type-mismatch"]),
        ("1 / pos(bin)", ["type-mismatch"]),
        ("pos(bin) < 1", ["type-mismatch"]),
        ("true == true", ["type-mismatch"]),
        ("pos(1)", ["type-mismatch"]),
        ("norm(1)", ["type-mismatch"]),
        ("at_trigger(bin)", ["misplaced-at-trigger", "type-mismatch"]),
        ("select(1, 2, 3)", ["type-mismatch"]),
        ("pos(bin).q", ["bad-member"]),
        ("gripper.radius", ["unknown-attribute"]),
        ("goal(can_1).nothing", ["unknown-attribute"]),
        ("grasp(gripper, bin)", ["wrong-kind"]),
        ("grasp(1, can_1)", ["type-mismatch"]),
        ("max(1)", ["wrong-arity"]),
        ("inside(can_1)", ["wrong-arity"]),
        ("nothing(1)", ["undefined-function"]),
        ("nobody", ["undefined-name"]),
        ("can", ["class-as-value"]),
        ("all(c in bin: true)", ["undefined-class"]),
    ],
)
def test_ill_typed(text, codes):
    assert sorted(infer(text)[1]) == sorted(codes)


def test_a_failed_subexpression_is_reported_once():
    _, codes = infer("norm(pos(nobody) + pos(bin)) + 1 < 2 and true")
    assert codes == ["undefined-name"]


def test_deep_ir_reports_expression_too_deep_instead_of_crashing():
    expr: ir.Expr = ir.Num(value=1)
    for _ in range(20000):
        expr = ir.Unary(op="-", operand=expr)
    fn = SPEC.functions["dist"]
    diags = ExprChecker(SPEC).check(expr, function_scope(fn), NUMBER)
    assert [d.code for d in diags] == ["expression-too-deep"]


def test_a_long_chain_is_checked_without_recursion():
    assert infer(" + ".join(["1"] * 5000) + " > 0") == (BOOL, [])


# ---- property: any expression tree, in any context, checks without an exception -----------

NAMES = st.sampled_from(["can_1", "bin", "gripper", "can", "obj", "x", "nobody"])
FUNCS = st.sampled_from(["pos", "norm", "min", "at_trigger", "select", "goal", "dist", "inside",
                         "holding", "nope"])
LEAVES = st.one_of(
    st.builds(ir.Num, value=st.floats(-10, 10)),
    st.builds(ir.Bool, value=st.booleans()),
    st.builds(ir.Ref, name=NAMES),
)


def _extend(children):
    return st.one_of(
        st.builds(ir.Unary, op=st.sampled_from(["-", "not"]), operand=children),
        st.builds(
            ir.Binary,
            op=st.sampled_from(["+", "-", "*", "/", "and", "or", "<", "==", "!="]),
            left=children,
            right=children,
        ),
        st.builds(ir.Member, target=children, name=st.sampled_from(["x", "radius", "w"])),
        st.builds(ir.Call, func=FUNCS, args=st.lists(children, max_size=3).map(tuple)),
        st.builds(
            ir.Quantifier,
            quant=st.sampled_from(["all", "any", "count", "sum"]),
            var=st.just("x"),
            domain=st.sampled_from(["can", "bin"]),
            body=children,
        ),
        st.builds(ir.Vector, items=st.tuples(children, children, children)),
    )


EXPRS = st.recursive(LEAVES, _extend, max_leaves=12)


@settings(max_examples=150, deadline=None)
@given(EXPRS)
def test_any_expression_checks_and_every_message_says_expected(expr):
    task = TASK.model_copy(update={"success": expr})
    fn = SPEC.functions["dist"].model_copy(update={"name": "probe", "body": expr})
    module = ir.Module(path="case.reco", functions=(fn,), tasks=(task,))
    spec = SPEC.model_copy(update={"modules": (*SPEC.modules[:-1], module)})
    diags = lint(spec)
    assert all(d.message.startswith("expected ") for d in diags)
    assert all(d.level in ("error", "warning") for d in diags)
    assert diags == sorted(diags, key=sort_key)
