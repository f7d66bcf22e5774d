"""The msgpack-numpy wire format: openpi_client's bytes, and nothing unsafe read back."""

from __future__ import annotations

import msgpack
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from recospec.vla.errors import VLAProtocolError
from recospec.vla.packing import MAX_ITEMS, pack, unpack

DTYPES = st.sampled_from(["<f4", "<f8", ">f4", "<f2", "<i8", "<i4", "|i1", "|u1", "<u2", "|b1"])
ARRAYS = DTYPES.flatmap(lambda d: hnp.arrays(np.dtype(d), hnp.array_shapes(min_dims=0, max_dims=4,
                                                                          min_side=0, max_side=5)))


@given(ARRAYS)
def test_arrays_round_trip_exactly(array):
    out = unpack(pack({"a": array}))["a"]
    assert out.dtype == array.dtype and out.shape == array.shape
    assert out.tobytes() == array.tobytes()


def test_the_bytes_are_openpi_clients():
    """The layout openpi_client.msgpack_numpy writes, spelled out (its module, when installed,
    must produce the same bytes: see the next test)."""
    a = np.arange(6, dtype=np.float32).reshape(2, 3)
    expected = msgpack.packb({"actions": {b"__ndarray__": True, b"data": a.tobytes(),
                                          b"dtype": "<f4", b"shape": (2, 3)},
                              "t": {b"__npgeneric__": True, b"data": 1.5, b"dtype": "<f4"},
                              "f": 2.5})
    # np.float64 subclasses float: msgpack packs it as a plain float, as openpi's packer does
    assert pack({"actions": a, "t": np.float32(1.5), "f": np.float64(2.5)}) == expected


def test_the_same_bytes_as_openpi_clients_own_packer():
    openpi = pytest.importorskip("openpi_client.msgpack_numpy")
    obs = {"observation/image": np.zeros((4, 4, 3), np.uint8), "observation/state":
           np.linspace(0, 1, 8, dtype=np.float32), "prompt": "pick up the can", "n": np.int64(3)}
    assert pack(obs) == openpi.packb(obs)
    reply = openpi.packb({"actions": np.ones((10, 7), np.float32)})
    assert unpack(reply)["actions"].shape == (10, 7)


def _array(dtype="<f4", data=b"\0" * 4, shape=(1,)):
    return msgpack.packb({b"__ndarray__": True, b"data": data, b"dtype": dtype, b"shape": shape})


@pytest.mark.parametrize(("data", "match"), [
    (_array(dtype="|O", data=b"\0" * 8), "dtype among"),  # object arrays would unpickle
    (_array(dtype="|V4"), "dtype among"),
    (_array(dtype="<U1"), "dtype among"),
    (_array(dtype="<c8", data=b"\0" * 8), "dtype among"),
    (_array(dtype=[["a", "<f4"]]), "dtype among"),
    (_array(dtype="<M8", data=b"\0" * 8), "dtype among"),
    (_array(shape=(1 << 40, 1 << 40)), "bytes for an array"),  # declares exabytes, sends 4
    (_array(shape=(2,)), "bytes for an array"),
    (_array(shape=(-1,)), "shape"),
    (_array(shape=[1] * 9), "shape"),
    (_array(shape=(True,)), "shape"),
    (_array(data="text"), "as bytes"),
    (msgpack.packb({b"__npgeneric__": True, b"data": 300, b"dtype": "|u1"}), "fits"),
    (msgpack.packb({b"__npgeneric__": True, b"data": "1", b"dtype": "<f4"}), "number"),
    (msgpack.packb({1: 2}), "cannot read"),
    (msgpack.packb(msgpack.ExtType(7, b"x")), "ext type"),
    (b"\x91" * 100_000 + b"\xc0", "cannot read"),  # nested deeper than msgpack's stack
    (b"\xdd\xff\xff\xff\xff", "cannot read"),  # an array declaring 4 billion items
    (msgpack.packb([0] * (MAX_ITEMS + 1)), "cannot read"),
    (pack({"a": 1}) + b"\0", "cannot read"),  # trailing bytes
    (pack({"a": [1, 2, 3]})[:-1], "cannot read"),  # truncated
    (b"\xa2\xff\xfe", "cannot read"),  # invalid UTF-8 in a str
])
def test_what_is_refused(data, match):
    with pytest.raises(VLAProtocolError, match=match):
        unpack(data)


def test_text_is_not_a_binary_message():
    with pytest.raises(VLAProtocolError, match="binary"):
        unpack("not bytes")


@settings(max_examples=300)
@given(st.binary(max_size=200))
def test_any_bytes_give_a_value_or_our_error(data):
    try:
        unpack(data)
    except VLAProtocolError:
        pass


def test_we_never_pack_object_arrays():
    with pytest.raises(TypeError):
        pack({"x": np.array([object()])})
