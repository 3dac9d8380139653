"""Routes around the sensed obstacles on the robot's own map, for the route compass.

The straight compass points at the nearest open floor through any box in between, so a
policy that follows it drives into the box. A route goes around what the ring has
sensed: a wavefront (breadth first, 4-connected) grows from the robot's cell through
cells the chassis centre can be in, unknown floor counting as free, until it reaches an
open cell (seen free, not covered or sensed since); the compass then points at a
waypoint a few cells along the route back from there. Pure numpy, no physics: the env
calls :func:`offset` with its :class:`mjcov.coverage.MultiScaleMaps` grids. Unknown floor
includes the inside of a box whose face the ring has hit only sparsely: a route can pass
between hits more than 2 x clearance + 1 cells apart (4 at the defaults).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

AHEAD_M = 0.5
"""The waypoint lies this far along the route, in metres (or at its end, if nearer)."""


class RouteCells(NamedTuple):
    """The route's sizes in cells of the grid (:func:`cells_for`)."""

    clearance: int
    """Cells within this many cells (8-neighbourhood) of a sensed obstacle, or of the arena's
    edge, are blocked unless open: there the chassis centre cannot be. Around the robot's
    own cell, within this many cells, only sensed cells are blocked: a robot pressed against
    a box starts inside the band and must be able to leave it."""
    ahead: int
    """The waypoint lies this many steps along the route (or at its end)."""


class Route(NamedTuple):
    """A planned route, in cells of the (N0, N1) grid."""

    waypoint: tuple[int, int]
    """The cell the compass points at: ``ahead`` steps along the route, or its end."""
    target: tuple[int, int]
    """The open cell the route ends at."""
    length: int
    """Route length in cells (4-connected steps)."""
    beyond: int
    """Steps of the route beyond the waypoint (0 when the waypoint is the target)."""


def cells_for(radius: float, cell: float) -> RouteCells:
    """The clearance (the chassis radius in whole cells: 1 for 0.15 m on 0.1 m cells) and
    the look-ahead (AHEAD_M) in cells of size ``cell``."""
    return RouteCells(int(radius / cell + 1e-9), max(1, round(AHEAD_M / cell)))


def inflate(blocked: np.ndarray, cells: int) -> np.ndarray:
    """``blocked`` grown by ``cells`` in all 8 directions (a square dilation)."""
    out = blocked
    for _ in range(cells):
        rows = out.copy()
        rows[1:] |= out[:-1]
        rows[:-1] |= out[1:]
        out = rows.copy()
        out[:, 1:] |= rows[:, :-1]
        out[:, :-1] |= rows[:, 1:]
    return out.copy() if out is blocked else out


def passable(sensed: np.ndarray, open_cells: np.ndarray, start: tuple[int, int],
             clearance: int) -> np.ndarray:
    """Cells a route may use: ``clearance`` cells clear of the sensed obstacles and of the
    arena's edge, or open, or near the robot and not sensed (see RouteCells)."""
    (n0, n1), c = sensed.shape, clearance
    walled = np.ones((n0 + 2 * c, n1 + 2 * c), bool)  # beyond the edge: the arena's walls
    walled[c:c + n0, c:c + n1] = sensed
    free = ~inflate(walled, c)[c:c + n0, c:c + n1] | open_cells
    i, j = start
    near = (slice(max(i - c, 0), i + c + 1), slice(max(j - c, 0), j + c + 1))
    free[near] = ~sensed[near]
    return free


def _bits(grid: np.ndarray) -> int:
    """An (N0, N1) bool grid as one Python int: bit i * (N1 + 1) + j is cell (i, j), and
    the extra column of zeros stops a shift by one from wrapping into the next row."""
    padded = np.zeros((grid.shape[0], grid.shape[1] + 1), bool)
    padded[:, :-1] = grid
    return int.from_bytes(np.packbits(padded, bitorder="little").tobytes(), "little")


def wavefront(free: np.ndarray, start: tuple[int, int],
              targets: np.ndarray) -> tuple[list[int], int]:
    """Grow a 4-connected wave from ``start`` through ``free`` until it meets a target.

    Returns the waves as bit sets (see :func:`_bits`), wave k holding the cells k steps
    from the start, and the targets in the last wave (0 when the wave died out first: no
    target reachable). Whole grids per shift, as big-int bit operations: a wave step
    costs about a microsecond at grid 40, and grows with the grid's area (so a plan grows
    with route length x area: scripts/bench_route.py)."""
    row = free.shape[1] + 1
    wave = 1 << (start[0] * row + start[1])
    waves, goal, left = [wave], _bits(targets), _bits(free) & ~wave
    while not wave & goal and wave:
        wave = ((wave << 1) | (wave >> 1) | (wave << row) | (wave >> row)) & left
        left &= ~wave
        waves.append(wave)
    return waves, wave & goal


def _cells(bits: int, row: int) -> list[tuple[int, int]]:
    """The cells (i, j) of a bit set."""
    out, b = [], bits
    while b:
        low = b & -b
        out.append(divmod(low.bit_length() - 1, row))
        b ^= low
    return out


def trace_back(waves: list[int], target: tuple[int, int], start: tuple[int, int],
               row: int, ahead: int) -> tuple[int, int]:
    """The cell ``ahead`` steps from ``start`` on a shortest route to ``target`` (in the
    last wave): walking back from the target, each step goes to the neighbour in the wave
    before that lies nearest the start (so that the route hugs the straight line)."""
    (i, j), (si, sj) = target, start
    for k in range(len(waves) - 2, ahead - 1, -1):
        best = None
        for a, b in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)):
            if a >= 0 and b >= 0 and waves[k] >> (a * row + b) & 1:
                gap = (a - si) ** 2 + (b - sj) ** 2
                if best is None or gap < best[0]:
                    best = (gap, a, b)
        assert best is not None, "a wave cell always has a neighbour in the wave before"
        _, i, j = best
    return i, j


def plan(sensed: np.ndarray, open_cells: np.ndarray, start: tuple[int, int],
         cells: RouteCells, targets: np.ndarray | None = None) -> Route | None:
    """The route from ``start`` to the nearest reachable target cell (by route length; ties
    go to the one nearest in a straight line, then to the lowest (i, j)); to the nearest
    reachable open cell when no target is reachable; None when no open cell is.

    ``sensed``, ``open_cells`` and ``targets`` (the open cells when None) are (N0, N1) bool
    grids, ``start`` the robot's cell."""
    n0, n1 = sensed.shape
    if not (0 <= start[0] < n0 and 0 <= start[1] < n1):
        raise ValueError(f"start={start} lies outside the {n0} x {n1} grid")
    free = passable(sensed, open_cells, start, cells.clearance)
    waves, hit = wavefront(free, start, open_cells if targets is None else targets)
    if not hit and targets is not None:  # the targets are cut off: any open cell will do
        waves, hit = wavefront(free, start, open_cells)
    row = sensed.shape[1] + 1
    if not hit:
        return None
    target = min(_cells(hit, row), key=lambda c: ((c[0] - start[0]) ** 2
                                                  + (c[1] - start[1]) ** 2, c))
    length = len(waves) - 1
    waypoint = trace_back(waves, target, start, row, cells.ahead)
    return Route(waypoint, target, length, max(length - cells.ahead, 0))


def plan_at(sensed: np.ndarray, open_cells: np.ndarray, cell: float, x: float, y: float,
            cells: RouteCells, targets: np.ndarray | None = None) -> Route | None:
    """:func:`plan` from the point (x, y) in metres: from its cell, or from the nearest
    cell of the grid for a point outside it."""
    n0, n1 = sensed.shape
    start = (min(max(int(x / cell), 0), n0 - 1), min(max(int(y / cell), 0), n1 - 1))
    return plan(sensed, open_cells, start, cells, targets)


def reading(route: Route | None, cell: float, x: float, y: float
            ) -> tuple[float, float, float] | None:
    """What the route compass reads at (x, y) in metres for ``route``: the offset (dx, dy)
    to the waypoint's centre and the route's length in metres (straight to the waypoint,
    then one cell per step); None for no route."""
    if route is None:
        return None
    dx, dy = (route.waypoint[0] + 0.5) * cell - x, (route.waypoint[1] + 0.5) * cell - y
    return dx, dy, math.hypot(dx, dy) + route.beyond * cell


def offset(sensed: np.ndarray, open_cells: np.ndarray, cell: float, x: float, y: float,
           cells: RouteCells, targets: np.ndarray | None = None
           ) -> tuple[float, float, float] | None:
    """What the route compass reads at (x, y) in metres (:func:`reading` of
    :func:`plan_at`), or None when no open cell is reachable."""
    return reading(plan_at(sensed, open_cells, cell, x, y, cells, targets), cell, x, y)
