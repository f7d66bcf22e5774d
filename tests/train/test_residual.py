"""Eq. 1: a = clip(a_b + beta * scale * clip(a_r, -1, 1)), per-dimension scales, projection."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from recospec.errors import UsageError
from recospec.fetch.controllers import GRIP_COMMAND
from recospec.train.residual import DEFAULT_SCALE, GRIPPER_SCALE, ResidualScales, compose_action

LOW, HIGH = -np.ones(4), np.ones(4)
finite = st.floats(-5, 5, allow_nan=False)
vec4 = st.lists(finite, min_size=4, max_size=4).map(np.array)
scale = st.floats(0, 3, allow_nan=False)


@given(vec4, vec4, st.sampled_from([0, 1]), st.lists(scale, min_size=4, max_size=4))
def test_composition_is_eq1(a_b, a_r, beta, scales):
    out = compose_action(a_b, a_r, beta, scales, LOW, HIGH)
    expected = np.clip(a_b + beta * np.asarray(scales) * np.clip(a_r, -1, 1), LOW, HIGH)
    np.testing.assert_array_equal(out, expected)
    assert np.all(out >= LOW) and np.all(out <= HIGH)


@given(vec4, vec4)
def test_residual_is_clipped_before_scaling(a_b, a_r):
    """A residual of 5 moves the action no further than a residual of 1."""
    scales = ResidualScales.fetch().array()
    big = compose_action(np.zeros(4), a_r * 10, 1, scales, -10 * HIGH, 10 * HIGH)
    assert np.all(np.abs(big) <= scales + 1e-12)


@given(vec4, vec4)
def test_beta_zero_is_the_base_projected(a_b, a_r):
    scales = ResidualScales.fetch().array()
    np.testing.assert_array_equal(compose_action(a_b, a_r, 0, scales, LOW, HIGH),
                                  np.clip(a_b, LOW, HIGH))
    np.testing.assert_array_equal(compose_action(a_b, None, 1, scales, LOW, HIGH),
                                  np.clip(a_b, LOW, HIGH))


@given(st.floats(-GRIP_COMMAND, GRIP_COMMAND), st.sampled_from([-1.0, 1.0]))
def test_saturated_gripper_residual_overrides_the_scripted_base(base_grip, sign):
    """Fetch's gripper is on/off: a saturated residual decides against the base's +-0.2."""
    a_b = np.array([0.0, 0.0, 0.0, base_grip])
    out = compose_action(a_b, np.array([0, 0, 0, sign]), 1, ResidualScales.fetch().array(),
                         LOW, HIGH)
    assert np.sign(out[3]) == sign
    assert abs(out[3]) >= GRIPPER_SCALE - GRIP_COMMAND


@given(st.floats(-1, 1), st.sampled_from([-1.0, 1.0]))
def test_gripper_scale_two_overrides_a_saturated_base(base_grip, sign):
    """The scale a base commanding +-1 needs (``--gripper-scale 2``)."""
    a_b = np.array([0.0, 0.0, 0.0, base_grip])
    scales = ResidualScales.fetch(gripper=2.0).array()
    out = compose_action(a_b, np.array([0, 0, 0, sign]), 1, scales, LOW, HIGH)
    assert np.sign(out[3]) == sign or (out[3] == 0 and base_grip == -sign)
    if abs(base_grip) < 1:
        assert np.sign(out[3]) == sign


def test_small_gripper_residual_leaves_the_base_command():
    a_b = np.array([0.0, 0.0, 0.0, -GRIP_COMMAND])
    out = compose_action(a_b, np.array([0, 0, 0, 0.35]), 1, ResidualScales.fetch().array(),
                         LOW, HIGH)
    assert out[3] < 0


def test_default_scales():
    assert ResidualScales.fetch().values == (DEFAULT_SCALE,) * 3 + (GRIPPER_SCALE,)
    assert ResidualScales.uniform(7).values == (DEFAULT_SCALE,) * 7


@pytest.mark.parametrize("bad", [(), (-0.1,), (float("nan"),)])
def test_bad_scales_are_usage_errors(bad):
    with pytest.raises(UsageError):
        ResidualScales(bad)


def test_shape_mismatch_is_a_usage_error():
    with pytest.raises(UsageError, match="shape"):
        compose_action(np.zeros(4), np.zeros(3), 1, np.ones(4), LOW, HIGH)
