"""Routes around the sensed obstacles on the robot's own map, for the route compass.

The straight compass points at the nearest open floor through any box in between, so a
policy that follows it drives into the box. A route goes around what the ring has
sensed: a wavefront (breadth first, 4-connected) grows from the robot's cell through
cells the chassis fits in, unknown floor counting as free, until it reaches an open cell
(seen free, not covered or sensed since); the compass then points at a waypoint a few
cells along the route back from there. Pure numpy, no physics: the env calls
:func:`plan` with its :class:`mjcov.coverage.MultiScaleMaps` grids.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

AHEAD_CELLS = 5
"""The waypoint lies this many cells along the route (or at its end, if shorter)."""
CLEARANCE_CELLS = 1
"""Cells within this many cells (8-neighbourhood) of a sensed obstacle count as blocked,
unless they are open: the chassis radius is 1.5 cells, and a ring hit is a surface cell."""
START_SLACK = 2
"""Around the robot's cell, within this many cells, only the sensed cells themselves are
blocked: a robot pressed against a box starts inside the clearance band."""


class Route(NamedTuple):
    """A planned route, in cells of the (N, N) grid."""

    waypoint: tuple[int, int]
    """The cell the compass points at: AHEAD_CELLS along the route, or its end."""
    target: tuple[int, int]
    """The open cell the route ends at."""
    length: int
    """Route length in cells (4-connected steps)."""
    beyond: int
    """Steps of the route beyond the waypoint (0 when the waypoint is the target)."""


def inflate(blocked: np.ndarray, cells: int = CLEARANCE_CELLS) -> np.ndarray:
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


def passable(sensed: np.ndarray, open_cells: np.ndarray, start: tuple[int, int]) -> np.ndarray:
    """Cells a route may use: clear of the sensed obstacles by CLEARANCE_CELLS (open cells
    always, the robot's surroundings within START_SLACK unless sensed themselves)."""
    free = ~inflate(sensed) | open_cells
    i, j = start
    near = (slice(max(i - START_SLACK, 0), i + START_SLACK + 1),
            slice(max(j - START_SLACK, 0), j + START_SLACK + 1))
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
    costs about a microsecond at grid 40."""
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
               row: int, ahead: int = AHEAD_CELLS) -> tuple[int, int]:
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


def plan(sensed: np.ndarray, open_cells: np.ndarray, start: tuple[int, int]) -> Route | None:
    """The route from ``start`` to the nearest reachable open cell (by route length; ties
    go to the one nearest in a straight line), or None when no open cell is reachable.

    ``sensed`` and ``open_cells`` are (N, N) bool grids, ``start`` the robot's cell."""
    waves, hit = wavefront(passable(sensed, open_cells, start), start, open_cells)
    row = sensed.shape[1] + 1
    if not hit:
        return None
    target = min(_cells(hit, row), key=lambda c: ((c[0] - start[0]) ** 2
                                                  + (c[1] - start[1]) ** 2, c))
    length = len(waves) - 1
    waypoint = trace_back(waves, target, start, row)
    return Route(waypoint, target, length, max(length - AHEAD_CELLS, 0))


def offset(sensed: np.ndarray, open_cells: np.ndarray, cell: float, x: float,
           y: float) -> tuple[float, float, float] | None:
    """What the route compass reads at (x, y) in metres: the offset (dx, dy) to the
    waypoint's centre and the route's length in metres (straight to the waypoint, then
    one cell per step), or None when no open cell is reachable."""
    n0, n1 = sensed.shape
    start = (min(max(int(x / cell), 0), n0 - 1), min(max(int(y / cell), 0), n1 - 1))
    route = plan(sensed, open_cells, start)
    if route is None:
        return None
    dx, dy = (route.waypoint[0] + 0.5) * cell - x, (route.waypoint[1] + 0.5) * cell - y
    return dx, dy, float(np.hypot(dx, dy)) + route.beyond * cell
