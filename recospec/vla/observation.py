"""What a request carries from the Fetch scene: camera images, the state, the prompt.

Images are rendered offscreen from the env's own MuJoCo model and data at ``render_size``, then
resized on the client to ``image_size`` without distortion, zero-padded and centred, as
openpi's clients do before they send (``openpi_client.image_tools.resize_with_pad``, bilinear;
re-implemented here with Pillow: the server's input pipeline expects that preprocessing).
The renderer is gymnasium's ``OffScreenViewer`` on its own GL context (``MUJOCO_GL``, OSMesa by
default, recospec/fetch/rendering.py), so a training env made without ``render_mode`` can
still send frames; measured here, one 320x240 frame of the free camera costs about 30 ms on
the CPU (OSMesa), which is why images are rendered once per query, not per step.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from recospec.vla.config import SCENE, ObservationConfig
from recospec.vla.errors import VLAConfigError

EMBED_SIDE = 8  # the fallback latent's frame embedding: the first image averaged to 8x8 RGB
FRAME_FEATURES = EMBED_SIDE * EMBED_SIDE * 3


def resize_with_pad(image: np.ndarray, height: int, width: int) -> np.ndarray:
    """``image`` (HxWx3 uint8) scaled to fit ``height`` x ``width``, aspect kept, zero-padded."""
    from PIL import Image

    h, w = image.shape[:2]
    if (h, w) == (height, width):
        return image
    ratio = max(w / width, h / height)
    rh, rw = max(1, int(h / ratio)), max(1, int(w / ratio))
    resized = Image.fromarray(np.ascontiguousarray(image)).resize((rw, rh), Image.BILINEAR)
    out = np.zeros((height, width, image.shape[2]), dtype=np.uint8)
    top, left = max(0, (height - rh) // 2), max(0, (width - rw) // 2)
    out[top:top + rh, left:left + rw] = np.asarray(resized)[: height - top, : width - left]
    return out


def frame_embedding(image: np.ndarray | None) -> np.ndarray:
    """The fallback latent's picture of the scene: ``image`` box-averaged to 8x8 RGB in [0, 1]."""
    if image is None:
        return np.zeros(FRAME_FEATURES, dtype=np.float32)
    from PIL import Image

    small = Image.fromarray(np.ascontiguousarray(image)).resize((EMBED_SIDE, EMBED_SIDE),
                                                                Image.BOX)
    return (np.asarray(small, dtype=np.float32) / 255.0).ravel()


class Cameras:
    """Renders the configured cameras of one Fetch env (``render()`` -> key -> image)."""

    def __init__(self, env: Any, config: ObservationConfig):
        import mujoco

        from recospec.fetch.rendering import ensure_offscreen_gl

        self.env, self.config = env, config
        model = env.model
        height, width = config.render_size
        limit = (int(model.vis.global_.offheight), int(model.vis.global_.offwidth))
        if height > limit[0] or width > limit[1]:
            raise VLAConfigError(f"expected [observation] render_size within the model's "
                                 f"offscreen buffer {list(limit)}, found {list(config.render_size)}")
        names = [model.camera(i).name for i in range(model.ncam)]
        self.ids = {}
        for key, camera in config.images:
            if camera == SCENE:
                self.ids[key] = -1
            elif camera in names:
                self.ids[key] = names.index(camera)
            else:
                raise VLAConfigError(f"expected [observation] images cameras among "
                                     f"{[SCENE, *names]}, found {camera!r}")
        ensure_offscreen_gl()
        from gymnasium.envs.mujoco.mujoco_rendering import OffScreenViewer

        self.viewer = OffScreenViewer(model, env.data, width, height)
        cam = self.viewer.cam
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        for name, value in getattr(getattr(env, "task", None), "camera", {}).items():
            if isinstance(value, np.ndarray):
                getattr(cam, name)[:] = value
            else:
                setattr(cam, name, value)

    def render(self) -> dict[str, np.ndarray]:
        self.viewer.make_context_current()
        out = {}
        for key, cid in self.ids.items():
            frame = self.viewer.render(render_mode="rgb_array", camera_id=cid)
            out[key] = resize_with_pad(frame, *self.config.image_size)
        # the env's own renderer (render_mode="rgb_array") makes its context current only when
        # it has several viewers: give it back its context
        own = getattr(getattr(self.env, "mujoco_renderer", None), "viewer", None)
        if own is not None and own is not self.viewer:
            own.make_context_current()
        return out

    def close(self) -> None:
        viewer, self.viewer = getattr(self, "viewer", None), None
        if viewer is not None:
            viewer.free()
            # the viewer outlives this call (gymnasium keeps references), and its __del__ would
            # free the GL context again at interpreter exit, after OSMesa's module is gone
            viewer.opengl_context = _Freed()


class _Freed:
    """A GL context already freed: freeing it again, or making it current, does nothing."""

    def free(self) -> None:
        pass

    def make_current(self) -> None:
        pass


def state_vector(observation: np.ndarray, layout: dict[str, slice],
                 config: ObservationConfig) -> np.ndarray:
    """``observation/state``: the flat observation, or grip position and finger openings, in
    the env's float64 (the server casts what it needs; nothing is lost on the way)."""
    obs = np.asarray(observation, dtype=np.float64).ravel()
    if config.state == "proprio":
        obs = np.concatenate([obs[layout["grip_pos"]], obs[layout["fingers"]]])
    size = config.state_size
    if size is not None:
        if obs.size > size:
            raise VLAConfigError(f"expected [observation] state_size >= {obs.size} (the "
                                 f"{config.state} state), found {size}")
        obs = np.concatenate([obs, np.zeros(size - obs.size)])
    return obs
