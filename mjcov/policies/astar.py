"""Search on the tool grid: A*, nearest-goal Dijkstra and distance fields, plus turning a
node path into smoothed waypoints (A* with line-of-sight shortcuts, as BA*'s A*SPT).

Costs are in tool widths (1 per straight step, sqrt 2 per diagonal); edges come from the
ToolGrid's neighbour bits, so a path never cuts an obstacle corner.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable

import numpy as np

from mjcov.policies.grid import DIRS, ToolGrid

SQRT2 = math.sqrt(2.0)
"""Cost of a diagonal step in tool widths."""
STEP_COST = tuple(1.0 if k < 4 else SQRT2 for k in range(len(DIRS)))
"""Cost of a step along each direction of DIRS."""
SHORTCUT_SPAN = 12
"""Most path nodes one line-of-sight shortcut may skip (bounds the segment tests)."""
POCKET_LIMIT = 256
"""Nodes flooded from an A* goal first: a goal sealed in a smaller pocket (a box interior
seen from outside) is rejected without searching the whole reachable area."""


def _offsets(m: int) -> tuple[int, ...]:
    """Flat-index offsets of DIRS on an m x m grid."""
    return tuple(di * m + dj for di, dj in DIRS)


def _octile(a: int, b: int, m: int) -> float:
    """Octile distance between nodes a and b in tool widths (an admissible heuristic)."""
    dx, dy = abs(a // m - b // m), abs(a % m - b % m)
    return max(dx, dy) + (SQRT2 - 1.0) * min(dx, dy)


def _reconstruct(parent: dict[int, int], goal: int) -> list[int]:
    """The node path from the search's start to ``goal``."""
    path = [goal]
    while parent[path[-1]] != -1:
        path.append(parent[path[-1]])
    return path[::-1]


def _sealed(grid: ToolGrid, start: int, goal: int, ndir: int) -> bool:
    """True when flooding from ``goal`` ends within POCKET_LIMIT nodes without ``start``."""
    offs, bits = _offsets(grid.m), grid.bits
    seen, todo = {goal}, [goal]
    while todo:
        u = todo.pop()
        b = bits[u]
        for k in range(ndir):
            if b >> k & 1:
                v = u + offs[k]
                if v == start:
                    return False
                if v not in seen:
                    seen.add(v)
                    todo.append(v)
                    if len(seen) > POCKET_LIMIT:
                        return False
    return True


def astar(grid: ToolGrid, start: int, goal: int, diagonal: bool = True) -> list[int] | None:
    """Shortest node path from start to goal (both included), or None if unreachable."""
    m, bits, offs = grid.m, grid.bits, _offsets(grid.m)
    ndir = len(DIRS) if diagonal else 4
    if start != goal and _sealed(grid, start, goal, ndir):
        return None
    g = {start: 0.0}
    parent = {start: -1}
    heap = [(_octile(start, goal, m), start)]
    closed: set[int] = set()
    while heap:
        _, u = heapq.heappop(heap)
        if u == goal:
            return _reconstruct(parent, goal)
        if u in closed:
            continue
        closed.add(u)
        b, gu = bits[u], g[u]
        for k in range(ndir):
            if b >> k & 1:
                v, gv = u + offs[k], gu + STEP_COST[k]
                if gv < g.get(v, math.inf):
                    g[v], parent[v] = gv, u
                    heapq.heappush(heap, (gv + _octile(v, goal, m), v))
    return None


def nearest(grid: ToolGrid, start: int, is_goal: Callable[[int], bool],
            diagonal: bool = True) -> list[int] | None:
    """Path from start to the nearest node (by path cost) where ``is_goal`` holds, the
    start itself included; None when no reachable node qualifies."""
    offs, bits = _offsets(grid.m), grid.bits
    ndir = len(DIRS) if diagonal else 4
    dist = {start: 0.0}
    parent = {start: -1}
    heap = [(0.0, start)]
    done: set[int] = set()
    while heap:
        d, u = heapq.heappop(heap)
        if u in done:
            continue
        done.add(u)
        if is_goal(u):
            return _reconstruct(parent, u)
        b = bits[u]
        for k in range(ndir):
            if b >> k & 1:
                v, dv = u + offs[k], d + STEP_COST[k]
                if dv < dist.get(v, math.inf):
                    dist[v], parent[v] = dv, u
                    heapq.heappush(heap, (dv, v))
    return None


def distances(grid: ToolGrid, start: int, diagonal: bool = True,
              targets: set[int] | None = None, stop_after: int | None = None) -> np.ndarray:
    """(m*m,) path costs from ``start`` (inf where unreachable). With ``targets`` and
    ``stop_after``, stops once that many targets are settled (the rest may stay inf)."""
    offs, bits = _offsets(grid.m), grid.bits
    ndir = len(DIRS) if diagonal else 4
    out = np.full(grid.m * grid.m, np.inf)
    dist = {start: 0.0}
    heap = [(0.0, start)]
    settled = 0
    while heap:
        d, u = heapq.heappop(heap)
        if out[u] <= d:
            continue
        out[u] = d
        if targets is not None and u in targets:
            settled += 1
            if stop_after is not None and settled >= stop_after:
                break
        b = bits[u]
        for k in range(ndir):
            if b >> k & 1:
                v, dv = u + offs[k], d + STEP_COST[k]
                if dv < dist.get(v, math.inf):
                    dist[v] = dv
                    heapq.heappush(heap, (dv, v))
    return out


def adjacent(grid: ToolGrid, a: int, b: int, diagonal: bool = True) -> bool:
    """True when a usable edge joins nodes a and b."""
    offs = _offsets(grid.m)
    ndir = len(DIRS) if diagonal else 4
    bits = grid.bits[a]
    return any(bits >> k & 1 and a + offs[k] == b for k in range(ndir))


def shortcut(grid: ToolGrid, nodes: list[int]) -> list[int]:
    """Drop path nodes that a clear straight segment can skip (line-of-sight smoothing);
    the first and last nodes are kept."""
    if len(nodes) <= 2:
        return list(nodes)
    out = [nodes[0]]
    i = 0
    while i < len(nodes) - 1:
        far = nodes[i + 1:min(len(nodes), i + 1 + SHORTCUT_SPAN)]
        ok = grid.checker.segments_clear(np.tile(grid.wp[nodes[i]], (len(far), 1)), grid.wp[far])
        step = int(np.flatnonzero(ok)[-1]) + 1 if ok.any() else 1
        i += step
        out.append(nodes[i])
    return out
