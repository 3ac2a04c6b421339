"""Videos of episodes: the scene with one tactile heat map per fingertip beside it, written as MP4.

Rendering is MuJoCo's offscreen renderer (headless: ``MUJOCO_GL=egl``). MP4s are written with PyAV
(H.264, yuv420p), which LeRobot's dataset extra installs.

The EGL/triton crash: importing ``triton`` (torch's compiler, imported by lerobot, torchvision and
anything that reads a LeRobot dataset) *after* MuJoCo created its first EGL context segfaults the
process (exit 139; also with a bare ``mujoco.Renderer``, so upstream). Importing it first avoids it:
:func:`dexgym.rendering.import_triton_first` does, and every renderer dexgym creates (the envs' ``render``,
:class:`SceneRenderer`) comes from :func:`dexgym.rendering.offscreen_renderer`, which calls it.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from dexgym.rendering import colormap, offscreen_renderer


class SceneRenderer:
    """MuJoCo's offscreen renderer without shadows, reflections or multisampling, for datasets and videos.

    On a software OpenGL (Mesa llvmpipe, what ``MUJOCO_GL=egl`` gets without a GPU) the 4096-pixel shadow
    map costs ~0.9 s a 320x240 frame; without it, reflections and 4x multisampling a frame takes ~0.06 s
    (measured here under load). Every image dexgym renders for a dataset camera, an evaluation video or
    ``lerobot-eval``'s view goes through this class, so a policy sees the same pictures in training and
    in evaluation. The model's own settings are restored (``env.render()`` is unchanged).
    """

    def __init__(self, model, height: int, width: int) -> None:
        import mujoco

        q = model.vis.quality
        saved = (q.offsamples, q.shadowsize)
        q.offsamples, q.shadowsize = 0, 0
        try:
            self._renderer = offscreen_renderer(model, height, width)
        finally:
            q.offsamples, q.shadowsize = saved
        self._flags = (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION)

    def render(self, data, camera: str | int) -> np.ndarray:
        """RGB uint8 (height, width, 3) of ``camera`` at ``data``'s state."""
        self._renderer.update_scene(data, camera=camera)
        for flag in self._flags:
            self._renderer.scene.flags[flag] = False
        return self._renderer.render().copy()

    def close(self) -> None:
        self._renderer.close()


def tactile_column(
    taxels: np.ndarray,
    height: int,
    names: Sequence[str] = (),
    full_scale_n: float | None = None,
) -> np.ndarray:
    """RGB image (height, w, 3): one heat-map panel per fingertip, stacked top to bottom, with labels.

    Args:
        taxels: (n_fingers, rows, cols) taxel forces (N).
        height: image height in pixels (the scene's, to sit beside it).
        names: one label per fingertip.
        full_scale_n: force shown as the brightest colour (default: the largest reading, at least 1 N).
    """
    from PIL import Image, ImageDraw

    taxels = np.asarray(taxels, dtype=float)
    n_f, rows, cols = taxels.shape
    scale = full_scale_n or max(1.0, float(taxels.max()))
    gap, label_h = 4, 12
    cell = max(2, (height - gap * (n_f + 1) - label_h * n_f - 14) // (n_f * rows))
    width = max(cell * cols + 2 * gap, 100)
    img = np.full((height, width, 3), 30, dtype=np.uint8)
    rgb = colormap(taxels / scale)
    y = gap
    for k in range(n_f):
        block = np.repeat(np.repeat(rgb[k], cell, axis=0), cell, axis=1)
        y += label_h
        if y + block.shape[0] > height:
            break
        img[y : y + block.shape[0], gap : gap + block.shape[1]] = block
        y += block.shape[0] + gap
    pil = Image.fromarray(img)
    draw = ImageDraw.Draw(pil)
    y = gap
    for k in range(n_f):
        if k < len(names):
            draw.text((gap, y), f"{names[k]} {taxels[k].sum():.1f} N", fill=(220, 220, 220))
        y += label_h + cell * rows + gap
    draw.text((gap, height - 13), f"max {scale:.1f} N", fill=(220, 220, 220))
    return np.asarray(pil)


def side_by_side(scene: np.ndarray, taxels: np.ndarray | None, names: Sequence[str] = (), full_scale_n=None):
    """The scene with the tactile column to its right (just the scene without taxels)."""
    if taxels is None:
        return scene
    return np.concatenate([scene, tactile_column(taxels, scene.shape[0], names, full_scale_n)], axis=1)


def write_mp4(path: str | Path, frames: Iterable[np.ndarray], fps: float) -> Path:
    """Write RGB uint8 frames (H, W, 3) to an H.264 MP4 (odd sizes are cropped by a pixel); returns the path."""
    import av

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    stream = None
    with av.open(str(path), mode="w") as container:
        for frame in frames:
            frame = np.ascontiguousarray(frame[: frame.shape[0] // 2 * 2, : frame.shape[1] // 2 * 2, :3])
            if stream is None:
                stream = container.add_stream("libx264", rate=int(round(fps)))
                stream.height, stream.width = frame.shape[:2]
                stream.pix_fmt = "yuv420p"
            for packet in stream.encode(av.VideoFrame.from_ndarray(frame, format="rgb24")):
                container.mux(packet)
        if stream is None:
            raise ValueError(f"no frames to write to {path}")
        for packet in stream.encode():
            container.mux(packet)
    return path


def live_taxels(env) -> np.ndarray | None:
    """The (pads, rows, cols) taxel forces a dexgym env reads now (N), or None without tactile pads."""
    reading = getattr(env.unwrapped, "tactile_reading", None)  # a dexgym.tactile.TactileReading
    return None if reading is None else np.asarray(reading.taxels)


class EnvFilm:
    """Frames of a live env for an evaluation video: its first camera, the tactile heat maps beside it."""

    def __init__(self, env, height: int = 360, camera: str | None = None) -> None:
        import mujoco

        self.env = env
        u = env.unwrapped
        m = u.model
        self.camera = camera or mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_CAMERA, 0)
        self.fingers = list(u.hand.finger_names)
        self.renderer = SceneRenderer(m, height, height * 4 // 3)
        self.frames: list[np.ndarray] = []

    def capture(self) -> None:
        """Add a frame of the env's current state."""
        scene = self.renderer.render(self.env.unwrapped.data, self.camera)
        self.frames.append(side_by_side(scene, live_taxels(self.env), self.fingers))

    def save(self, path: str | Path, fps: float) -> Path:
        self.renderer.close()
        return write_mp4(path, self.frames, fps)
