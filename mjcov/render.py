"""Offscreen top-down rendering of a world with its coverage drawn on the floor.

The floor carries an N x N texture, one texel per coverage cell; rendering writes the
covered cells into it and uploads it before drawing. Shadows, reflections and
multisampling are off: on these CPU-only machines (EGL through Mesa's llvmpipe) that is
the difference between about 30 and 380 frames/s at 320x240 (FIELD-NOTES).
"""

from __future__ import annotations

import os

import numpy as np

from mjcov import names

COVERED_RGB = np.array([64, 170, 220], dtype=np.uint8)
"""Colour of covered floor cells."""
FREE_RGB = np.array([200, 200, 190], dtype=np.uint8)
"""Colour of floor cells not covered yet."""


class RenderError(RuntimeError):
    """No OpenGL context could be made; the message says what to install or set."""


def _gl_hint() -> str:
    backend = os.environ.get("MUJOCO_GL", "<unset>")
    return (f"cannot create an OpenGL context (MUJOCO_GL={backend}); on a headless machine "
            f"set MUJOCO_GL=egl before importing mujoco and install Mesa's EGL "
            f"(Debian: apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri)")


class TopDownRenderer:
    """A ``mujoco.Renderer`` on the world's top camera, with the coverage texture."""

    def __init__(self, model, width: int, height: int) -> None:
        import mujoco

        if not 16 <= width <= model.vis.global_.offwidth or not 16 <= height <= model.vis.global_.offheight:
            raise ValueError(f"render size {width}x{height} is out of range: accepted 16x16 to "
                             f"{model.vis.global_.offwidth}x{model.vis.global_.offheight}")
        self.model = model
        model.vis.quality.offsamples = 0
        try:
            self.renderer = mujoco.Renderer(model, height=height, width=width)
        except Exception as exc:  # mujoco raises several types for a missing GL
            raise RenderError(f"{_gl_hint()} ({type(exc).__name__}: {exc})") from None
        flags = self.renderer.scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        tex = model.texture(names.FLOOR_TEXTURE)
        self.tex_id = tex.id
        adr, n = int(model.tex_adr[tex.id]), int(model.tex_width[tex.id])
        self.texels = model.tex_data[adr:adr + n * n * 3].reshape(n, n, 3)
        self.camera = model.camera(names.TOP_CAMERA).id

    def set_coverage(self, covered: np.ndarray) -> None:
        """Write the (N, N) covered grid, indexed [ix, iy], into the floor texture."""
        import mujoco

        # texture rows run along -y (row 0 at the top, y = side), columns along x
        self.texels[:] = np.where(covered.T[::-1, :, None], COVERED_RGB, FREE_RGB)
        mujoco.mjr_uploadTexture(self.model, self.renderer._mjr_context, self.tex_id)

    def render(self, data, covered: np.ndarray) -> np.ndarray:
        """An RGB frame (H, W, 3) uint8 of ``data`` with ``covered`` on the floor."""
        self.set_coverage(covered)
        self.renderer.update_scene(data, camera=self.camera)
        return self.renderer.render()

    def close(self) -> None:
        self.renderer.close()
