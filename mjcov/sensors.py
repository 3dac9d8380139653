"""What the robot senses: the rangefinder ring and the footprint raycast, one
``mj_multiRay`` call each per env step.

All ring sites sit at one point (the chassis centre at ring height) and differ only in
direction, so a single multi-ray from that point reproduces every rangefinder exactly.
The footprint rays fan out from a point above the robot to the centres of the floor
cells under its disc, and see only the floor's geom group.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from mjcov import names
from mjcov.coverage import footprint_offsets, ray_cells

FOOTPRINT_EYE_HEIGHT = 1.0
"""Height in metres of the point the footprint rays start from."""
HIT_NUDGE = 1e-3
"""Metres a ring hit point is pushed along its ray, into the obstacle it hit."""


def _group_mask(group: int) -> np.ndarray:
    mask = np.zeros(6, dtype=np.uint8)
    mask[group] = 1
    return mask


class Ring:
    """The rangefinder ring: distances in metres, and the floor cells its rays hit."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, num: int,
                 max_range: float) -> None:
        self.model, self.data, self.num, self.max_range = model, data, num, max_range
        p = names.ROBOT_PREFIX
        self.site_ids = [model.site(p + names.RANGEFINDER_SITE.format(i=i)).id for i in range(num)]
        first = self.site_ids[0]
        if self.site_ids != list(range(first, first + num)):
            raise RuntimeError("rangefinder sites must be consecutive in the model")
        self._z_axes = data.site_xmat[first:first + num, 2::3]  # live view of each site's z axis
        self._origin = data.site_xpos[first]
        self.body_exclude = model.body(p + names.CHASSIS_BODY).id
        self.groups = _group_mask(names.OBSTACLE_GROUP)
        self.vec = np.zeros(3 * num)
        self._vec3 = self.vec.reshape(num, 3)
        self.dist = np.zeros(num)
        self.geomid = np.zeros(num, dtype=np.int32)

    def cast(self) -> tuple[list[float], list[float]]:
        """Ranges in metres (no hit reads max_range) and the ray origin ``[x, y, z]``."""
        np.copyto(self._vec3, self._z_axes)
        mujoco.mj_multiRay(self.model, self.data, self._origin, self.vec, self.groups, 1,
                           self.body_exclude, self.geomid, self.dist, None, self.num,
                           self.max_range)
        mr = self.max_range
        ranges = [mr if (r < 0 or r > mr) else r for r in self.dist.tolist()]
        return ranges, self._origin.tolist()

    def hit_cells(self, ranges: list[float], origin: list[float], cell: float,
                  n: int) -> list[int]:
        """Flat indices of the grid cells where a ray hit something within range."""
        vec = self.vec.tolist()
        out = []
        for k, r in enumerate(ranges):
            if r >= self.max_range:
                continue
            i = math.floor((origin[0] + (r + HIT_NUDGE) * vec[3 * k]) / cell)
            j = math.floor((origin[1] + (r + HIT_NUDGE) * vec[3 * k + 1]) / cell)
            if 0 <= i < n and 0 <= j < n:
                out.append(i * n + j)
        return out

    def free_cells(self, ranges: list[float], origin: list[float], cell: float,
                   n: int) -> np.ndarray:
        """Flat indices of the grid cells the rays crossed in free space: up to one cell
        short of each hit, all the way when nothing was hit. (On a diagonal ray that can
        still reach the hit's own cell; the maps mark hits first, so it never opens.)
        Call after ``cast``, whose ray directions it reads."""
        r = np.asarray(ranges)
        lengths = np.where(r < self.max_range, r - cell, r)
        return ray_cells(origin[0], origin[1], self._vec3[:, :2], lengths, self.max_range,
                         cell, n)


class Footprint:
    """Downward rays at the floor cells under the robot's disc; returns the cells hit."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, radius: float,
                 cell: float, n: int) -> None:
        self.model, self.data, self.radius, self.cell, self.n = model, data, radius, cell, n
        self.groups = _group_mask(names.FLOOR_GROUP)
        side = math.ceil(2 * radius / cell) + 2
        self.vec = np.zeros(3 * side * side)
        self.vec[2::3] = -FOOTPRINT_EYE_HEIGHT  # every ray points down; cast sets x and y
        self.dist = np.zeros(side * side)
        self.geomid = np.zeros(side * side, dtype=np.int32)
        self.eye = np.array([0.0, 0.0, FOOTPRINT_EYE_HEIGHT])
        self._views: dict[int, tuple[np.ndarray, ...]] = {}

    def cast(self, x: float, y: float) -> list[int]:
        """Flat indices of the floor cells under the disc at (x, y) that the rays hit."""
        cells, offsets = footprint_offsets(x, y, self.radius, self.cell, self.n)
        m = len(cells)
        if not m:
            return cells
        views = self._views.get(m) or self._make_views(m)
        views[0].flat = offsets  # the rays' x and y, to each cell's centre
        self.eye[0], self.eye[1] = x, y
        mujoco.mj_multiRay(self.model, self.data, self.eye, views[1], self.groups, 1, -1,
                           views[2], views[3], None, m, 2.0 * FOOTPRINT_EYE_HEIGHT)
        geomid = views[2].tolist()
        if min(geomid) >= 0:
            return cells
        return [k for k, g in zip(cells, geomid) if g >= 0]

    def _make_views(self, m: int) -> tuple[np.ndarray, ...]:
        """Views of the ray buffers for ``m`` rays (made once per count: slicing costs)."""
        views = (self.vec.reshape(-1, 3)[:m, :2], self.vec[: 3 * m], self.geomid[:m],
                 self.dist[:m])
        self._views[m] = views
        return views
