"""The planners' shared map model: the MapView they are given and the coarse tool grid.

Fine grids are indexed ``[ix, iy]`` with shape (N, N); cell (ix, iy) has its centre at
((ix + .5) c, (iy + .5) c). The tool grid groups k x k fine cells into one tool cell about
a footprint wide (as Spiral-STC and BA* do). A tool cell is free when the robot's disc can
stand somewhere that covers part of it: at the block's centre when the disc fits there,
else at the nearest fitting place next to the obstacle (so strips along walls and boxes
are not lost to the grid's alignment). Tool nodes are flat ints ``i * m + j``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mjcov.policies.geometry import (COVER_EPS, ROBOT_RADIUS, DiscChecker, axis_candidates,
                                     cover_counts)

EDGE_DIRS = ((1, 0), (0, 1), (1, 1), (-1, 1))
"""Canonical edge directions stored per tool cell: east, north, north-east, north-west."""
DIRS = ((1, 0), (0, 1), (-1, 0), (0, -1), (1, 1), (-1, 1), (-1, -1), (1, -1))
"""Neighbour directions by bit: E, N, W, S (4-connected), then NE, NW, SW, SE."""
_BIT_SOURCE = ((0, 1, 1), (1, 1, 1), (0, 0, 1), (1, 1, 0),
               (2, 1, 1), (3, 1, 1), (2, 0, 0), (3, 2, 0))
"""For each bit of DIRS: (canonical edge, padded row offset, padded column offset)."""
NEAREST_SEARCH = 1
"""Tool cells around the robot's own searched for the node it stands at."""
SHIFT_CHUNK = 48
"""Candidate places tested at a time, nearest first, when a block's centre does not fit."""


@dataclass(frozen=True)
class MapView:
    """What a planner sees at one control step; arrays are (N, N) bool, never mutated."""

    covered: np.ndarray
    """Cells the robot's footprint has covered."""
    sensed_obstacles: np.ndarray
    """Cells where the rangefinders hit something."""
    known_free: np.ndarray
    """Cells the rangefinders have seen to be free (accepted; these planners treat every
    cell not sensed as an obstacle as free, so they do not need it)."""
    x: float
    """Robot position in metres."""
    y: float
    """Robot position in metres."""
    yaw: float
    """Robot heading in radians, counter-clockwise from +x."""
    cell_size: float
    """Side of one fine cell in metres."""
    true_occupancy: np.ndarray | None = None
    """The true obstacle map (True = obstacle); given only to known-map planners."""

    @property
    def grid_size(self) -> int:
        """N, the number of fine cells per side."""
        return int(self.covered.shape[0])

    @property
    def arena_side(self) -> float:
        """Side of the arena in metres."""
        return self.grid_size * self.cell_size


def tool_block_size(cell: float, radius: float = ROBOT_RADIUS) -> int:
    """Fine cells per tool-cell side: about the footprint width, and small enough that the
    disc at a block's centre covers all of the block's cell centres (corners included)."""
    width = math.floor(2 * radius / cell + 1e-9)
    corner = math.floor(1 + math.sqrt(2) * (radius - COVER_EPS) / cell + 1e-9)
    return max(1, min(width, corner))


def dilate(mask: np.ndarray, ring: int) -> np.ndarray:
    """``mask`` grown by ``ring`` cells in the max (chessboard) norm."""
    out = mask.copy()
    for axis in (0, 1):
        src = out.copy()
        for s in range(1, ring + 1):
            if axis == 0:
                out[s:] |= src[:-s]
                out[:-s] |= src[s:]
            else:
                out[:, s:] |= src[:, :-s]
                out[:, :-s] |= src[:, s:]
    return out


def block_any(grid: "ToolGrid", fine: np.ndarray) -> np.ndarray:
    """(m*m,) True where any fine cell of the tool cell's block is True."""
    k, m = grid.k, grid.m
    pad = np.zeros((m * k, m * k), dtype=bool)
    pad[:grid.n, :grid.n] = fine
    return pad.reshape(m, k, m, k).any(axis=(1, 3)).ravel()


class ToolGrid:
    """Tool cells with waypoints, 8-connected edges (clear straight segments) and an
    incremental update when the obstacle map changes."""

    def __init__(self, n: int, cell: float, inflation: float, wall: float,
                 radius: float = ROBOT_RADIUS) -> None:
        self.n, self.cell, self.radius, self.inflation = n, float(cell), radius, inflation
        self.cover_radius = radius - COVER_EPS
        self.k = tool_block_size(cell, radius)
        self.m = m = -(-n // self.k)
        self.tool_width = self.k * self.cell
        self.checker = DiscChecker(n, cell, inflation, wall)
        self.obstacles = np.zeros((n, n), dtype=bool)
        self.lo = np.arange(m) * self.k
        self.hi = np.minimum(self.lo + self.k, n)
        mid = (self.lo + self.hi) / 2 * self.cell
        self.nominal = np.stack(np.meshgrid(mid, mid, indexing="ij"), axis=-1).reshape(-1, 2)
        self.wp = self.nominal.copy()
        self.free = np.zeros(m * m, dtype=bool)
        self.at_nominal = np.zeros(m * m, dtype=bool)
        self.edges = np.zeros((len(EDGE_DIRS), m + 2, m + 2), dtype=bool)
        self.bits_arr = np.zeros(m * m, dtype=np.int64)
        self.bits: list[int] = [0] * (m * m)
        w = self.tool_width
        self.reach = int(math.ceil((self.cover_radius + inflation) / self.cell))
        self.open_ring = max(1, int(math.ceil((inflation + math.sqrt(2) * w) / w - 0.5)))
        self._blk = np.zeros((m, m), dtype=np.int64)
        self._recompute(np.ones((m, m), dtype=bool))

    # ---- obstacle updates -------------------------------------------------------------
    def set_obstacles(self, obstacles: np.ndarray) -> np.ndarray | None:
        """Sync with a new obstacle grid; return the (m, m) mask of tool cells whose
        waypoint or edges may have changed, or None when nothing changed."""
        diff = obstacles != self.obstacles
        if not diff.any():
            return None
        ix, iy = np.nonzero(diff)
        val = obstacles[ix, iy]
        self.obstacles[ix, iy] = val
        self.checker.set_cells(ix, iy, val)
        np.add.at(self._blk, (ix // self.k, iy // self.k), np.where(val, 1, -1))
        return self._recompute(self._influenced(ix, iy))

    def _influenced(self, ix: np.ndarray, iy: np.ndarray) -> np.ndarray:
        """(m, m) tool cells whose block grown by ``reach`` fine cells holds one of the fine
        cells (ix, iy): only their waypoints and the edges at them can depend on those."""
        k, m, e = self.k, self.m, self.reach
        diff = np.zeros((m + 1, m + 1), dtype=np.int64)
        i0, i1 = np.maximum((ix - e) // k, 0), np.minimum((ix + e) // k, m - 1) + 1
        j0, j1 = np.maximum((iy - e) // k, 0), np.minimum((iy + e) // k, m - 1) + 1
        for a, b, sign in ((i0, j0, 1), (i0, j1, -1), (i1, j0, -1), (i1, j1, 1)):
            np.add.at(diff, (a, b), sign)
        return diff.cumsum(axis=0).cumsum(axis=1)[:m, :m] > 0

    def _recompute(self, wp_mask: np.ndarray) -> np.ndarray:
        """Recompute the waypoints in ``wp_mask``, the edges at them and the neighbour bits;
        return the mask of tool cells whose bits were refreshed."""
        edge_mask = wp_mask.copy()
        edge_mask[:-1] |= wp_mask[1:]            # edges E into the mask
        edge_mask[:, :-1] |= wp_mask[:, 1:]      # edges N
        edge_mask[:-1, :-1] |= wp_mask[1:, 1:]   # edges NE
        edge_mask[1:, :-1] |= wp_mask[:-1, 1:]   # edges NW
        bits_mask = dilate(wp_mask, 1)
        self._update_waypoints(np.flatnonzero(wp_mask))
        self._update_edges(edge_mask)
        self._update_bits(bits_mask)
        return bits_mask

    def _update_waypoints(self, idx: np.ndarray) -> None:
        """Place each listed node's waypoint: its centre, else the nearest fitting spot."""
        fit = self.checker.fits(self.nominal[idx])
        self.wp[idx[fit]] = self.nominal[idx[fit]]
        self.free[idx] = fit
        self.at_nominal[idx] = fit
        for node in idx[~fit].tolist():
            p = self._shifted(node)
            if p is not None:
                self.wp[node] = p
                self.free[node] = True

    def _shifted(self, node: int) -> np.ndarray | None:
        """Nearest fitting place to the block's centre that covers a free cell of it
        (candidates tried nearest first, a chunk at a time)."""
        pts, box = self.candidate_grid(node)
        pts = pts[np.argsort(((pts - self.nominal[node]) ** 2).sum(axis=1), kind="stable")]
        centres = self.block_centres(node, ~self.obstacles)
        for start in range(0, pts.shape[0], SHIFT_CHUNK):
            chunk = pts[start:start + SHIFT_CHUNK]
            ok = self.checker.fits_within(chunk, box)
            ok[ok] = cover_counts(chunk[ok], centres, self.cover_radius) > 0
            if ok.any():
                return chunk[int(np.argmax(ok))]
        return None

    def _open(self, ii: np.ndarray, jj: np.ndarray) -> np.ndarray:
        """Nodes with no obstacle (or wall, or partial block) within open_ring tool cells."""
        q, m = self.open_ring, self.m
        blk = np.ones((m + 2 * q, m + 2 * q), dtype=bool)
        blk[q:q + m, q:q + m] = self._blk > 0
        if self.hi[-1] - self.lo[-1] < self.k:
            blk[q + m - 1, :] = True
            blk[:, q + m - 1] = True
        out = np.zeros(ii.shape, dtype=bool)
        for di in range(2 * q + 1):
            for dj in range(2 * q + 1):
                out |= blk[ii + di, jj + dj]
        return ~out

    def _update_edges(self, mask: np.ndarray) -> None:
        """Edge (a, b) is usable when both are free and the straight segment is clear."""
        m, wp = self.m, self.wp
        ii, jj = np.nonzero(mask)
        opened = np.zeros(m * m, dtype=bool)
        opened[ii * m + jj] = self._open(ii, jj)
        for c, (di, dj) in enumerate(EDGE_DIRS):
            i2, j2 = ii + di, jj + dj
            inb = (i2 >= 0) & (i2 < m) & (j2 >= 0) & (j2 < m)
            a, b = (ii * m + jj)[inb], (i2 * m + j2)[inb]
            both = self.free[a] & self.free[b]
            easy = both & self.at_nominal[a] & self.at_nominal[b] & (opened[a] | opened[b])
            hard = both & ~easy
            ok = easy.copy()
            ok[hard] = self.checker.segments_clear(wp[a[hard]], wp[b[hard]])
            self.edges[c, ii + 1, jj + 1] = False
            self.edges[c, ii[inb] + 1, jj[inb] + 1] = ok

    def _update_bits(self, mask: np.ndarray) -> None:
        """Refresh the 8-neighbour bit masks (numpy and Python-list copies)."""
        ii, jj = np.nonzero(mask)
        bits = np.zeros(ii.shape, dtype=np.int64)
        for bit, (c, oi, oj) in enumerate(_BIT_SOURCE):
            bits |= self.edges[c, ii + oi, jj + oj].astype(np.int64) << bit
        flat = ii * self.m + jj
        self.bits_arr[flat] = bits
        for f, b in zip(flat.tolist(), bits.tolist()):
            self.bits[f] = b

    # ---- queries ----------------------------------------------------------------------
    def block(self, node: int) -> tuple[slice, slice]:
        """The fine-cell slices of a tool cell's block."""
        i, j = divmod(node, self.m)
        return slice(self.lo[i], self.hi[i]), slice(self.lo[j], self.hi[j])

    def block_centres(self, node: int, mask: np.ndarray) -> np.ndarray:
        """(T, 2) centres of the fine cells of ``node``'s block where ``mask`` is True."""
        sx, sy = self.block(node)
        ix, iy = np.nonzero(mask[sx, sy])
        return np.stack(((ix + sx.start + 0.5) * self.cell, (iy + sy.start + 0.5) * self.cell), 1)

    def candidates(self, node: int) -> np.ndarray:
        """(C, 2) fitting disc positions that may cover part of ``node``'s block."""
        pts, box = self.candidate_grid(node)
        return pts[self.checker.fits_within(pts, box)]

    def candidate_grid(self, node: int) -> tuple[np.ndarray, tuple[float, float, float, float]]:
        """(C, 2) untested disc positions that may cover part of ``node``'s block, and the
        box (x0, x1, y0, y1) that holds them: no farther than the cover radius from it."""
        i, j = divmod(node, self.m)
        c, rc, chk = self.cell, self.cover_radius, self.checker
        cx, cy = self.nominal[node]
        box = ((self.lo[i] + .5) * c - rc, (self.hi[i] - .5) * c + rc,
               (self.lo[j] + .5) * c - rc, (self.hi[j] - .5) * c + rc)
        xs = axis_candidates(box[0], box[1], cx, chk)
        ys = axis_candidates(box[2], box[3], cy, chk)
        return np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1).reshape(-1, 2), box

    def node_at(self, x: float, y: float) -> int:
        """The tool cell containing point (x, y), clipped to the grid."""
        i = min(max(int(x // self.tool_width), 0), self.m - 1)
        j = min(max(int(y // self.tool_width), 0), self.m - 1)
        return i * self.m + j

    def nearest_node(self, x: float, y: float) -> int | None:
        """The free node the robot at (x, y) can drive to straight, nearest first; else the
        nearest free node at all; None when no node is free."""
        i0, j0 = divmod(self.node_at(x, y), self.m)
        s, m = NEAREST_SEARCH, self.m
        ii, jj = np.meshgrid(np.arange(max(i0 - s, 0), min(i0 + s + 1, m)),
                             np.arange(max(j0 - s, 0), min(j0 + s + 1, m)), indexing="ij")
        near = (ii * m + jj).ravel()
        near = near[self.free[near]]
        if near.size:
            order = near[np.argsort(((self.wp[near] - (x, y)) ** 2).sum(axis=1), kind="stable")]
            ok = self.checker.segments_clear(np.tile((x, y), (order.size, 1)), self.wp[order])
            return int(order[np.argmax(ok)]) if ok.any() else int(order[0])
        free = np.flatnonzero(self.free)
        if free.size == 0:
            return None
        return int(free[np.argmin(((self.wp[free] - (x, y)) ** 2).sum(axis=1))])

    def point(self, node: int) -> tuple[float, float]:
        """The waypoint of ``node`` in metres."""
        x, y = self.wp[node]
        return float(x), float(y)
