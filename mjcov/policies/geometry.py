"""Disc-robot geometry on a fine occupancy grid: where the disc fits, which segments are
clear, which cells a disc covers, and path length. Pure numpy.

Obstacle cells are squares; the arena walls are the grid's edges. A disc "fits" at a
point when every obstacle square is at least ``inflation`` metres away and every wall at
least ``wall`` metres (the walls are known exactly, obstacle edges only to a cell).
"""

from __future__ import annotations

import math

import numpy as np

ROBOT_RADIUS = 0.15
"""Radius of the robot's footprint disc in metres (footprint width 0.3 m)."""
COVER_EPS = 0.005
"""Metres by which a planner's cover radius is smaller than the robot's: a planned visit
counts a cell as covered only with this much to spare (the env counts centres <= r)."""
ONLINE_CLEARANCE = 0.01
"""Metres kept beyond the disc from sensed-obstacle squares and walls. A sensed cell holds
the obstacle face the ray hit, so the square over-approximates the obstacle there."""
KNOWN_MAP_SLACK = 0.01
"""Metres by which the disc may intrude into the half-cell band around a true-occupancy
square: that map marks cells whose centre is inside a box, so the box edge may lie
anywhere up to the neighbouring free centre. Must stay above COVER_EPS."""
SAMPLE_CLEARANCE = 0.005
"""Metres a disc may sag into an obstacle between two clear samples of a segment; sets the
sampling step sqrt(8 R SAMPLE_CLEARANCE) (a chord's sagitta)."""
COLLINEAR_TOL = 1e-6
"""Relative cross-product below which two steps count as going the same way."""
ESCAPE_DIRECTIONS = 16
"""Directions tried when backing away from an obstacle."""
ESCAPE_RINGS = 6
"""Distances tried per direction when backing away from an obstacle."""
NUDGE = 1e-6
"""Metres added beyond an exact tangent position so that it tests as clear."""


class DiscChecker:
    """Tests where the robot's disc fits among square obstacle cells inside the walls.

    The occupancy is kept padded (with free cells) so that windows need no bounds checks.
    """

    def __init__(self, n: int, cell: float, inflation: float, wall: float) -> None:
        self.n, self.cell, self.inflation, self.wall = n, float(cell), float(inflation), float(wall)
        w = max(1, int(math.ceil(inflation / cell - 1e-9)))  # farther squares are >= R away
        self.pad = w + 1
        self.occ = np.zeros((n + 2 * self.pad, n + 2 * self.pad), dtype=bool)
        off = np.arange(-w, w + 1)
        self._ox = np.repeat(off, off.size)[None, :]
        self._oy = np.tile(off, off.size)[None, :]
        self.step = math.sqrt(8 * inflation * SAMPLE_CLEARANCE)

    def set_cells(self, ix: np.ndarray, iy: np.ndarray, value: np.ndarray) -> None:
        """Write occupancy values at fine cells (ix, iy) (inside the grid)."""
        self.occ[ix + self.pad, iy + self.pad] = value

    def _gaps2(self, pts: np.ndarray) -> np.ndarray:
        """(K, O) squared distances from each point to the occupied squares around it
        (inf for free squares)."""
        x, y = pts[:, :1], pts[:, 1:]
        c, n, p = self.cell, self.n, self.pad
        cx = np.clip(np.floor(x / c).astype(np.intp), -1, n) + self._ox
        cy = np.clip(np.floor(y / c).astype(np.intp), -1, n) + self._oy
        gx = np.maximum(np.maximum(cx * c - x, x - cx * c - c), 0.0)
        gy = np.maximum(np.maximum(cy * c - y, y - cy * c - c), 0.0)
        return np.where(self.occ[cx + p, cy + p], gx * gx + gy * gy, np.inf)

    def fits(self, pts: np.ndarray, inflation: float | None = None,
             wall: float | None = None) -> np.ndarray:
        """(K,) bool: the disc centred at each of ``pts`` (K, 2) keeps ``inflation`` from
        every obstacle square and ``wall`` from the walls (default: the checker's)."""
        pts = np.asarray(pts, dtype=float).reshape(-1, 2)
        r = self.inflation if inflation is None else inflation
        lo = self.wall if wall is None else wall
        inside = (pts >= lo).all(axis=1) & (pts <= self.n * self.cell - lo).all(axis=1)
        return inside & (self._gaps2(pts).min(axis=1) >= r * r)

    def fits_within(self, pts: np.ndarray, box: tuple[float, float, float, float]) -> np.ndarray:
        """``fits`` for points all inside ``box`` (x0, x1, y0, y1 metres), testing only the
        occupied squares near the box: cheaper for many points in a small area."""
        c, p, r, n = self.cell, self.pad, self.inflation, self.n
        i0, i1 = max(math.floor((box[0] - r) / c), 0), min(math.ceil((box[1] + r) / c), n)
        j0, j1 = max(math.floor((box[2] - r) / c), 0), min(math.ceil((box[3] + r) / c), n)
        ox, oy = np.nonzero(self.occ[i0 + p:i1 + p, j0 + p:j1 + p])
        inside = (pts >= self.wall).all(axis=1) & (pts <= n * c - self.wall).all(axis=1)
        if ox.size == 0:
            return inside
        x, y = pts[:, :1], pts[:, 1:]
        lx, ly = (ox + i0)[None, :] * c, (oy + j0)[None, :] * c
        gx = np.maximum(np.maximum(lx - x, x - lx - c), 0.0)
        gy = np.maximum(np.maximum(ly - y, y - ly - c), 0.0)
        return inside & ((gx * gx + gy * gy).min(axis=1) >= r * r)

    def clearance(self, pt: tuple[float, float]) -> tuple[float, float]:
        """Distances from ``pt`` to the nearest obstacle square (capped near inflation)
        and to the nearest wall."""
        p = np.asarray(pt, dtype=float).reshape(1, 2)
        wall = float(min(p.min(), self.n * self.cell - p.max()))
        return float(np.sqrt(self._gaps2(p).min())), wall

    def segments_clear(self, a: np.ndarray, b: np.ndarray, inflation: float | None = None,
                       wall: float | None = None) -> np.ndarray:
        """(K,) bool: the disc swept from a[k] to b[k] (K, 2 each) touches nothing."""
        a = np.asarray(a, dtype=float).reshape(-1, 2)
        b = np.asarray(b, dtype=float).reshape(-1, 2)
        if a.shape[0] == 0:
            return np.zeros(0, dtype=bool)
        longest = float(np.sqrt(((b - a) ** 2).sum(axis=1)).max())
        t = np.linspace(0.0, 1.0, max(2, int(math.ceil(longest / self.step)) + 1))
        pts = a[:, None, :] + (b - a)[:, None, :] * t[None, :, None]
        ok = self.fits(pts.reshape(-1, 2), inflation, wall)
        return ok.reshape(a.shape[0], t.size).all(axis=1)

    def segment_clear(self, a: tuple[float, float], b: tuple[float, float]) -> bool:
        """True when the disc swept from point a to point b touches nothing."""
        return bool(self.segments_clear(np.array([a]), np.array([b]))[0])


def escape_point(checker: DiscChecker, pos: tuple[float, float], target: tuple[float, float],
                 reach: float) -> tuple[float, float] | None:
    """Where a robot standing too close to an obstacle should back off to: the fitting point
    within ``reach`` of ``pos``, reached without getting any closer to an obstacle, from
    which the leg to ``target`` is clear; the shortest detour wins; None if none is."""
    ang = np.linspace(0.0, 2 * np.pi, ESCAPE_DIRECTIONS, endpoint=False)
    rad = np.linspace(reach / ESCAPE_RINGS, reach, ESCAPE_RINGS)
    pts = (np.asarray(pos)[None, None, :] + rad[None, :, None]
           * np.stack((np.cos(ang), np.sin(ang)), axis=1)[:, None, :]).reshape(-1, 2)
    pts = pts[checker.fits(pts)]
    if pts.shape[0] == 0:
        return None
    gap, wall = checker.clearance(pos)
    now = np.tile(pos, (pts.shape[0], 1))
    pts = pts[checker.segments_clear(now, pts, gap - NUDGE, min(wall, checker.wall) - NUDGE)]
    pts = pts[checker.segments_clear(pts, np.tile(target, (pts.shape[0], 1)))]
    if pts.shape[0] == 0:
        return None
    cost = np.hypot(*(pts - pos).T) + np.hypot(*(pts - target).T)
    x, y = pts[int(np.argmin(cost))]
    return float(x), float(y)


def axis_candidates(lo: float, hi: float, centre: float, checker: DiscChecker) -> np.ndarray:
    """Coordinates in [lo, hi] worth trying for a disc on one axis: the preferred
    ``centre``, the cell centres (lined up with the cells to cover) and every position
    tangent to a cell boundary or a wall (the nearest places that fit next to them)."""
    c, infl, side = checker.cell, checker.inflation, checker.n * checker.cell
    first = math.floor((lo - infl) / c)
    last = math.ceil((hi + infl) / c)
    bounds = np.arange(first, last + 1) * c
    walls = (checker.wall + NUDGE, side - checker.wall - NUDGE)
    vals = np.concatenate(([centre], bounds + c / 2, bounds + infl + NUDGE,
                           bounds - infl - NUDGE, walls))
    return np.unique(vals[(vals >= lo) & (vals <= hi)])


def cover_counts(pts: np.ndarray, centres: np.ndarray, radius: float) -> np.ndarray:
    """(K,) number of ``centres`` (T, 2) within ``radius`` of each of ``pts`` (K, 2)."""
    if centres.shape[0] == 0:
        return np.zeros(pts.shape[0], dtype=np.intp)
    d2 = ((pts[:, None, :] - centres[None, :, :]) ** 2).sum(axis=2)
    return (d2 <= radius * radius).sum(axis=1)


def path_length(points: list[tuple[float, float]] | np.ndarray) -> float:
    """Length in metres of the polyline through ``points`` (the planners' cost function)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if pts.shape[0] < 2:
        return 0.0
    return float(np.sqrt((np.diff(pts, axis=0) ** 2).sum(axis=1)).sum())


def same_direction(ax: float, ay: float, bx: float, by: float) -> bool:
    """True when steps (ax, ay) and (bx, by) are parallel and point the same way."""
    cross = ax * by - ay * bx
    scale = math.hypot(ax, ay) * math.hypot(bx, by)
    return scale > 0 and abs(cross) <= COLLINEAR_TOL * scale and ax * bx + ay * by > 0


def simplify_collinear(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Drop the interior points of straight runs (turn a dense path into waypoints)."""
    out: list[tuple[float, float]] = []
    for p in points:
        if out and math.hypot(p[0] - out[-1][0], p[1] - out[-1][1]) == 0.0:
            continue
        if len(out) >= 2:
            (ax, ay), (bx, by) = out[-2], out[-1]
            if same_direction(bx - ax, by - ay, p[0] - bx, p[1] - by):
                out[-1] = p
                continue
        out.append(p)
    return out
