"""msgpack with numpy arrays, in openpi_client's wire format, read without trusting the sender.

openpi's clients and servers (``openpi_client.msgpack_numpy``) pack a numpy array as the msgpack
map ``{b"__ndarray__": True, b"data": <raw bytes>, b"dtype": dtype.str, b"shape": shape}`` and a
numpy scalar as ``{b"__npgeneric__": True, b"data": item, b"dtype": dtype.str}``; every other
value is plain msgpack (str keys, bin for bytes). :func:`pack` writes exactly those bytes
(tests/vla/test_packing.py compares them with openpi_client's own packer where it is installed)
and :func:`unpack` reads them.

Why not depend on ``openpi-client``: it pins ``numpy<2`` and pulls ``dm-tree`` (a compiled
package) for a 60-line module; the format is small and stable, so recospec writes its own.

What :func:`unpack` refuses, each as :class:`~recospec.vla.errors.VLAProtocolError` (never a
traceback, never a large allocation): anything that is not valid msgpack or has trailing bytes;
ext types; maps with keys other than strings; more than ``MAX_ITEMS`` items in one container
or nesting deeper than msgpack's own stack; arrays whose dtype is not bool, int, uint or float
(no object, void, string or structured dtypes: nothing is ever unpickled), with more than
``MAX_NDIM`` dimensions, or whose declared shape does not match the bytes sent. The caller caps
the message size before it gets here (the WebSocket ``max_size``), so an array can never
declare more memory than was actually received.
"""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np

from recospec.vla.errors import VLAProtocolError, excerpt

#: bool, signed and unsigned ints of 1-8 bytes, floats of 2-8 bytes; any byte order
_DTYPE = re.compile(r"[<>|=]?(b1|[iu][1248]|f[248])")
MAX_NDIM = 8
MAX_ITEMS = 1 << 16  # per list or map; a reply is a handful of keys and arrays


def _msgpack():
    try:
        import msgpack
    except ModuleNotFoundError:
        from recospec.vla.errors import VLAConfigError

        raise VLAConfigError("the openpi client needs the vla extra (websockets, msgpack): "
                             "pip install 'recospec[vla]'") from None
    return msgpack


def _default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind not in "biuf":
            raise TypeError(f"expected a bool, int or float array to send, found {obj.dtype}")
        return {b"__ndarray__": True, b"data": obj.tobytes(), b"dtype": obj.dtype.str,
                b"shape": obj.shape}
    if isinstance(obj, np.generic):
        if obj.dtype.kind not in "biuf":
            raise TypeError(f"expected a bool, int or float scalar to send, found {obj.dtype}")
        return {b"__npgeneric__": True, b"data": obj.item(), b"dtype": obj.dtype.str}
    raise TypeError(f"cannot pack {type(obj).__name__}")


def pack(obj: Any) -> bytes:
    """``obj`` (dicts, lists, str, numbers, bytes, numpy arrays and scalars) as openpi bytes."""
    return _msgpack().packb(obj, default=_default, use_bin_type=True)


def _dtype(value: Any) -> np.dtype:
    if not isinstance(value, str) or not _DTYPE.fullmatch(value):
        raise VLAProtocolError(f"expected an array dtype among bool, int, uint and float, "
                               f"found {excerpt(repr(value), 40)}")
    return np.dtype(value)


def _array(obj: dict) -> np.ndarray:
    dtype = _dtype(obj.get(b"dtype"))
    data, shape = obj.get(b"data"), obj.get(b"shape")
    if not isinstance(data, bytes):
        raise VLAProtocolError(f"expected the array's data as bytes, found {type(data).__name__}")
    if (not isinstance(shape, (list, tuple)) or len(shape) > MAX_NDIM
            or not all(type(n) is int and n >= 0 for n in shape)):
        raise VLAProtocolError(f"expected an array shape of at most {MAX_NDIM} sizes >= 0, "
                               f"found {excerpt(repr(shape), 80)}")
    if math.prod(shape) * dtype.itemsize != len(data):
        raise VLAProtocolError(f"expected {math.prod(shape) * dtype.itemsize} bytes for an array "
                               f"of shape {tuple(shape)} and dtype {dtype.str}, found {len(data)}")
    return np.frombuffer(data, dtype=dtype).reshape(shape)


def _scalar(obj: dict) -> np.generic:
    dtype = _dtype(obj.get(b"dtype"))
    data = obj.get(b"data")
    if not isinstance(data, (bool, int, float)):
        raise VLAProtocolError(f"expected a number for a numpy scalar, found {type(data).__name__}")
    try:
        return dtype.type(data)
    except (OverflowError, ValueError, TypeError):
        raise VLAProtocolError(f"expected a value that fits {dtype.str}, found "
                               f"{excerpt(repr(data), 40)}") from None


def _hook(obj: dict) -> Any:
    if b"__ndarray__" in obj:
        return _array(obj)
    if b"__npgeneric__" in obj:
        return _scalar(obj)
    return obj


def _ext(code: int, _data: bytes):
    raise VLAProtocolError(f"expected no msgpack ext types, found ext type {code}")


def unpack(data: Any, what: str = "message") -> Any:
    """The value packed in ``data`` (see the module docstring for what is refused)."""
    msgpack = _msgpack()
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise VLAProtocolError(f"expected a binary {what}, found {type(data).__name__}")
    try:
        return msgpack.unpackb(bytes(data), object_hook=_hook, ext_hook=_ext, raw=False,
                               strict_map_key=True, max_array_len=MAX_ITEMS,
                               max_map_len=MAX_ITEMS, timestamp=0)
    except VLAProtocolError:
        raise
    except (ValueError, TypeError, RecursionError, MemoryError) as exc:
        # msgpack's own errors (FormatError, StackError, ExtraData, ...) are ValueErrors
        raise VLAProtocolError(f"expected a msgpack {what}, found bytes it cannot read "
                               f"({type(exc).__name__}: {excerpt(exc, 120)})") from None
