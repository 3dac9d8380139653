"""Random arenas with box obstacles, as in the paper: pure numpy, seeded, no physics.

A layout is a walled square of ``grid_size`` x ``grid_size`` cells with axis-aligned boxes
that keep a clearance from each other and from the walls of at least the robot's diameter
plus a margin, so no passage is ever blocked. Grids are indexed ``[ix, iy]``; cell
``(ix, iy)`` has its centre at ``((ix + 0.5) * cell, (iy + 0.5) * cell)``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from mjcov.config import WorldConfig

MAX_TRIES_PER_BOX = 400
"""Rejected candidate positions in a row before a placement attempt gives up."""
MAX_RESTARTS = 20
"""Placement attempts from scratch before the parameters are declared impossible."""
START_MARGIN = 0.02
"""Extra clearance in metres around the robot's disc at the start pose."""
FACING_SPREAD = np.pi / 4
"""A start beside an obstacle faces it to within this many radians either way."""


@dataclass(frozen=True)
class Layout:
    """One generated world: the boxes, the start pose and the grids derived from them."""

    config: WorldConfig
    """The parameters it was generated from."""
    robot_radius: float
    """Radius of the robot's footprint disc in metres."""
    boxes: np.ndarray
    """(n, 4) float64 rows ``cx, cy, hx, hy``: box centres and half-sides in metres."""
    start: tuple[float, float, float]
    """Start pose ``x, y, yaw`` in metres and radians."""
    occupancy: np.ndarray
    """(N, N) bool: cells whose centre lies inside a box (the true obstacle map)."""
    cfree: np.ndarray
    """(N, N) bool: cells whose centre can hold the robot's centre without touching anything."""
    reachable: np.ndarray
    """(N, N) bool: cells the robot's footprint can sweep from the start pose."""

    @property
    def reachable_area(self) -> float:
        """Reachable free area in square metres: the coverage rate's denominator."""
        return float(self.reachable.sum()) * self.config.cell_size**2


def clearance(config: WorldConfig, robot_radius: float) -> float:
    """Minimum gap between boxes, and from the walls, in metres.

    The robot's diameter plus the margin, and at least two cells beyond the diameter so
    that every gap holds a connected band of cell centres on the grid.
    """
    return 2.0 * robot_radius + max(config.clearance_margin, 2.0 * config.cell_size)


def generate(config: WorldConfig, robot_radius: float, seed: int) -> Layout:
    """Generate the layout for ``seed``; ValueError where the parameters make it impossible."""
    rng = np.random.default_rng(seed)
    boxes = place_boxes(config, robot_radius, rng)
    occupancy = box_cells(boxes, config.grid_size, config.cell_size, inflate=0.0)
    cfree = free_centres(boxes, config, robot_radius)
    start_ok = free_centres(boxes, config, robot_radius + START_MARGIN)
    candidates = np.flatnonzero(start_ok)
    if candidates.size == 0:
        raise ValueError(f"grid_size={config.grid_size} leaves no room for the robot "
                         f"(radius {robot_radius} m); raise grid_size or cell_size")
    ix, iy = np.unravel_index(rng.choice(candidates), cfree.shape)
    c = config.cell_size
    start = (float((ix + 0.5) * c), float((iy + 0.5) * c), float(rng.uniform(-np.pi, np.pi)))
    reachable = reachable_from(cfree, ix, iy, robot_radius / c)
    return Layout(config, robot_radius, boxes, start, occupancy, cfree, reachable)


def start_beside_obstacle(layout: Layout, rng: np.random.Generator) -> Layout:
    """The same world with the robot started beside a box or wall, facing it.

    A recovery curriculum for training: the start cell is one where the start pose fits
    but a neighbour's does not (within about 1.5 cells of the clearance), and the heading
    points at the nearest point of the nearest box or wall, give or take FACING_SPREAD,
    so the robot must back off or turn before it can cover much. ``reachable`` is
    recomputed from the new start.
    """
    config, radius = layout.config, layout.robot_radius
    start_ok = free_centres(layout.boxes, config, radius + START_MARGIN)
    n = config.grid_size
    padded = np.pad(start_ok, 1, constant_values=False)
    rim = start_ok & ~np.stack([padded[1 + dx:n + 1 + dx, 1 + dy:n + 1 + dy]
                                for dx in (-1, 0, 1) for dy in (-1, 0, 1)]).all(axis=0)
    assert rim.any(), "a non-empty start_ok always has a rim"  # generate() checked that
    ix, iy = np.unravel_index(rng.choice(np.flatnonzero(rim)), rim.shape)
    c = config.cell_size
    x, y = (ix + 0.5) * c, (iy + 0.5) * c
    px, py = nearest_obstacle_point(layout.boxes, config.arena_side, x, y)
    yaw = float(np.arctan2(py - y, px - x) + rng.uniform(-FACING_SPREAD, FACING_SPREAD))
    yaw = float((yaw + np.pi) % (2 * np.pi) - np.pi)
    return replace(layout, start=(float(x), float(y), yaw),
                   reachable=reachable_from(layout.cfree, ix, iy, radius / c))


def nearest_obstacle_point(boxes: np.ndarray, side: float, x: float,
                           y: float) -> tuple[float, float]:
    """The point of a box's outline or of the arena's wall nearest to (x, y), in metres."""
    points = [(0.0, y), (side, y), (x, 0.0), (x, side)]  # the four walls
    points += [(float(np.clip(x, cx - hx, cx + hx)), float(np.clip(y, cy - hy, cy + hy)))
               for cx, cy, hx, hy in boxes]
    gaps = [(px - x) ** 2 + (py - y) ** 2 for px, py in points]
    return points[int(np.argmin(gaps))]


def reachable_from(cfree: np.ndarray, ix: int, iy: int, radius_cells: float) -> np.ndarray:
    """Cells the footprint sweeps from cell (ix, iy): its component of ``cfree``, dilated."""
    labels = component_labels(cfree)
    return dilate_disc(labels == labels[ix, iy], radius_cells)


def place_boxes(config: WorldConfig, robot_radius: float, rng: np.random.Generator) -> np.ndarray:
    """Rejection-sample ``config.obstacle_count`` boxes that keep the clearance.

    Sequential placement can paint itself into a corner, so it restarts a bounded number
    of times before it declares the parameters impossible.
    """
    n, side = config.obstacle_count, config.arena_side
    gap = clearance(config, robot_radius)
    if n and 2 * (config.obstacle_size_min / 2 + gap) > side:
        raise ValueError(f"grid_size={config.grid_size} ({side:.2f} m) is too small for one box "
                         f"of obstacle_size_min={config.obstacle_size_min} with {gap:.2f} m "
                         f"clearance; lower num_obstacles or raise grid_size")
    most = 0
    for _ in range(MAX_RESTARTS):
        boxes = _place_sequentially(config, gap, rng)
        if len(boxes) == n:
            return boxes
        most = max(most, len(boxes))
    raise ValueError(f"num_obstacles={n} cannot be placed with {gap:.2f} m clearance in a "
                     f"{side:.2f} m arena (at most {most} fit in {MAX_RESTARTS} tries); lower "
                     f"num_obstacles or obstacle_size_max, or raise grid_size")


def _place_sequentially(config: WorldConfig, gap: float, rng: np.random.Generator) -> np.ndarray:
    """Place boxes one by one; stop early (returning fewer) when one will not fit."""
    n, side = config.obstacle_count, config.arena_side
    lo, hi = config.obstacle_size_min / 2, config.obstacle_size_max / 2
    boxes = np.zeros((n, 4))
    placed, misses = 0, 0
    while placed < n and misses < MAX_TRIES_PER_BOX:
        hx, hy = rng.uniform(lo, hi, size=2)
        room_x, room_y = side - 2 * (gap + hx), side - 2 * (gap + hy)
        cx, cy = (gap + hx + rng.uniform(0, max(room_x, 0)),
                  gap + hy + rng.uniform(0, max(room_y, 0)))
        if room_x < 0 or room_y < 0 or (
                placed and box_distance(boxes[:placed], cx, cy, hx, hy).min() < gap):
            misses += 1
            continue
        boxes[placed] = cx, cy, hx, hy
        placed, misses = placed + 1, 0
    return boxes[:placed]


def box_distance(boxes: np.ndarray, cx: float, cy: float, hx: float, hy: float) -> np.ndarray:
    """Euclidean gap between each of ``boxes`` and one axis-aligned box (0 when they overlap)."""
    dx = np.maximum(np.abs(boxes[:, 0] - cx) - boxes[:, 2] - hx, 0.0)
    dy = np.maximum(np.abs(boxes[:, 1] - cy) - boxes[:, 3] - hy, 0.0)
    return np.hypot(dx, dy)


def box_cells(boxes: np.ndarray, grid_size: int, cell: float, inflate: float) -> np.ndarray:
    """(N, N) bool: cells whose centre lies within ``inflate`` metres of (or inside) a box."""
    grid = np.zeros((grid_size, grid_size), dtype=bool)
    centres = (np.arange(grid_size) + 0.5) * cell
    for cx, cy, hx, hy in boxes:
        i0, i1 = _index_span(cx - hx - inflate, cx + hx + inflate, cell, grid_size)
        j0, j1 = _index_span(cy - hy - inflate, cy + hy + inflate, cell, grid_size)
        dx = np.maximum(np.abs(centres[i0:i1] - cx) - hx, 0.0)
        dy = np.maximum(np.abs(centres[j0:j1] - cy) - hy, 0.0)
        grid[i0:i1, j0:j1] |= dx[:, None] ** 2 + dy[None, :] ** 2 <= inflate**2
    return grid


def _index_span(lo: float, hi: float, cell: float, n: int) -> tuple[int, int]:
    """Indices [i0, i1) of the cells whose centres may lie in [lo, hi]."""
    return max(int(np.floor(lo / cell - 0.5)), 0), min(int(np.ceil(hi / cell + 0.5)), n)


def free_centres(boxes: np.ndarray, config: WorldConfig, radius: float) -> np.ndarray:
    """(N, N) bool: cell centres at least ``radius`` from every box and wall."""
    n, c = config.grid_size, config.cell_size
    centres = (np.arange(n) + 0.5) * c
    inside = (centres >= radius) & (centres <= config.arena_side - radius)
    free = inside[:, None] & inside[None, :]
    return free & ~box_cells(boxes, n, c, inflate=radius)


def dilate_disc(mask: np.ndarray, radius_cells: float) -> np.ndarray:
    """Cells whose centre lies within ``radius_cells`` of a True cell's centre."""
    out = mask.copy()
    r = int(np.floor(radius_cells))
    n0, n1 = mask.shape
    for dx in range(-r, r + 1):
        for dy in range(-r, r + 1):
            if (dx or dy) and dx * dx + dy * dy <= radius_cells**2 + 1e-9:
                src = mask[max(-dx, 0):n0 - max(dx, 0), max(-dy, 0):n1 - max(dy, 0)]
                out[max(dx, 0):n0 - max(-dx, 0), max(dy, 0):n1 - max(-dy, 0)] |= src
    return out


def component_labels(mask: np.ndarray) -> np.ndarray:
    """4-connected component labels of ``mask`` (0 where False), by row runs and union-find.

    Each row's runs of True cells are nodes; runs in neighbouring rows that share a column
    are joined. Cost grows with the number of runs, not of cells, so grid 500 is cheap.
    """
    runs: list[tuple[int, int, int]] = []  # (row, start, stop)
    row_first: list[int] = []
    for i, row in enumerate(mask):
        edges = np.flatnonzero(np.diff(np.concatenate(([0], row.view(np.int8), [0]))))
        row_first.append(len(runs))
        runs += [(i, int(a), int(b)) for a, b in zip(edges[::2], edges[1::2])]
    row_first.append(len(runs))
    parent = list(range(len(runs)))

    def find(k: int) -> int:
        while parent[k] != k:
            parent[k] = parent[parent[k]]
            k = parent[k]
        return k

    for i in range(1, mask.shape[0]):
        p, p_end = row_first[i - 1], row_first[i]
        for k in range(row_first[i], row_first[i + 1]):
            _, a, b = runs[k]
            while p < p_end and runs[p][2] <= a:  # previous-row runs ending before this one
                p += 1
            q = p
            while q < p_end and runs[q][1] < b:  # every overlapping run
                parent[find(k)] = find(q)
                q += 1
    labels = np.zeros(mask.shape, dtype=np.int32)
    for k, (i, a, b) in enumerate(runs):
        labels[i, a:b] = find(k) + 1
    return labels
