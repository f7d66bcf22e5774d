"""The frame history and the PNG / data-URL encoding of frames."""

from __future__ import annotations

import base64

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from recospec.errors import UsageError
from recospec.vlm.frames import (
    DEFAULT_FRAMES,
    DEFAULT_INTERVAL,
    FrameHistory,
    decode_png,
    encode_png,
    frame_offsets,
    load_frames,
    png_data_url,
)


class CountingEnv:
    """Renders a 2x2 frame filled with the number of renders so far."""

    def __init__(self):
        self.renders = 0

    def render(self):
        self.renders += 1
        return np.full((2, 2, 3), self.renders, dtype=np.uint8)


def test_defaults_are_the_papers_five_frames_15_s_apart_at_25_steps_per_second():
    assert DEFAULT_FRAMES == 5
    assert DEFAULT_INTERVAL == 375


def test_history_renders_only_when_a_frame_is_due_and_keeps_the_last():
    env = CountingEnv()
    history = FrameHistory(size=3, interval=4)
    history.reset(env)
    kept = [history.step(env) for _ in range(20)]
    assert env.renders == 1 + 5  # the reset frame, then steps 4, 8, 12, 16, 20
    assert kept == [i % 4 == 3 for i in range(20)]
    assert [int(f[0, 0, 0]) for f in history.frames] == [4, 5, 6]  # oldest first
    assert history.steps == 20
    history.reset(env)
    assert len(history.frames) == 1 and history.steps == 0


def test_history_push_and_render_callable():
    history = FrameHistory(size=2, interval=1)
    history.reset()
    assert history.frames == ()
    history.push("a")
    history.step(render=lambda: "b")
    history.step(render=lambda: "c")
    assert history.frames == ("b", "c")


@pytest.mark.parametrize(("size", "interval"), [(0, 1), (1, 0), (2.5, 3), (True, 3), (3, -1)])
def test_history_settings_are_checked(size, interval):
    with pytest.raises(UsageError):
        FrameHistory(size=size, interval=interval)


def test_an_env_without_rgb_frames_is_a_usage_error():
    class NoFrames:
        def render(self):
            return None

    with pytest.raises(UsageError, match="rgb_array"):
        FrameHistory().reset(NoFrames())
    with pytest.raises(UsageError, match="render"):
        FrameHistory().reset(object())


@given(arrays(np.uint8, st.tuples(st.integers(1, 8), st.integers(1, 8), st.just(3))))
def test_png_round_trip_is_lossless(frame):
    assert np.array_equal(decode_png(encode_png(frame)), frame)
    url = png_data_url(frame)
    assert url.startswith("data:image/png;base64,")
    assert np.array_equal(decode_png(base64.b64decode(url.split(",", 1)[1])), frame)


def test_rgba_frames_decode_to_rgb_and_png_bytes_pass_through():
    rgba = np.zeros((3, 4, 4), dtype=np.uint8)
    data = encode_png(rgba)
    assert decode_png(data).shape == (3, 4, 3)
    assert encode_png(data) == data


@pytest.mark.parametrize("bad", [np.zeros((4, 4), np.uint8), np.zeros((4, 4, 3), np.float32),
                                 np.zeros((0, 4, 3), np.uint8), b"GIF89a..."])
def test_bad_frames_are_usage_errors(bad):
    with pytest.raises(UsageError, match="expected"):
        encode_png(bad)


def test_decode_refuses_what_is_not_png():
    with pytest.raises(UsageError, match="PNG"):
        decode_png(b"not an image")


def test_load_frames_takes_the_last_in_name_order(tmp_path):
    for i in range(7):
        (tmp_path / f"frame_{i:02d}.png").write_bytes(
            encode_png(np.full((2, 2, 3), i, dtype=np.uint8)))
    (tmp_path / "notes.txt").write_text("ignored")
    frames = load_frames(tmp_path)
    assert [int(f[0, 0, 0]) for f in frames] == [2, 3, 4, 5, 6]
    assert len(load_frames(tmp_path, last=2)) == 2


def test_load_frames_errors(tmp_path):
    with pytest.raises(UsageError, match="no folder"):
        load_frames(tmp_path / "missing")
    with pytest.raises(UsageError, match="found none"):
        load_frames(tmp_path)
    (tmp_path / "a.png").write_bytes(b"\x89PNG\r\n\x1a\nbroken")
    with pytest.raises(UsageError, match="a.png"):
        load_frames(tmp_path)


def test_frame_offsets():
    assert frame_offsets(3, 15.0) == ["t-30s", "t-15s", "t (now)"]
    assert frame_offsets(2, None) == ["t-1", "t (now)"]
    assert frame_offsets(0, 15.0) == []


def test_missing_pillow_is_a_clear_error(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "PIL", None)  # makes "from PIL import Image" fail
    with pytest.raises(UsageError, match="Pillow"):
        encode_png(np.zeros((2, 2, 3), np.uint8))


def _png_header_only(width: int, height: int) -> bytes:
    """A PNG whose header declares ``width`` x ``height`` (no pixels follow)."""
    import struct
    import zlib

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IEND", b"")


@pytest.mark.parametrize("side", [5000, 30000])  # over our cap; over Pillow's own bomb limit
def test_a_frame_declaring_huge_dimensions_is_refused_before_decoding(side):
    with pytest.raises(UsageError, match="pixels"):
        decode_png(_png_header_only(side, side))
