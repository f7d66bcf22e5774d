"""Class 7: the scalar, fused, numpy and torch paths agree on extreme inputs, bit for bit.

The issue: ``max(-1, NaN)`` was -1 on a single state (Python's ``max`` keeps its first argument
when the second is unordered) and NaN, cleaned to 0, in a batch (``np.where(a >= b, a, b)``),
although the docs call the two bit-identical. The rule now, in every backend
(docs/compiler.md, "Numbers"; docs/decisions.md): IEEE arithmetic, NaN through every operation
(``max``/``min``/``clip`` included), comparisons with NaN false, ``|denominator| < 1e-9`` ->
+-1e-9 by its sign (NaN stays NaN), ``sqrt`` of a negative 0, ``max`` ties to its first
argument; then NaN -> 0 and a clip to +-1e12 at the end.

Checked three ways: every operation on every pair of special values; random builtin expressions
on states drawn from {NaN, +-inf, +-1e308, +-5e-324, +-0, ordinary floats}; and every failure of
the three paper tasks, its reward reset on a recorded trigger and stepped on recorded states
poisoned with such values. torch runs in float64 on the CPU and must give the same bits too.
"""

from __future__ import annotations

import functools
import itertools
import math
import warnings
from pathlib import Path

import numpy as np
import pytest
from agreement import TORCH, assert_agree, bits, bound_paths, reward_paths, rows
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from states import spec_of, states

from recospec.compiler.canonical import canonical_descriptor
from recospec.engine.backends import ARRAY, SCALAR
from recospec.engine.bound import GroundingError
from recospec.engine.closures import Grounder
from recospec.lang import ir
from recospec.reward.trajectory import read_trajectory

SPECIAL = [math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, -5e-324, 0.0, -0.0, 1e-9, -1e-9,
           1e-10, 0.5, -3.0]
EXTREME = st.one_of(st.sampled_from(SPECIAL), st.floats(-3, 3), st.floats())
TASK = "soda_can_disposal"
RANKING = Path(__file__).resolve().parents[2] / "examples" / "ranking"
TASKS = ("soda_can_disposal", "toolbox_organization", "sorting_vegetables")  # the paper's three
# No shrinking: a failure's many nested draws took Hypothesis over five minutes to shrink, and
# the failing example (the expression, the states) is readable as drawn.
SLOW = {"deadline": None, "phases": [Phase.explicit, Phase.reuse, Phase.generate],
        "suppress_health_check": [HealthCheck.too_slow]}


# ---- every operation on every pair of special values ------------------------------------------

def _operation_paths(name: str, args: tuple) -> list[str]:
    """``name`` applied to ``args`` by Python floats, the fused inline text, numpy and torch
    (tensor operands, and each operand alone as a tensor beside a number)."""
    scalar = getattr(SCALAR, name)
    out = [bits(scalar(*args))]
    template = getattr(scalar, "inline", None)
    if template is not None:  # the fused path's own text for the operation
        names = [f"x{i}" for i in range(len(args))]
        uses = getattr(scalar, "uses", {})
        code = template.format(*names, **{k: k for k in uses})
        out.append(bits(eval(code, {**uses, **dict(zip(names, args))})))  # noqa: S307 - ours
    with ARRAY.quiet():
        out.append(bits(getattr(ARRAY, name)(*args)))
        out += rows(getattr(ARRAY, name)(*(np.array([a]) for a in args)), 1)
    if TORCH is not None:
        import torch

        def tensor(a):
            return torch.tensor([a], dtype=torch.float64)

        out += rows(getattr(TORCH, name)(*map(tensor, args)), 1)
        for i in range(len(args)):
            mixed = [tensor(a) if j == i else a for j, a in enumerate(args)]
            out += rows(getattr(TORCH, name)(*mixed), 1)
    return out


@pytest.mark.parametrize("name", ["div", "maximum", "minimum"])
def test_every_binary_operation_agrees_on_every_special_pair(name):
    for a, b in itertools.product(SPECIAL, SPECIAL):
        got = _operation_paths(name, (a, b))
        assert len(set(got)) == 1, (name, a, b, got)


@pytest.mark.parametrize("name", ["sqrt", "absolute", "sanitize"])
def test_every_unary_operation_agrees_on_every_special_value(name):
    for a in SPECIAL:
        got = _operation_paths(name, (a,))
        assert len(set(got)) == 1, (name, a, got)


def test_the_rule_for_non_finite_values():
    nan = math.nan
    assert math.isnan(SCALAR.maximum(-1.0, nan)) and math.isnan(SCALAR.maximum(nan, -1.0))
    assert math.isnan(SCALAR.minimum(1.0, nan)) and math.isnan(SCALAR.div(1.0, nan))
    assert math.isnan(SCALAR.sqrt(nan)) and SCALAR.sqrt(-math.inf) == 0.0
    assert bits(SCALAR.maximum(-0.0, 0.0)) == bits(-0.0)  # a tie gives the first argument
    assert SCALAR.div(1.0, -0.0) == 1.0 / 1e-9 and SCALAR.div(1.0, -1e-10) == -1.0 / 1e-9
    assert SCALAR.sanitize(nan) == 0.0 and SCALAR.sanitize(-math.inf) == -1e12


# ---- random builtin expressions on extreme states ---------------------------------------------

ENTITIES = ("gripper", "can_1", "trash_can")
LITERALS = st.sampled_from([math.inf, -math.inf, 1e308, -1e308, 5e-324, 0.0, -0.0, 1e-9, 1.0,
                            -2.5])


def _call(func: str, *args: ir.Expr) -> ir.Call:
    return ir.Call(func=func, args=tuple(args))


def _refs(names):
    return st.sampled_from(names).map(lambda n: ir.Ref(name=n))


def _number_leaves(names):
    e = _refs(names)
    return st.one_of(
        LITERALS.map(lambda v: ir.Num(value=v)),
        st.builds(lambda r, m: ir.Member(target=_call("pos", r), name=m), e, st.sampled_from("xyz")),
        e.map(lambda r: _call("angle", r)),
        e.map(lambda r: _call("held", r)),
    )


@functools.cache
def numbers(depth: int, names: tuple[str, ...] = ENTITIES):
    """Number-valued IR over the builtins (what lint would accept: no nested at_trigger)."""
    leaves = _number_leaves(names)
    if depth == 0:
        return leaves
    n, b, v = numbers(depth - 1, names), bools(depth - 1, names), vectors(depth - 1, names)
    inner = numbers(depth - 1, (*names, "c")) if "c" not in names else n
    return st.one_of(
        leaves,
        st.builds(lambda op, x, y: ir.Binary(op=op, left=x, right=y), st.sampled_from("+-*/"), n, n),
        n.map(lambda x: ir.Unary(op="-", operand=x)),
        st.builds(_call, st.sampled_from(["abs", "sqrt"]), n),
        leaves.map(lambda x: _call("at_trigger", x)),
        st.builds(lambda f, xs: _call(f, *xs), st.sampled_from(["min", "max"]),
                  st.lists(n, min_size=2, max_size=4)),
        st.builds(lambda x, lo, hi: _call("clip", x, lo, hi), n, n, n),
        v.map(lambda x: _call("norm", x)),
        st.builds(lambda c, x, y: _call("select", c, x, y), b, n, n),
        st.builds(lambda x, m: ir.Member(target=x, name=m), v, st.sampled_from("xyz")),
        inner.map(lambda body: ir.Quantifier(quant="sum", var="c", domain="can", body=body)),
    )


@functools.cache
def bools(depth: int, names: tuple[str, ...] = ENTITIES):
    others = [n for n in names if n != "gripper"]
    leaves = st.one_of(st.booleans().map(lambda v: ir.Bool(value=v)),
                       _refs(others).map(lambda r: _call("contact", ir.Ref(name="gripper"), r)))
    if depth == 0:
        return leaves
    n, b = numbers(depth - 1, names), bools(depth - 1, names)
    return st.one_of(
        leaves,
        st.builds(lambda op, x, y: ir.Binary(op=op, left=x, right=y),
                  st.sampled_from(["<", "<=", ">", ">=", "==", "!="]), n, n),
        st.builds(lambda op, x, y: ir.Binary(op=op, left=x, right=y),
                  st.sampled_from(["and", "or"]), b, b),
        b.map(lambda x: ir.Unary(op="not", operand=x)),
    )


@functools.cache
def vectors(depth: int, names: tuple[str, ...] = ENTITIES):
    leaves = _refs(names).map(lambda r: _call("pos", r))
    if depth == 0:
        return leaves
    n, v = numbers(depth - 1, names), vectors(depth - 1, names)
    return st.one_of(
        leaves,
        st.builds(lambda x, y, z: ir.Vector(items=(x, y, z)), n, n, n),
        st.builds(lambda op, x, y: ir.Binary(op=op, left=x, right=y), st.sampled_from("+-"), v, v),
        st.builds(lambda x, s: ir.Binary(op="*", left=x, right=s), v, n),
        st.builds(lambda s, x: ir.Binary(op="*", left=s, right=x), n, v),
        st.builds(lambda x, s: ir.Binary(op="/", left=x, right=s), v, n),
        v.map(lambda x: ir.Unary(op="-", operand=x)),
    )


@st.composite
def extreme_states(draw, task: str = TASK):
    """A full state of ``task`` whose every number may be NaN, infinite, huge or subnormal."""
    state = draw(states(task, coords=EXTREME))
    for table in state["grasp"].values():
        for k in table:
            table[k] = draw(EXTREME)
    return state


@settings(max_examples=300, **SLOW)
@given(expr=st.one_of(numbers(3), bools(2), vectors(2)), data=st.data())
def test_random_builtin_expressions_agree_on_extreme_states(expr, data):
    spec = spec_of(TASK)
    task = spec.tasks[TASK]
    n = data.draw(st.integers(1, 4))
    trigger = data.draw(extreme_states())
    batch = [data.draw(extreme_states()) for _ in range(n)]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # quiet() must leave no numpy warning behind
        paths = bound_paths(lambda xp: Grounder(spec, task, xp).bind(expr), trigger, batch)
    assert_agree(paths, repr(expr))


def test_the_issues_example_max_of_minus_one_and_nan():
    spec = spec_of(TASK)
    task = spec.tasks[TASK]
    expr = _call("max", ir.Num(value=-1.0), ir.Member(target=_call("pos", ir.Ref(name="can_1")),
                                                       name="x"))
    state = {"pos": {"can_1": [math.nan, 0.0, 0.0]}}
    paths = bound_paths(lambda xp: Grounder(spec, task, xp).bind(expr), state, [state, state])
    assert_agree(paths, "max(-1, NaN)")
    assert paths["closure"] == ["nan", "nan"]


@pytest.mark.parametrize("task", TASKS)
@settings(max_examples=25, **SLOW)
@given(data=st.data())
def test_every_shipped_function_agrees_on_extreme_states(task, data):
    spec = spec_of(task)
    decl_task = spec.tasks[task]
    names = _entities(task)
    decl = data.draw(st.sampled_from(sorted(spec.functions)), label="function")
    args = tuple(data.draw(st.sampled_from(names)) for _ in spec.functions[decl].params)
    try:
        probe = Grounder(spec, decl_task).bind_call(decl, args)
    except GroundingError:  # e.g. an attribute the entity's kind lacks: nothing to compare
        return
    if probe.latches or not all(_readable(k) for k in probe.reads.keys):
        return  # latched needs a reward's memory: the reward test below covers it
    trigger = data.draw(extreme_states(task))
    batch = [data.draw(extreme_states(task)) for _ in range(data.draw(st.integers(1, 3)))]
    paths = bound_paths(lambda xp: Grounder(spec, decl_task, xp).bind_call(decl, args), trigger,
                        batch)
    assert_agree(paths, f"{decl}{args}")


def _entities(task: str) -> list[str]:
    from recospec.engine.entities import task_entities

    spec = spec_of(task)
    return list(task_entities(spec, spec.tasks[task]))


def _readable(key) -> bool:
    """Whether the states strategy fills ``key`` (grasp and contact only from the gripper)."""
    if key[0] == "grasp":
        return key[1] == "gripper"
    return key[0] in ("pos", "angle") or "gripper" in key[1:]


# ---- every failure's reward on recorded states poisoned with extreme values --------------------

@functools.cache
def _recorded(failure: str) -> tuple[dict, ...]:
    path = sorted((RANKING / failure).glob("*_recovery.npz"))[0]
    return read_trajectory(path).states


def _poisoned(draw, state: dict) -> dict:
    """A copy of ``state`` with some of its numbers replaced by extreme values."""
    out: dict = {}
    for channel, table in state.items():
        out[channel] = {}
        for key, value in table.items():
            if isinstance(value, dict):
                out[channel][key] = {k: (draw(EXTREME) if not isinstance(v, bool) and
                                         draw(st.integers(0, 4)) == 0 else v)
                                     for k, v in value.items()}
            elif isinstance(value, list):
                out[channel][key] = [draw(EXTREME) if draw(st.integers(0, 4)) == 0 else x
                                     for x in value]
            else:
                out[channel][key] = draw(EXTREME) if draw(st.integers(0, 4)) == 0 else value
    return out


# every failure of the three tasks has recorded rollouts (tests/reward/test_reference_set.py)
CASES = [(task, f.name) for task in TASKS for f in spec_of(task).tasks[task].failures]


@pytest.mark.parametrize(("task", "failure"), CASES)
@settings(max_examples=8, **SLOW)
@given(data=st.data())
def test_every_failures_reward_agrees_row_by_row(task, failure, data):
    spec = spec_of(task)
    descriptor = canonical_descriptor(spec, task, failure)
    recorded = _recorded(failure)
    variant = data.draw(st.sampled_from(["M3", "M4", "potential"]))
    trigger = recorded[0] if data.draw(st.integers(0, 3)) else _poisoned(data.draw, recorded[0])
    n = data.draw(st.integers(1, 3))
    pairs = []
    for _ in range(n):
        t = data.draw(st.integers(0, len(recorded) - 2))
        pairs.append((_poisoned(data.draw, recorded[t]), _poisoned(data.draw, recorded[t + 1])))
    actions = [[data.draw(EXTREME) for _ in range(4)] for _ in range(n)]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        paths = reward_paths(spec, descriptor, trigger, pairs, actions, variant)
    assert_agree(paths, f"{failure} {variant}")
