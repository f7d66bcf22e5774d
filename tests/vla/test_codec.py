"""The action codec: declared per server, total on finite chunks, refusing joint spaces."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from recospec.vla.codec import REFUSED, ActionCodec
from recospec.vla.errors import VLAConfigError, VLAProtocolError

LIBERO = ActionCodec(dims=7, position=(0, 1, 2), position_scale=(20.0, 20.0, 20.0), gripper=6,
                     gripper_scale=-0.2)
CODECS = st.sampled_from([ActionCodec(), LIBERO,
                          ActionCodec(dims=8, position=(5, 0, 2), position_scale=(-3.0, 1e4, 0.5),
                                      gripper=7, gripper_scale=0.4, gripper_offset=0.5)])
FINITE = st.floats(allow_nan=False, allow_infinity=False, width=64)


def chunks(codec):
    return hnp.arrays(np.float64, st.tuples(st.integers(1, 12), st.just(codec.dims)),
                      elements=FINITE)


@given(CODECS.flatmap(lambda c: st.tuples(st.just(c), chunks(c))))
def test_every_finite_chunk_decodes_to_fetch_actions_in_range(case):
    codec, chunk = case
    out = codec.decode(chunk)
    assert out.shape == (len(chunk), 4)
    assert np.isfinite(out).all() and (np.abs(out) <= 1).all()


@given(CODECS.flatmap(lambda c: st.tuples(st.just(c), chunks(c))))
def test_each_step_decodes_alone(case):
    codec, chunk = case
    out = codec.decode(chunk)
    for i in range(len(chunk)):
        assert np.array_equal(out[i], codec.decode(chunk[i:i + 1])[0])


@given(chunks(LIBERO), st.lists(FINITE, min_size=3, max_size=3))
def test_values_the_codec_does_not_read_change_nothing(chunk, rotation):
    other = chunk.copy()
    other[:, 3:6] = rotation  # LIBERO's rotation deltas: Fetch cannot turn its wrist
    assert np.array_equal(LIBERO.decode(chunk), LIBERO.decode(other))


@given(st.floats(-0.049, 0.049), st.floats(-1, 1))
def test_libero_units_and_gripper_convention(dx, grip):
    out = LIBERO.decode(np.array([[dx, 0, 0, 0, 0, 0, grip]]))[0]
    assert out[0] == pytest.approx(20 * dx)  # metres to Fetch's 0.05 m units
    assert out[3] == pytest.approx(-0.2 * grip)  # -1 open -> +0.2 open


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_actions_are_our_error_not_clipped(bad):
    chunk = np.zeros((3, 4))
    chunk[1, 2] = bad
    with pytest.raises(VLAProtocolError, match="finite"):
        ActionCodec().decode(chunk)


@pytest.mark.parametrize("chunk", [np.zeros((3, 7)), np.zeros((0, 4)), np.zeros((2, 4, 1)),
                                   np.zeros(4), np.array([["a"] * 4]), np.zeros((1, 4), complex)])
def test_wrong_shapes_and_types_are_our_error(chunk):
    with pytest.raises(VLAProtocolError):
        ActionCodec().decode(chunk)


@pytest.mark.parametrize("space", sorted(REFUSED))
def test_joint_space_policies_are_refused_by_name(space):
    with pytest.raises(VLAConfigError, match="refused") as caught:
        ActionCodec(space=space, dims=8, gripper=7)
    assert space in str(caught.value)


@pytest.mark.parametrize("kwargs", [
    {"space": "cartesian"}, {"dims": 0}, {"dims": 65}, {"dims": 3},
    {"position": (0, 1, 1)}, {"position": (0, 1)}, {"gripper": 2}, {"gripper": 9},
    {"position_scale": (1.0, float("nan"), 1.0)}, {"position_scale": (1.0, 1.0)},
    {"gripper_scale": float("inf")}, {"gripper_offset": 1e300}, {"gripper_scale": True},
])
def test_bad_codecs_are_config_errors(kwargs):
    with pytest.raises(VLAConfigError):
        ActionCodec(**kwargs)
