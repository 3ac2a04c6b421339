"""Pictures of tactile readings: a heat map per fingertip, numpy only (no plotting library)."""

from __future__ import annotations

import os
import sys

import numpy as np

# Control points of a perceptually ordered dark-to-bright colormap (close to "inferno").
_CMAP = np.array(
    [
        [0.0, 0.0, 0.02],
        [0.26, 0.04, 0.41],
        [0.58, 0.15, 0.40],
        [0.87, 0.32, 0.23],
        [0.98, 0.62, 0.04],
        [0.99, 1.0, 0.64],
    ]
)


def colormap(values: np.ndarray) -> np.ndarray:
    """Map values in [0, 1] to RGB uint8 (..., 3)."""
    v = np.clip(np.asarray(values, dtype=float), 0.0, 1.0) * (len(_CMAP) - 1)
    lo = np.floor(v).astype(int)
    hi = np.minimum(lo + 1, len(_CMAP) - 1)
    t = (v - lo)[..., None]
    rgb = (1 - t) * _CMAP[lo] + t * _CMAP[hi]
    return (255 * rgb).astype(np.uint8)


def tactile_heatmap(taxels: np.ndarray, width: int = 480, full_scale_n: float | None = None) -> np.ndarray:
    """RGB image (H, width, 3) with one heat-map panel per fingertip, side by side.

    Args:
        taxels: (n_fingers, rows, cols) taxel forces (N).
        width: image width in pixels; panels are square cells scaled to fit.
        full_scale_n: force shown as the brightest colour (default: the largest reading, >= 1 N).
    """
    taxels = np.asarray(taxels, dtype=float)
    n_f, rows, cols = taxels.shape
    scale = full_scale_n or max(1.0, float(taxels.max()))
    gap = 6
    cell = max(2, (width - gap * (n_f + 1)) // (n_f * cols))
    panel_w, panel_h = cell * cols, cell * rows
    height = panel_h + 2 * gap
    img = np.full((height, width, 3), 30, dtype=np.uint8)
    rgb = colormap(taxels / scale)
    x = gap
    for k in range(n_f):
        block = np.repeat(np.repeat(rgb[k], cell, axis=0), cell, axis=1)
        if x + panel_w > width:
            break
        img[gap : gap + panel_h, x : x + panel_w] = block
        x += panel_w + gap
    return img


def import_triton_first() -> None:
    """Prepare offscreen rendering; call it before creating a ``mujoco.Renderer``. Idempotent.

    Imports triton (if installed) before the first EGL context (importing it *after* MuJoCo created its first EGL
    context segfaults the process, exit 139, also with a bare ``mujoco.Renderer``: upstream), and on a
    Linux machine without a display and without ``MUJOCO_GL`` selects MuJoCo's EGL backend (the default,
    GLFW, needs a display).
    """
    try:
        import triton  # noqa: F401
    except Exception:  # not installed, or no GPU toolchain: nothing to order
        pass
    if sys.platform.startswith("linux") and not os.environ.get("MUJOCO_GL") and not os.environ.get("DISPLAY"):
        os.environ["MUJOCO_GL"] = "egl"
        from mujoco.egl import GLContext
        from mujoco.rendering.classic import gl_context

        gl_context.GLContext = GLContext


def offscreen_renderer(model, height: int, width: int):
    """A ``mujoco.Renderer`` of ``model`` (height x width pixels), created after :func:`import_triton_first`:
    every renderer dexgym creates comes from here."""
    import mujoco

    import_triton_first()
    return mujoco.Renderer(model, int(height), int(width))
