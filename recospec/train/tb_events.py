"""Scalars from TensorBoard event files, read as bytes through recospec.safeio.

tensorboard's ``EventAccumulator`` opens the path it is given itself: a FIFO in a library's
``tb/`` folder hung ``library curves`` forever, and nothing bounded the size. Here each file is
read like every other file recospec reads (a regular file, at most :data:`MAX_EVENT_FILE_BYTES`,
the library's ownership rules), then split into its TFRecords and parsed with tensorboard's own
``Event`` protobuf: no code runs and nothing is unpickled.

A TFRecord is ``uint64 length | uint32 masked CRC-32C of the length | data | uint32 masked
CRC-32C of the data``. The length's CRC is checked (so a corrupt length cannot send the reader
into the weeds); the data's is not (pure-Python CRC-32C costs about 0.5 s per MB here), and a
corrupt payload fails protobuf decoding instead. A record cut short at the end of a file (a run
stopped mid-write) ends the file, as TensorBoard itself treats it.
"""

from __future__ import annotations

import math
import struct
from pathlib import Path

from recospec import safeio
from recospec.errors import RecoError

MAX_EVENT_FILE_BYTES = 256 * 1024 * 1024  # about 1,000 times a 122,880-step entry's log
_HEADER = struct.Struct("<QI")


class EventFileError(RecoError):
    """An event file that is not TensorBoard's format."""


def _masked_crc32c(data: bytes) -> int:
    from tensorboard.compat.tensorflow_stub.pywrap_tensorflow import masked_crc32c

    return masked_crc32c(data)


def records(data: bytes, where: str) -> list[bytes]:
    """The payloads of the TFRecords in ``data``; a truncated last record is dropped."""
    out, i = [], 0
    while len(data) - i >= _HEADER.size:
        length, length_crc = _HEADER.unpack_from(data, i)
        if _masked_crc32c(data[i:i + 8]) != length_crc:
            raise EventFileError(f"expected TensorBoard event records in {where}, found a "
                                 f"corrupt record header at byte {i}")
        start = i + _HEADER.size
        if start + length + 4 > len(data):
            break  # cut short: the writer stopped mid-record
        out.append(data[start:start + length])
        i = start + length + 4
    return out


def scalars(data: bytes, tags: set[str], where: str, *,
            prefix: str | None = None) -> dict[str, list[tuple[int, float]]]:
    """Every finite (step, value) of ``tags`` in one event file's bytes, in file order; with
    ``prefix``, also of every tag that starts with it (found as the file is read)."""
    from google.protobuf.message import DecodeError
    from tensorboard.compat.proto import event_pb2
    from tensorboard.util import tensor_util

    out: dict[str, list[tuple[int, float]]] = {t: [] for t in tags}
    for n, payload in enumerate(records(data, where)):
        try:
            event = event_pb2.Event.FromString(payload)
        except DecodeError as exc:
            raise EventFileError(f"expected TensorBoard events in {where}, found record {n} "
                                 f"undecodable ({exc})") from None
        for value in event.summary.value:
            if value.tag not in out:
                if prefix is None or not value.tag.startswith(prefix):
                    continue
                out[value.tag] = []
            kind = value.WhichOneof("value")
            if kind == "simple_value":
                number = float(value.simple_value)
            elif kind == "tensor":
                try:
                    array = tensor_util.make_ndarray(value.tensor)
                except (TypeError, ValueError) as exc:
                    raise EventFileError(f"expected a scalar tensor for {value.tag!r} in "
                                         f"{where}, found {exc}") from None
                if array.size != 1 or array.dtype.kind not in "fiu":
                    continue
                number = float(array.reshape(-1)[0])
            else:
                continue
            if math.isfinite(number):
                out[value.tag].append((int(event.step), number))
    return out


def read_scalars(path: Path, tags: set[str], *, private: bool,
                 prefix: str | None = None) -> dict[str, list[tuple[int, float]]]:
    """:func:`scalars` of the event file at ``path``, read safely."""
    data = safeio.read_bytes(path, limit=MAX_EVENT_FILE_BYTES, what="TensorBoard event file",
                             private=private)
    return scalars(data, tags, str(path), prefix=prefix)
