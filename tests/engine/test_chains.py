"""Left folds as one node (engine/chains.py): any length, the nested tree's value, bit for bit.

A chain's closure, its fused function and its numpy evaluation must give exactly what a
left-to-right fold of the same operations gives in Python (float addition is not associative,
so the order is checked, not just the sum), fold constants the way the nested tree did, and
keep every read, trigger and latch of its parts.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from states import spec_of

from recospec.engine.backends import ARRAY, SCALAR
from recospec.engine.bound import Bound
from recospec.engine.chains import LeftFold
from recospec.engine.closures import Grounder
from recospec.engine.fuse import fuse
from recospec.lang.loader import load

TASK = "soda_can_disposal"


def _grounder(backend=SCALAR):
    spec = spec_of(TASK)
    return Grounder(spec, spec.tasks[TASK], backend)


def _bind(text: str, backend=SCALAR) -> Bound:
    """An expression of the soda-can task, through the parser (a gate wraps it)."""
    from recospec.lang.lower import parse_module

    module, _ = parse_module(f"def probe() -> number = {text}\n")
    return _grounder(backend).bind(module.functions[0].body)


def _view(x: float, y: float = 0.0) -> dict:
    return {("pos", "can_1"): (x, y, 0.0), ("pos", "gripper"): (y, x, 1.0)}


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-1e16, 1e16), min_size=3, max_size=40), st.floats(-1e16, 1e16))
def test_a_long_sum_is_one_node_with_the_left_folds_value(terms, x):
    text = " + ".join(["pos(can_1).x"] + [repr(t) for t in terms])
    bound = _bind(text)
    assert len(bound.chain) == len(terms) and len(bound.parts) == len(terms) + 1
    expected = x
    for t in terms:
        expected = expected + t
    view = _view(x)
    assert bound.fn(view) == expected
    assert fuse([bound])(view)[0] == expected
    batch = {k: tuple(np.array([c]) for c in v) for k, v in view.items()}
    assert _bind(text, ARRAY).fn(batch)[0] == expected


def test_constants_before_the_first_read_fold_and_after_it_stay():
    bound = _bind("1 + 2 + pos(can_1).x + 3 - 4")
    assert [p.const for p in bound.parts if p.is_const] == [3.0, 3.0, 4.0]
    assert bound.fn(_view(0.5)) == ((3.0 + 0.5) + 3.0) - 4.0


def test_a_constant_false_still_short_circuits_a_chain_of_and():
    bound = _bind("select(false and pos(can_1).x > 0 and pos(gripper).x > 0, 1, 2)")
    assert bound.is_const and bound.const == 2.0


def test_mixed_operators_and_vectors_fold_in_order():
    bound = _bind("norm(pos(can_1) - pos(gripper) + pos(can_1) * 2 - pos(gripper) / 4)")
    a, g = (0.25, -1.5, 0.0), (-1.5, 0.25, 1.0)
    v = [a[i] - g[i] + a[i] * 2 - g[i] / 4 for i in range(3)]
    assert bound.fn(_view(0.25, -1.5)) == math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])


def test_a_step_that_is_not_an_operation_on_the_fold_restarts_it():
    base = _bind("pos(can_1).x")
    fold = LeftFold(base)
    g = _grounder()
    one = _bind("pos(gripper).x")
    fold.push(lambda left: g._fold(SCALAR.maximum, "number", [left, one]))
    fold.push(lambda left: g._fold(SCALAR.maximum, "number", [left, one]))
    fold.push(lambda left: one)  # ignores its left operand: the chain so far is dropped
    assert fold.bound() is one


def test_quantifiers_and_max_over_a_thousand_terms(tmp_path):
    count = 1000  # the most instances a class may have (lang/lower.py)
    text = f"""kind thing
def big(t: thing) -> number = max({", ".join(["pos(t).x"] + [str(i) for i in range(count)])})
task t {{
  class item[{count}]: thing
  success sum(i in item: pos(i).x) > count(i in item: pos(i).y > 0) and all(i in item: pos(i).y > 0)
}}
"""
    (tmp_path / "t.reco").write_text(text)
    spec = load(tmp_path / "t.reco").spec
    g = Grounder(spec, spec.tasks["t"])
    success = g.bind(spec.tasks["t"].success)
    view = {("pos", f"item_{i + 1}"): (float(i), 1.0, 0.0) for i in range(count)}
    assert success.fn(view) is True
    assert fuse([success])(view)[0] is True
    biggest = g.bind_call("big", ("item_1",))
    assert len(biggest.chain) == count and biggest.fn(view) == count - 1
    assert fuse([biggest])(view)[0] == count - 1
