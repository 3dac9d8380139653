"""Offscreen rendering of a world: coverage on the floor, the path's trail, and the
start and end markers (the text overlay is drawn into the frames by mjcov.overlay).

The floor carries an N x N texture, one texel per coverage cell; rendering writes the
covered cells into it and uploads it when it changed. Specular highlights are off (seen
from straight above they washed the box tops out). Shadows, reflections, multisampling
and sites are off too: on these CPU-only machines (EGL through Mesa's llvmpipe) that is
the difference between about 30 and 380 frames/s at 320x240 (FIELD-NOTES). The trail is
drawn as mjvScene line geoms (about 5 us each at 640x480; capsules cost 90 us) and only
its new segments are written each frame: MuJoCo's ``update_scene`` rewrites the model's
geoms and leaves the slots after them alone.

mujoco is imported lazily, through :func:`require_gl`, so that a broken OpenGL set-up
(``import mujoco`` itself fails with a bad ``MUJOCO_GL``) becomes one RenderError.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np

from mjcov import names

COVERED_RGB = np.array([64, 170, 220], dtype=np.uint8)
"""Colour of covered floor cells."""
FREE_RGB = np.array([200, 200, 190], dtype=np.uint8)
"""Colour of floor cells not covered yet."""
TRAIL_RGBA = np.array([0.95, 0.45, 0.05, 1.0], dtype=np.float32)
"""Colour of the path's trail (orange: far from the coverage blue)."""
START_RGBA = np.array([0.0, 0.0, 0.0, 1.0], dtype=np.float32)
"""The start of the path: a black circle (the paper's Figure 1)."""
END_RGBA = np.array([0.9, 0.05, 0.05, 1.0], dtype=np.float32)
"""The end of the path so far: a red circle (the paper's Figure 1)."""
TRAIL_HEIGHT = 0.004
"""Height in metres of the trail above the floor."""
START_HEIGHT = 0.008
"""Height in metres of the start marker: above the trail."""
END_HEIGHT = 0.16
"""Height in metres of the end marker: above the robot's 0.15 m shell, so it shows."""
MARKER_THICKNESS = 0.002
"""Half-height in metres of the marker discs."""
MARKER_RADIUS_MIN = 0.075
"""Radius in metres of the marker discs in small arenas (half the robot's radius)."""
MARKER_RADIUS_SHARE = 0.012
"""Marker radius as a share of the arena side in large arenas."""
TRAIL_TOLERANCE_PX = 0.5
"""Trail simplification: largest deviation, in pixels, of a dropped point from the trail."""
TRAIL_MAX_RUN = 64
"""Trail simplification: at most this many steps merged into one segment."""
SCENE_MAX_GEOM = 10000
"""Capacity of the mjvScene: the model's geoms, the trail and two markers."""
CAMERA_MODES = ("top", "follow")
"""top: the world's fixed overhead camera; follow: a free camera that tracks the robot."""
CameraMode = Literal["top", "follow"]
FOLLOW_DISTANCE = 2.5
"""Distance in metres from the follow camera to the robot."""
FOLLOW_ELEVATION = -60.0
"""Elevation of the follow camera in degrees (-90: straight down)."""
FOLLOW_AZIMUTH = 90.0
"""Azimuth of the follow camera in degrees: 90 keeps +y up in the image, as from the top."""
MIN_SIDE, MAX_SIDE = 16, 4096
"""Accepted range of the frame's width and height in pixels."""


class RenderError(RuntimeError):
    """No OpenGL context could be made; the message says what to install or set."""


def _gl_hint() -> str:
    backend = os.environ.get("MUJOCO_GL", "<unset>")
    return (f"cannot create an OpenGL context (MUJOCO_GL={backend}); on a headless machine "
            f"set MUJOCO_GL=egl before importing mujoco and install Mesa's EGL "
            f"(Debian: apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri)")


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text[:200]}"


def require_gl() -> Any:
    """Import mujoco with its offscreen renderer; RenderError saying what to fix if it fails.

    mujoco's own ``__init__`` drops ``mujoco.Renderer`` silently when its GL import
    fails (an ImportError), and fails as a whole on a bad ``MUJOCO_GL``.
    """
    try:
        import mujoco
        from mujoco.rendering.classic import renderer as _  # noqa: F401  (the real reason)
    except Exception as exc:  # RuntimeError, AttributeError, ImportError, OSError ...
        raise RenderError(f"{_gl_hint()} ({_one_line(exc)})") from None
    if not hasattr(mujoco, "Renderer"):
        raise RenderError(f"{_gl_hint()}; mujoco.Renderer is missing: install 'mujoco>=4' "
                          f"(not only mujoco-core)")
    return mujoco


def check_size(width: int, height: int) -> None:
    """ValueError unless ``width`` and ``height`` are ints in [MIN_SIDE, MAX_SIDE]."""
    for name, value in (("width", width), ("height", height)):
        ok = isinstance(value, (int, np.integer)) and not isinstance(value, bool)
        if not ok or not MIN_SIDE <= value <= MAX_SIDE:
            raise ValueError(f"render size {width}x{height} is out of range: accepted "
                             f"{MIN_SIDE}x{MIN_SIDE} to {MAX_SIDE}x{MAX_SIDE} ({name}={value!r})")


def _fast_visuals(model, width: int, height: int) -> None:
    """Visual-only model settings: a big enough offscreen buffer, no multisampling, and
    flat, figure-like shading (straight down, specular highlights washed box tops out)."""
    vis = model.vis
    vis.global_.offwidth = max(vis.global_.offwidth, width)
    vis.global_.offheight = max(vis.global_.offheight, height)
    vis.quality.offsamples = 0
    vis.headlight.specular[:] = 0.0
    model.light_specular[:] = 0.0


def _follow():
    """A free camera looking down at the robot; ``draw`` moves its lookat."""
    import mujoco

    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.distance, cam.elevation, cam.azimuth = FOLLOW_DISTANCE, FOLLOW_ELEVATION, FOLLOW_AZIMUTH
    return cam


class TopDownRenderer:
    """A ``mujoco.Renderer`` on the world's top camera (or following the robot), with
    the coverage texture, the trail and the start and end markers."""

    def __init__(self, model, width: int, height: int, camera: CameraMode = "top") -> None:
        mujoco = require_gl()
        check_size(width, height)
        if camera not in CAMERA_MODES:
            raise ValueError(f"camera={camera!r}; accepted: {', '.join(CAMERA_MODES)}")
        self.model, self.mode = model, camera
        _fast_visuals(model, width, height)
        try:
            self.renderer = mujoco.Renderer(model, height=height, width=width,
                                            max_geom=SCENE_MAX_GEOM)
        except Exception as exc:  # mujoco raises several types for a missing GL
            raise RenderError(f"{_gl_hint()} ({_one_line(exc)})") from None
        flags = self.renderer.scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        self.option = mujoco.MjvOption()
        self.option.sitegroup[:] = 0  # sensor sites: invisible at this scale, 30% of a frame
        tex = model.texture(names.FLOOR_TEXTURE)
        self.tex_id, n = tex.id, int(model.tex_width[tex.id])
        adr = int(model.tex_adr[tex.id])
        self.texels = model.tex_data[adr:adr + n * n * 3].reshape(n, n, 3)
        self.n, self._dirty = n, True
        self.chassis = model.body(names.ROBOT_PREFIX + names.CHASSIS_BODY).id
        self.camera: Any = model.camera(names.TOP_CAMERA).id if camera == "top" else _follow()
        side = float(model.geom(names.FLOOR_GEOM).size[0]) * 2.0
        self.marker_radius = max(MARKER_RADIUS_MIN, MARKER_RADIUS_SHARE * side)
        self.line_width = max(1.5, height / 200.0)
        self._trail: np.ndarray | None = None
        self._trail_base = -1

    @property
    def metres_per_pixel(self) -> float:
        """Size of one pixel on the floor, at the image centre."""
        m, height = self.model, self.renderer.height
        if self.mode == "top":
            cam = m.camera(names.TOP_CAMERA).id
            dist, fovy = float(m.cam_pos[cam][2]), float(m.cam_fovy[cam])
        else:
            dist, fovy = FOLLOW_DISTANCE, float(m.vis.global_.fovy)
        return 2.0 * dist * math.tan(math.radians(fovy) / 2.0) / height

    # -- coverage ----------------------------------------------------------------------
    def set_coverage(self, covered: np.ndarray) -> None:
        """Write the (N, N) covered grid, indexed [ix, iy], into the floor texture."""
        # texture rows run along -y (row 0 at the top, y = side), columns along x
        self.texels[:] = np.where(covered.T[::-1, :, None], COVERED_RGB, FREE_RGB)
        self._dirty = True

    def mark_cells(self, cells: np.ndarray) -> None:
        """Colour the cells with flat indices ``ix * N + iy`` as covered."""
        if len(cells):
            ix, iy = np.divmod(np.asarray(cells), self.n)
            self.texels[self.n - 1 - iy, ix] = COVERED_RGB
            self._dirty = True

    def _upload(self) -> None:
        if self._dirty:
            import mujoco

            self.renderer._gl_context.make_current()
            mujoco.mjr_uploadTexture(self.model, self.renderer._mjr_context, self.tex_id)
            self._dirty = False

    # -- frames ------------------------------------------------------------------------
    def render(self, data, covered: np.ndarray) -> np.ndarray:
        """An RGB frame (H, W, 3) uint8 of ``data`` with ``covered`` on the floor."""
        self.set_coverage(covered)
        return self.draw(data)

    def draw(self, data, path: np.ndarray | None = None, start: Sequence[float] | None = None,
             end: Sequence[float] | None = None) -> np.ndarray:
        """An RGB frame of ``data``: the current coverage texture, the polyline ``path``
        ((K, 2) floor points) as the trail, and discs at ``start`` and ``end`` (x, y)."""
        self._upload()
        if self.mode == "follow":
            self.camera.lookat[:] = data.xpos[self.chassis]
        self.renderer.update_scene(data, camera=self.camera, scene_option=self.option)
        scene = self.renderer.scene
        if path is not None:
            self._add_trail(scene, np.asarray(path, dtype=np.float64))
        else:
            self._trail = None  # the slots after the model's geoms may be reused below
        if start is not None:
            self._add_disc(scene, start, START_HEIGHT, START_RGBA)
        if end is not None:
            self._add_disc(scene, end, END_HEIGHT, END_RGBA)
        return self.renderer.render()

    def _add_trail(self, scene, path: np.ndarray) -> None:
        """Line geoms along ``path``, reusing the segments already in the scene."""
        import mujoco

        base, room = scene.ngeom, scene.maxgeom - scene.ngeom - 2
        if len(path) - 1 > room:  # keep the newest part; the caller simplifies before this
            path = path[len(path) - 1 - room:]
        line = mujoco.mjtGeom.mjGEOM_LINE
        geoms = scene.geoms
        keep = 0
        if self._trail is not None and base == self._trail_base and geoms[base].type == line:
            k = min(len(self._trail), len(path))
            differ = np.flatnonzero((self._trail[:k] != path[:k]).any(axis=1))
            same = k if differ.size == 0 else int(differ[0])
            keep = max(same - 1, 0)  # segment i needs points i and i + 1 unchanged
        pts = np.empty((len(path), 3))
        pts[:, :2], pts[:, 2] = path, TRAIL_HEIGHT
        zero3, eye = np.zeros(3), np.eye(3).ravel()
        for i in range(keep, len(path) - 1):
            g = geoms[base + i]
            mujoco.mjv_initGeom(g, line, zero3, zero3, eye, TRAIL_RGBA)
            mujoco.mjv_connector(g, line, self.line_width, pts[i], pts[i + 1])
        scene.ngeom = base + max(len(path) - 1, 0)
        self._trail, self._trail_base = path.copy(), base

    def _add_disc(self, scene, xy: Sequence[float], z: float, rgba: np.ndarray) -> None:
        import mujoco

        if scene.ngeom >= scene.maxgeom:
            return
        r = self.marker_radius
        mujoco.mjv_initGeom(scene.geoms[scene.ngeom], mujoco.mjtGeom.mjGEOM_CYLINDER,
                            np.array([r, r, MARKER_THICKNESS]),
                            np.array([float(xy[0]), float(xy[1]), z]), np.eye(3).ravel(), rgba)
        scene.ngeom += 1

    def close(self) -> None:
        self.renderer.close()


def simplify_path(xy: np.ndarray, tolerance: float, max_run: int = TRAIL_MAX_RUN) -> np.ndarray:
    """Indices of the points of ``xy`` (T, 2) that the trail keeps: the first, the last,
    and each point after which the chord from the previous kept point would pass farther
    than ``tolerance`` from a dropped point (or merge more than ``max_run`` steps).

    Causal: for any t, the chord from the last kept index <= t to point t is within
    ``tolerance`` of the points it skips, so a video can draw the kept points up to t
    plus the current position.
    """
    count = len(xy)
    if count <= 2:
        return np.arange(count)
    keep, anchor = [0], 0
    for i in range(2, count):
        seg = xy[i] - xy[anchor]
        run = xy[anchor + 1:i] - xy[anchor]
        length2 = float(seg @ seg)
        t = np.clip(run @ seg / length2, 0.0, 1.0) if length2 > 0 else np.zeros(len(run))
        off = run - t[:, None] * seg
        if i - anchor > max_run or float(np.einsum("ij,ij->i", off, off).max()) > tolerance**2:
            anchor = i - 1
            keep.append(anchor)
    keep.append(count - 1)
    return np.asarray(keep)
