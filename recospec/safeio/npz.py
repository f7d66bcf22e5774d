"""``.npz`` archives read without trusting what they declare.

``numpy.load`` trusts each member's header: a 2 MB archive whose member declares 2 GiB of
zeros allocates 2 GiB. :func:`load_npz` reads every header first and refuses, before anything
is allocated, a member larger than ``member_limit`` or an archive whose members add up to more
than ``total_limit``; object, void and structured dtypes are refused (nothing is unpickled);
each member's data is then read with a bound of exactly its declared size.
"""

from __future__ import annotations

import io
import math
import os
import zipfile
import zlib
from typing import Any

from recospec.safeio import FileReadError, read_bytes

_KINDS = "biufcUS"  # booleans, integers, floats, complex, fixed-width strings
_MAX_HEADER = 10_000


def load_npz(path: str | os.PathLike, *, limit: int, member_limit: int, total_limit: int,
             what: str = "archive", private: bool = False) -> dict[str, Any]:
    """The arrays of an ``.npz`` file (``name -> ndarray``, ``.npy`` stripped), or our error."""
    data = read_bytes(path, limit=limit, what=what, private=private)
    return parse_npz(data, member_limit=member_limit, total_limit=total_limit,
                     where=f"{what} {path}")


def parse_npz(data: bytes, *, member_limit: int, total_limit: int, where: str) -> dict[str, Any]:
    import numpy as np

    try:
        archive = zipfile.ZipFile(io.BytesIO(data))
    except (zipfile.BadZipFile, ValueError, OSError) as exc:
        raise FileReadError(f"expected an .npz archive in {where}, found {exc}") from None
    out: dict[str, Any] = {}
    total = 0
    with archive:
        for info in archive.infolist():
            name = info.filename
            if info.is_dir():
                continue
            if info.file_size > member_limit + _MAX_HEADER:
                raise FileReadError(f"expected members of at most {member_limit} bytes in {where}, "
                                    f"found {name!r} declaring {info.file_size}")
            try:
                with archive.open(info) as member:
                    array, nbytes = _read_member(np, member, member_limit, total_limit - total)
            except FileReadError as exc:
                raise FileReadError(f"{where}: member {name!r}: {exc}") from None
            except (zipfile.BadZipFile, ValueError, OSError, EOFError, zlib.error,
                    RuntimeError, NotImplementedError) as exc:
                # RuntimeError: an encrypted member; NotImplementedError: an unknown
                # compression method; zlib.error: corrupt deflate data
                raise FileReadError(f"expected .npy members in {where}, found {name!r} "
                                    f"unreadable ({exc})") from None
            total += nbytes
            out[name.removesuffix(".npy")] = array
    return out


def _read_member(np, member, member_limit: int, left: int):
    fmt = np.lib.format
    version = fmt.read_magic(member)
    if version == (1, 0):
        shape, fortran, dtype = fmt.read_array_header_1_0(member, max_header_size=_MAX_HEADER)
    elif version in ((2, 0), (3, 0)):
        shape, fortran, dtype = fmt.read_array_header_2_0(member, max_header_size=_MAX_HEADER)
    else:
        raise FileReadError(f"expected .npy format 1, 2 or 3, found {version}")
    if dtype.hasobject or dtype.fields is not None or dtype.subdtype is not None \
            or dtype.kind not in _KINDS:
        raise FileReadError(f"expected numbers, booleans or strings, found dtype {dtype}")
    count = math.prod(int(d) for d in shape)  # Python ints: no overflow however large
    nbytes = count * dtype.itemsize
    if nbytes > member_limit or nbytes > left:
        raise FileReadError(f"expected at most {min(member_limit, left)} bytes of data, found "
                            f"shape {tuple(shape)} of {dtype} declaring {nbytes} bytes")
    raw = member.read(nbytes + 1)
    if len(raw) != nbytes:
        raise FileReadError(f"expected {nbytes} bytes of data as the header declares, found "
                            f"{len(raw)}")
    array = np.frombuffer(raw, dtype=dtype, count=count)
    return array.reshape(shape, order="F" if fortran else "C"), nbytes
