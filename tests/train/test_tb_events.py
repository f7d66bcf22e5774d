"""TensorBoard scalars read from bytes: the same values as tensorboard's own reader, and no
hang or traceback on a FIFO, a cut-off file or a corrupt one."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from recospec.safeio import FileReadError
from recospec.train import tb_events

TAGS = {"episode/success", "episode/qscore"}


def _write(folder: Path, points: list[tuple[int, float]], *, new_style: bool = False) -> Path:
    from torch.utils.tensorboard import SummaryWriter

    writer = SummaryWriter(str(folder))
    for step, value in points:
        writer.add_scalar("episode/success", value, step, new_style=new_style)
        writer.add_scalar("train/loss", -value, step)
    writer.close()
    (path,) = folder.glob("events.out.tfevents.*")
    return path


def _reference(path: Path) -> dict[str, list[tuple[int, float]]]:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(path), size_guidance={"scalars": 0, "tensors": 0})
    acc.Reload()
    out = {}
    for tag in TAGS:
        if tag in acc.Tags()["scalars"]:
            out[tag] = [(e.step, e.value) for e in acc.Scalars(tag)]
        elif tag in acc.Tags()["tensors"]:
            out[tag] = [(e.step, float(e.tensor_proto.float_val[0])) for e in acc.Tensors(tag)]
        else:
            out[tag] = []
    return out


@settings(max_examples=15, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 10 ** 6), st.floats(-1e6, 1e6, width=32)), max_size=40),
       st.booleans())
def test_the_same_values_as_tensorboards_own_reader(tmp_path_factory, points, new_style):
    path = _write(tmp_path_factory.mktemp("tb"), points, new_style=new_style)
    assert tb_events.read_scalars(path, TAGS, private=True) == _reference(path)


def test_a_fifo_is_refused_without_waiting(tmp_path):
    fifo = tmp_path / "events.out.tfevents.1.fifo"
    os.mkfifo(fifo)
    with pytest.raises(FileReadError, match="regular file"):
        tb_events.read_scalars(fifo, TAGS, private=True)


def test_a_file_cut_off_mid_record_keeps_the_whole_records(tmp_path):
    path = _write(tmp_path, [(1, 0.5), (2, 0.25)])
    whole = tb_events.read_scalars(path, TAGS, private=True)["episode/success"]
    path.write_bytes(path.read_bytes()[:-7])
    cut = tb_events.read_scalars(path, TAGS, private=True)["episode/success"]
    assert cut == whole[:len(cut)] and len(cut) >= len(whole) - 1


def test_a_corrupt_length_or_payload_is_our_error(tmp_path):
    path = _write(tmp_path, [(1, 0.5)])
    data = bytearray(path.read_bytes())
    data[3] ^= 0xFF  # the first record's length, which its CRC no longer matches
    with pytest.raises(tb_events.EventFileError, match="corrupt record header at byte 0"):
        tb_events.scalars(bytes(data), TAGS, "x")
    good = path.read_bytes()
    length = int.from_bytes(good[:8], "little")
    garbage = good[:12] + b"\xff" * length + good[12 + length:]
    with pytest.raises(tb_events.EventFileError, match="record 0 undecodable"):
        tb_events.scalars(garbage, TAGS, "x")


def test_a_prefix_collects_every_tag_it_starts_without_naming_them(tmp_path):
    path = _write(tmp_path, [(1, 0.5), (2, 0.25)], new_style=False)
    named = tb_events.read_scalars(path, TAGS, private=True)
    found = tb_events.read_scalars(path, set(), private=True, prefix="episode/")
    assert found == {t: v for t, v in named.items() if t.startswith("episode/") and v}
    assert tb_events.read_scalars(path, set(), private=True, prefix="nothing/") == {}
