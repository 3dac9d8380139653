"""Coverage bookkeeping and the robot's own multi-scale maps: pure numpy, no physics.

Grids are indexed ``[ix, iy]``, cell ``(ix, iy)`` centred at ``((ix + .5) c, (iy + .5) c)``.
The hot path (a handful of cells per env step) is plain Python on ints: numpy calls on
tiny arrays cost more than they save here.
"""

from __future__ import annotations

import math

import numpy as np

COVERAGE, OBSTACLES, OPEN = 0, 1, 2
"""Channels of the multi-scale maps: cells the footprint covered, cells the ring hit and
(optional) floor the ring saw free that is not covered yet."""
MAP_CHANNELS = ("coverage", "obstacles", "open")
"""Names of the map channels, in channel order (the last only with ``open_map``)."""


def map_channels(open_map: bool) -> tuple[str, ...]:
    """Names of the map channels in use, with or without the open channel."""
    return MAP_CHANNELS if open_map else MAP_CHANNELS[:OPEN]


def footprint_cells(x: float, y: float, radius: float, cell: float, n: int) -> list[int]:
    """Flat indices ``ix * n + iy`` of the cells whose centre lies within ``radius`` of (x, y).

    Only the cells of the disc's bounding square are tested, so the cost depends on the
    footprint, not on the grid size. Cells outside the grid are dropped.
    """
    return footprint_offsets(x, y, radius, cell, n)[0]


def footprint_offsets(x: float, y: float, radius: float, cell: float,
                      n: int) -> tuple[list[int], list[float]]:
    """``footprint_cells`` and, flat, the offsets ``dx, dy`` of each cell's centre from (x, y)
    (the footprint raycast aims its rays with them)."""
    out, offsets = [], []
    r2 = radius * radius
    i0, i1 = (max(math.ceil((x - radius) / cell - 0.5), 0),
              min(math.floor((x + radius) / cell - 0.5), n - 1))
    j0, j1 = (max(math.ceil((y - radius) / cell - 0.5), 0),
              min(math.floor((y + radius) / cell - 0.5), n - 1))
    for i in range(i0, i1 + 1):
        dx = (i + 0.5) * cell - x
        for j in range(j0, j1 + 1):
            dy = (j + 0.5) * cell - y
            if dx * dx + dy * dy <= r2:
                out.append(i * n + j)
                offsets += (dx, dy)
    return out, offsets


def ray_cells(x: float, y: float, dirs: np.ndarray, lengths: np.ndarray, max_length: float,
              cell: float, n: int) -> np.ndarray:
    """Flat indices of the cells that rays from (x, y) cross (repeats included): along the unit
    directions ``dirs`` (k, 2), for ``lengths`` (k,) metres each, sampled every half cell
    from the start up to ``max_length`` (cells outside the grid dropped). The robot's
    seen free space, for the planners and for the ``open`` map channel."""
    t = np.arange(0.0, max_length, 0.5 * cell)
    keep = t <= np.asarray(lengths, dtype=float)[:, None]
    i = np.floor((x + t * dirs[:, :1])[keep] / cell).astype(np.intp)
    j = np.floor((y + t * dirs[:, 1:2])[keep] / cell).astype(np.intp)
    inside = (i >= 0) & (i < n) & (j >= 0) & (j < n)
    return i[inside] * n + j[inside]  # no np.unique: it would double the cost


def border_change(new: list[int], covered: np.ndarray, reachable: list[bool], n: int) -> int:
    """How many cell edges the border between covered and uncovered reachable cells gains
    (negative: loses) when the cells ``new`` become covered (flat indices, 4-neighbours).

    ``covered`` already holds ``new``. An edge to an uncovered reachable neighbour joins the
    border; one to a neighbour covered before leaves it; one between two new cells was not
    border before and is not after. Unreachable cells never count.
    """
    fresh = set(new)
    change = 0
    for k in new:
        if not reachable[k]:
            continue
        i, j = divmod(k, n)
        for m, inside in ((k - n, i > 0), (k + n, i < n - 1), (k - 1, j > 0), (k + 1, j < n - 1)):
            if inside and reachable[m] and m not in fresh:
                change += -1 if covered[m] else 1
    return change


def count_border(covered: np.ndarray, reachable: np.ndarray) -> int:
    """The cell edges between covered and uncovered reachable cells of two (N, N) bool
    grids, counted directly (``CoverageGrid.border_edges`` keeps the same count as it goes)."""
    rows = (covered[1:] != covered[:-1]) & reachable[1:] & reachable[:-1]
    cols = (covered[:, 1:] != covered[:, :-1]) & reachable[:, 1:] & reachable[:, :-1]
    return int(rows.sum() + cols.sum())


class CoverageGrid:
    """Covered cells, visit counts and the coverage rate of the reachable free area.

    A visit is a cell entering the footprint: standing still adds none, so
    ``overlap = (swept - unique) / unique`` measures re-covering, not waiting.
    With ``track_border``, ``border_edges`` is ``count_border`` of the grid, kept from the
    newly covered cells (the total variation of the coverage on the reachable area; times
    the cell size, the border's length).
    """

    def __init__(self, reachable: np.ndarray, track_border: bool = False) -> None:
        self.n = reachable.shape[0]
        self.reachable = reachable.ravel().tolist()
        self.num_reachable = max(int(reachable.sum()), 1)
        self.covered = np.zeros(reachable.size, dtype=bool)
        self.visits = np.zeros(reachable.size, dtype=np.int32)
        self.swept = 0
        self.unique = 0
        self.covered_reachable = 0
        self._under: set[int] = set()
        self._open = np.flatnonzero(reachable.ravel())  # reachable, maybe not covered yet
        self._open_xy: np.ndarray | None = None  # their centres in cells, on first use
        self.tracks_border = track_border
        self.border_edges = 0

    def mark(self, cells: list[int]) -> list[int]:
        """Record the footprint ``cells`` of this step; return the cells covered for the first
        time."""
        now = set(cells)
        new = []
        for k in now - self._under:
            self.visits[k] += 1
            self.swept += 1
            if not self.covered[k]:
                self.covered[k] = True
                self.unique += 1
                self.covered_reachable += self.reachable[k]
                new.append(k)
        self._under = now
        if self.tracks_border and new:
            self.border_edges += border_change(new, self.covered, self.reachable, self.n)
        return new

    @property
    def coverage(self) -> float:
        """Fraction of the reachable free area covered, in [0, 1]."""
        return self.covered_reachable / self.num_reachable

    @property
    def overlap(self) -> float:
        """(swept - unique) / unique: 0 when no cell was ever entered twice."""
        return (self.swept - self.unique) / self.unique if self.unique else 0.0

    def nearest_uncovered(self, x: float, y: float, cell: float) -> float:
        """Distance from (x, y) to the centre of the nearest reachable cell not yet covered
        (0 when none is left), straight-line, in the units of ``cell``.

        Costs O(uncovered reachable cells): for reward shaping, not the default step."""
        if self._open_xy is None:
            self._open_xy = np.stack(np.divmod(self._open, self.n)) + 0.5
        keep = ~self.covered[self._open]
        if not keep.all():
            self._open, self._open_xy = self._open[keep], self._open_xy[:, keep]
        if self._open.size == 0:
            return 0.0
        d2 = (self._open_xy[0] - x / cell) ** 2 + (self._open_xy[1] - y / cell) ** 2
        return float(np.sqrt(d2.min())) * cell

    def covered_grid(self) -> np.ndarray:
        """(N, N) bool view of the covered cells."""
        return self.covered.reshape(self.n, self.n)


class MultiScaleMaps:
    """The robot's own maps at several scales, with egocentric crops for the observation.

    Level ``s`` averages s x s fine cells; each level is padded by half a crop so that a
    crop is one slice copy. Outside the arena reads as obstacle, inside as unknown (0):
    the designated area's boundary is part of the task, the obstacles in it are not.

    With ``open_map``, a third channel is 1 where a map cell holds any *open* fine cell
    (seen free by the ring, neither covered nor sensed as obstacle since): max-pooled, not
    averaged, so that a small island left uncovered stays visible at the coarse scales.
    ``track_open`` keeps the open cells without the channel (for ``nearest_open``).
    """

    def __init__(self, grid_size: int, scales: tuple[int, ...], crop: int,
                 cell_size: float, open_map: bool = False, track_open: bool = False) -> None:
        self.n, self.scales, self.crop, self.pad = grid_size, scales, crop, crop // 2 + 1
        self.open_map = open_map
        self.tracks_open = open_map or track_open
        self.levels = [self._empty_level(s) for s in scales]
        self.sensed = np.zeros(grid_size * grid_size, dtype=bool)
        cells = grid_size * grid_size if self.tracks_open else 0
        self._centres = (np.arange(grid_size) + 0.5) * cell_size  # metres, per index
        self.known = np.zeros(cells, dtype=bool)  # seen free, covered or hit: never opens
        self.open = np.zeros(cells, dtype=bool)
        self._open_counts = [np.zeros(level.shape[1:], np.int32) for level in self.levels
                             if open_map]
        offset = self.pad - crop // 2  # per level: map cell in metres, index offset,
        self._geometry = [(cell_size * s, offset, level.shape[1] - crop, level)  # last start
                          for s, level in zip(scales, self.levels)]

    def _empty_level(self, s: int) -> np.ndarray:
        m = -(-self.n // s)
        side = m + 2 * self.pad
        level = np.zeros((len(map_channels(self.open_map)), side, side), np.float32)
        inside = np.zeros((m * s,), np.float32)
        inside[: self.n] = 1.0
        frac = inside.reshape(m, s).mean(axis=1)  # share of each block inside the arena
        level[OBSTACLES] = 1.0
        level[OBSTACLES, self.pad:self.pad + m, self.pad:self.pad + m] = 1.0 - np.outer(frac, frac)
        return level

    def _add(self, channel: int, cells: list[int]) -> None:
        """Add newly marked fine cells (flat indices) to every level of ``channel``."""
        n, pad = self.n, self.pad
        for k in cells:
            i, j = divmod(k, n)
            for s, level in zip(self.scales, self.levels):
                level[channel, i // s + pad, j // s + pad] += 1.0 / (s * s)

    def cover(self, cells: list[int]) -> None:
        """Add newly covered fine cells: the coverage channel, and they are no longer open."""
        self._add(COVERAGE, cells)
        if self.tracks_open:
            self._close(cells)

    def add_obstacle_hits(self, cells: list[int]) -> None:
        """Mark ring-hit cells as sensed obstacles (each cell once)."""
        new = []
        for k in cells:
            if not self.sensed[k]:
                self.sensed[k] = True
                new.append(k)
        self._add(OBSTACLES, new)
        if self.tracks_open:
            self._close(new)

    def see_free(self, cells: np.ndarray) -> None:
        """Open the fine cells (flat indices, repeats allowed) the ring saw free, unless
        already known (nothing to do unless open cells are tracked)."""
        if not self.tracks_open:
            return
        cells = np.asarray(cells, dtype=np.intp)
        fresh = np.unique(cells[~self.known[cells]])
        if fresh.size:
            self.known[fresh] = True
            self.open[fresh] = True
            self._count(fresh.tolist(), 1)

    def _close(self, cells: list[int]) -> None:
        """The cells are known now (covered or an obstacle): close those that were open."""
        shut = [k for k in cells if self.open[k]]
        self.known[cells] = True
        self.open[shut] = False
        self._count(shut, -1)

    def _count(self, cells: list[int], delta: int) -> None:
        """Change the open-cell count of each map cell by ``delta`` per fine cell."""
        if not self.open_map:
            return
        n, pad = self.n, self.pad
        for k in cells:
            i, j = divmod(k, n)
            for s, level, count in zip(self.scales, self.levels, self._open_counts):
                a, b = i // s + pad, j // s + pad
                c = count[a, b] + delta
                count[a, b] = c
                level[OPEN, a, b] = 1.0 if c > 0 else 0.0

    def nearest_open(self, x: float, y: float, among: np.ndarray | None = None
                     ) -> tuple[float, float] | None:
        """Offset (dx, dy) in metres from (x, y) to the centre of the nearest open cell (of
        the (N, N) bool grid ``among``, when given), straight-line; None when there is none
        (or open cells are not tracked)."""
        idx = np.flatnonzero(self.open if among is None else among)
        if idx.size == 0:
            return None
        dx = self._centres[idx // self.n] - x
        dy = self._centres[idx % self.n] - y
        k = int(np.argmin(dx * dx + dy * dy))
        return float(dx[k]), float(dy[k])

    def crops(self, x: float, y: float, out: np.ndarray) -> None:
        """Write the crops centred on (x, y) into ``out`` of shape (levels, channels, S, S)."""
        crop = self.crop
        for k, (size, offset, limit, level) in enumerate(self._geometry):
            i = int(x / size) + offset  # conditionals, not min/max: this runs every step
            i = 0 if i < 0 else limit if i > limit else i
            j = int(y / size) + offset
            j = 0 if j < 0 else limit if j > limit else j
            out[k] = level[:, i:i + crop, j:j + crop]

    def sensed_grid(self) -> np.ndarray:
        """(N, N) bool view of the sensed obstacle cells."""
        return self.sensed.reshape(self.n, self.n)

    def open_grid(self) -> np.ndarray:
        """(N, N) bool view of the open cells (only while open cells are tracked)."""
        return self.open.reshape(self.n, self.n)
