"""The frame history a VLM sees, and how frames travel: PNG, base64, data URLs.

The paper's deployment keeps a sparse history of five RGB observations,
``H_t = {I_(t-4D), I_(t-3D), I_(t-2D), I_(t-D), I_t}`` with ``D = 15 s``. In simulation the
interval is counted in env steps: the Fetch envs run 25 steps per second (0.04 s a step), so
the paper's 15 s is :data:`DEFAULT_INTERVAL` = 375 steps. :class:`FrameHistory` renders only on
the steps it keeps, since a render costs hundreds of env steps.

Frames go to the server as PNG (lossless, so the model sees what the renderer drew) in
base64 ``data:`` URLs inside OpenAI chat-completions ``image_url`` content parts, which vLLM,
SGLang, Ollama and llama.cpp's server all accept. Pillow (installed with matplotlib) does the
PNG work; it is imported only when a frame is encoded or decoded.
"""

from __future__ import annotations

import base64
import io
from collections import deque
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from recospec import safeio
from recospec.errors import UsageError

DEFAULT_FRAMES = 5  # the paper's history length
STEPS_PER_SECOND = 25  # the Fetch envs: 20 substeps of 2 ms per env step
DEFAULT_INTERVAL_S = 15.0  # the paper's interval
DEFAULT_INTERVAL = int(DEFAULT_INTERVAL_S * STEPS_PER_SECOND)  # 375 env steps
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


class FrameHistory:
    """The last ``size`` frames, one every ``interval`` env steps, oldest first.

    Call :meth:`reset` after ``env.reset`` (it keeps the first frame) and :meth:`step` after
    every ``env.step``; the env is rendered only when a frame is due. ``render`` may be any
    callable returning an (H, W, 3) uint8 array; by default it is ``env.render``.

    >>> history = FrameHistory(size=5, interval=375)
    >>> history.reset(env)                  # doctest: +SKIP
    >>> for _ in range(1500): env.step(a); history.step(env)   # doctest: +SKIP
    >>> len(history.frames)                 # doctest: +SKIP
    5
    """

    def __init__(self, size: int = DEFAULT_FRAMES, interval: int = DEFAULT_INTERVAL):
        if isinstance(size, bool) or not isinstance(size, int) or size < 1:
            raise UsageError(f"expected a frame history size >= 1, found {size!r}")
        if isinstance(interval, bool) or not isinstance(interval, int) or interval < 1:
            raise UsageError(f"expected a frame interval of >= 1 env steps, found {interval!r}")
        self.size = size
        self.interval = interval
        self._frames: deque = deque(maxlen=size)
        self._steps = 0

    @property
    def frames(self) -> tuple[Any, ...]:
        """The kept frames, oldest first (fewer than ``size`` early in an episode)."""
        return tuple(self._frames)

    @property
    def steps(self) -> int:
        """Env steps since the last :meth:`reset`."""
        return self._steps

    def reset(self, env: Any = None, render: Callable[[], Any] | None = None) -> None:
        """Forget every frame and keep the current one (if an env or a render is given)."""
        self._frames.clear()
        self._steps = 0
        if env is not None or render is not None:
            self._keep(env, render)

    def step(self, env: Any = None, render: Callable[[], Any] | None = None) -> bool:
        """Count one env step; render and keep a frame when one is due. True if kept."""
        self._steps += 1
        if self._steps % self.interval:
            return False
        self._keep(env, render)
        return True

    def push(self, frame: Any) -> None:
        """Keep a frame obtained elsewhere (the caller decides the timing)."""
        self._frames.append(frame)

    def _keep(self, env: Any, render: Callable[[], Any] | None) -> None:
        fn = render if render is not None else getattr(env, "render", None)
        if fn is None:
            raise UsageError("expected an env with render() or a render callable, found neither")
        frame = fn()
        if frame is None:
            raise UsageError(
                "expected env.render() to return an RGB frame, found None "
                "(make the env with render_mode=\"rgb_array\")"
            )
        self._frames.append(frame)


# ---- encoding ---------------------------------------------------------------------------------


def _pillow():
    """PIL's Image module, or a clear error of ours when Pillow is not installed."""
    try:
        from PIL import Image
    except ImportError:
        raise UsageError("expected Pillow for PNG frames, found it not installed: pip install "
                         "pillow (matplotlib, in recospec[train], brings it)") from None
    return Image


def encode_png(frame: Any) -> bytes:
    """An (H, W, 3) or (H, W, 4) uint8 array (or PNG bytes, passed through) as PNG bytes."""
    if isinstance(frame, (bytes, bytearray, memoryview)):
        data = bytes(frame)
        if not data.startswith(PNG_SIGNATURE):
            raise UsageError("expected PNG bytes or an RGB array, found bytes that are not PNG")
        return data
    import numpy as np

    Image = _pillow()
    array = np.asarray(frame)
    if array.dtype != np.uint8:
        raise UsageError(f"expected a uint8 RGB frame, found dtype {array.dtype}")
    if array.ndim != 3 or array.shape[2] not in (3, 4) or 0 in array.shape:
        raise UsageError(f"expected a frame of shape (H, W, 3), found shape {array.shape}")
    out = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(array)).save(out, format="PNG")
    return out.getvalue()


def png_data_url(frame: Any) -> str:
    """``data:image/png;base64,...`` for a frame."""
    return "data:image/png;base64," + base64.b64encode(encode_png(frame)).decode("ascii")


def image_part(frame: Any) -> dict:
    """One OpenAI chat-completions ``image_url`` content part holding the frame."""
    return {"type": "image_url", "image_url": {"url": png_data_url(frame)}}


def decode_png(data: bytes) -> Any:
    """PNG bytes to an (H, W, 3) uint8 array (alpha dropped, palettes expanded)."""
    import numpy as np

    Image = _pillow()
    try:
        with Image.open(io.BytesIO(data)) as image:
            if image.format != "PNG":
                raise UsageError(f"expected a PNG image, found {image.format}")
            width, height = image.size  # from the header: nothing is decoded yet
            if width * height > MAX_FRAME_PIXELS:
                raise UsageError(f"expected a frame of at most {MAX_FRAME_PIXELS} pixels, found "
                                 f"{width} x {height}")
            return np.asarray(image.convert("RGB"))
    except (OSError, ValueError, Image.DecompressionBombError) as exc:
        # UnidentifiedImageError is an OSError; a bomb past Pillow's own limit is its own class
        raise UsageError(f"expected a PNG image, found data Pillow cannot read ({exc})") from None


MAX_FRAME_BYTES = 64 * 1024 * 1024
MAX_FRAME_PIXELS = 4096 * 4096  # a camera frame; a 30000 x 30000 header would be 2.7 GB of RGB


def load_frames(folder: str | Path, last: int = DEFAULT_FRAMES) -> list[Any]:
    """The last ``last`` PNG files of a folder, in file-name order (name them so it is time)."""
    path = Path(folder)
    if not path.is_dir():
        raise UsageError(f"expected a folder of PNG frames, found no folder {str(path)!r}")
    files = sorted(p for p in path.iterdir() if p.suffix.lower() == ".png")
    if not files:
        raise UsageError(f"expected PNG frames (*.png) in {str(path)!r}, found none")
    frames = []
    for file in files[-last:]:
        try:
            frames.append(decode_png(safeio.read_bytes(file, limit=MAX_FRAME_BYTES, what="frame")))
        except UsageError as exc:
            raise UsageError(f"{file}: {exc}") from None
        except safeio.FileReadError as exc:
            raise UsageError(str(exc)) from None
    return frames


def frame_offsets(count: int, interval_s: float | None) -> Sequence[str]:
    """Labels for ``count`` frames, oldest first: ``t-60s`` .. ``t`` (or ``t-4`` .. ``t``)."""
    labels = []
    for back in range(count - 1, -1, -1):
        if back == 0:
            labels.append("t (now)")
        elif interval_s is None:
            labels.append(f"t-{back}")
        else:
            labels.append(f"t-{back * interval_s:g}s")
    return labels
