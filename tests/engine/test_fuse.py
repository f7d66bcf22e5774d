"""Fused single-state evaluation (engine/fuse.py) computes exactly what the closures compute.

Every component, gate and def of the shipped specs, grounded on every fitting entity tuple, is
evaluated both ways on random states, extreme values included (huge, tiny, infinite, NaN): the
results must be identical (NaN where NaN), not merely close.
"""

from __future__ import annotations

import itertools
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from states import TASK_FILES, entity_names, spec_of, states

from recospec.engine.backends import SCALAR
from recospec.engine.bound import GroundingError
from recospec.engine.closures import Grounder
from recospec.engine.fuse import fuse
from recospec.engine.state import make_view

EXTREME = st.one_of(
    st.floats(-3, 3),
    st.sampled_from([0.0, -0.0, 1e-300, -1e-300, 1e-9, -1e-9, 1e300, -1e300, math.inf,
                     -math.inf, math.nan, 0.5, 0.04]),
)


def _readable(key, names) -> bool:
    """Whether the states strategy has ``key`` (grasp and contact only from the gripper)."""
    if key[0] == "grasp":
        return key[1] == "gripper"
    return key[0] in ("pos", "angle") or "gripper" in key[1:]


def _bounds(task: str):
    spec = spec_of(task)
    grounder = Grounder(spec, spec.tasks[task])
    names = entity_names(task)
    out = []
    for decl in spec.functions.values():
        for args in itertools.islice(itertools.product(names, repeat=len(decl.params)), 40):
            try:
                bound = grounder.bind_call(decl.name, args)
            except GroundingError:
                continue
            if not bound.is_const and all(_readable(k, names) for k in bound.reads.keys):
                out.append((decl.name, args, bound))
    return out


BOUNDS = {task: _bounds(task) for task in TASK_FILES}


def same(a, b) -> bool:
    if isinstance(a, tuple):
        return isinstance(b, tuple) and len(a) == len(b) and all(map(same, a, b))
    if isinstance(a, float) and math.isnan(a):
        return isinstance(b, float) and math.isnan(b)
    return type(a) is type(b) and a == b and (not isinstance(a, float)
                                              or math.copysign(1, a) == math.copysign(1, b))


def test_every_task_has_expressions_to_fuse():
    assert all(len(b) > 10 for b in BOUNDS.values())


@pytest.mark.parametrize("task", sorted(TASK_FILES))
@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_fused_equals_the_closures(task, data):
    trigger = data.draw(states(task, coords=EXTREME))
    state = data.draw(states(task, coords=EXTREME))
    bounds = BOUNDS[task]
    for _, _, bound in bounds:
        view = make_view(trigger, bound.reads.keys, False)
        for slot in bound.triggers:
            slot.measure(view)
        for latch in bound.latches:
            latch.reset(view, SCALAR)
    for name, args, bound in bounds:
        view = make_view(state, bound.reads.keys, False)
        try:
            expected = bound.fn(view)
        except (ArithmeticError, ValueError) as exc:  # the closures raise: so must the fusion
            with pytest.raises(type(exc)):
                fuse([bound])(view)
            continue
        got = fuse([bound])(view)[0]
        assert same(got, expected), (name, args, got, expected)
        clean = fuse([bound], wrap=SCALAR.sanitize)(view)[0]
        if not isinstance(expected, tuple):
            assert same(clean, SCALAR.sanitize(expected)), (name, args)


def test_shared_reads_and_subexpressions_are_written_once():
    spec = spec_of("soda_can_disposal")
    grounder = Grounder(spec, spec.tasks["soda_can_disposal"])
    a = grounder.bind_call("dist", ("gripper", "can_1"))
    b = grounder.bind_call("near", ("gripper", "can_1"))
    source = fuse([a, b]).source
    assert source.count("v[") == 2  # pos(gripper) and pos(can_1), each read once
    assert source.count("F") >= 1 and "return [" in source


def test_constants_and_unmarked_operations_are_kept():
    spec = spec_of("toolbox_organization")
    grounder = Grounder(spec, spec.tasks["toolbox_organization"])
    bound = grounder.bind_call("close", ("toolbox_lid",))
    fused = fuse([bound, 1.0, 0.0])
    view = {("angle", "toolbox_lid"): 0.3}
    for slot in bound.triggers:
        slot.measure(view)
    assert fused(view) == [bound.fn(view), 1.0, 0.0]


def test_generated_source_holds_no_spec_text():
    """The fused code embeds only names it made (t0, F1, K2, ...), literal floats and the
    engine's own operator templates: entity names, function names and keys are data."""
    import re
    import tokenize
    from io import StringIO

    ours = re.compile(r"^(t|[FKCSLB])\d+$|^(fused|v|_unmeasured|_latched)$")
    python = {"def", "return", "if", "else", "and", "or", "not", "is", "True", "False",
              "bool", "float", "abs", "value", "measured", "__class__"}
    for task, bounds in BOUNDS.items():
        for name, args, bound in bounds:
            source = fuse([bound], wrap=SCALAR.sanitize).source
            for tok in tokenize.generate_tokens(StringIO(source).readline):
                assert tok.type != tokenize.STRING, (task, name, source)
                if tok.type == tokenize.NAME:
                    assert ours.match(tok.string) or tok.string in python, (task, name, tok)
                if tok.type == tokenize.NUMBER:
                    float(tok.string)  # a literal number, nothing else
