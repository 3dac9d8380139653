"""The cleanup phase every planner ends with: visit, nearest first, the tool cells that
still hold uncovered cells the disc can reach, each at the spot that covers most of them.

It mops up what the method's own pattern leaves (cells next to obstacles, points the
controller cut short); each tool cell gets at most CLEANUP_TRIES such visits.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from mjcov.policies.astar import nearest
from mjcov.policies.geometry import cover_counts
from mjcov.policies.grid import MapView, ToolGrid, block_any

if TYPE_CHECKING:
    from mjcov.policies.base import PlannerBase
    from mjcov.policies.follow import Target

CLEANUP_TRIES = 2
"""Cleanup visits per tool cell before its leftover cells are given up."""
SPOTS_TRIED = 8
"""Best-scoring spots per tool cell tested for a clear approach before giving up on it."""


def cleanup_target(planner: "PlannerBase", view: MapView) -> "Target | None":
    """The next cleanup visit for ``planner`` (the nearest tool cell by path cost with
    leftover cells that some reachable spot covers), or None when there is none."""
    from mjcov.policies.follow import Target  # follow imports this module
    g = planner.grid
    todo = ~view.covered & ~planner.obstacle_map
    residual = block_any(g, todo) & ~planner.exhausted & g.free
    found: list[tuple[int, int, tuple[float, float]]] = []

    def is_goal(u: int) -> bool:
        if not residual[u]:
            return False
        spot = cleanup_spot(g, u, todo)
        if spot is None:
            planner.exhausted[u] = True
            return False
        found.append((u, *spot))
        return True

    path = nearest(g, planner.node, is_goal)
    if path is None:
        return None
    u, via, pt = found[-1]
    planner.cleanup_tries[u] += 1
    planner.exhausted[u] |= planner.cleanup_tries[u] >= CLEANUP_TRIES
    return Target(node=u, point=pt, via=via, route=path if via == u else None)


def _vias(g: ToolGrid, u: int) -> list[int]:
    """Node ``u`` and its free 8-neighbours: where a cleanup spot may be driven from."""
    m = g.m
    i, j = divmod(u, m)
    near = [a * m + b for a in range(i - 1, i + 2) for b in range(j - 1, j + 2)
            if 0 <= a < m and 0 <= b < m and a * m + b != u]
    return [u] + [v for v in near if g.free[v]]


def cleanup_spot(g: ToolGrid, u: int, todo: np.ndarray) -> tuple[int, tuple[float, float]] | None:
    """(via node, spot): the fitting place covering most of ``u``'s ``todo`` cells (nearest
    its waypoint on ties) that a clear segment joins to a free node; None if none does."""
    pts = g.candidates(u)
    counts = cover_counts(pts, g.block_centres(u, todo), g.cover_radius)
    keep = counts > 0
    if not keep.any():
        return None
    pts, counts = pts[keep], counts[keep]
    order = np.lexsort((((pts - g.wp[u]) ** 2).sum(axis=1), -counts))
    vias = _vias(g, u)
    for k in order[:SPOTS_TRIED].tolist():
        ok = g.checker.segments_clear(g.wp[vias], np.tile(pts[k], (len(vias), 1)))
        if ok.any():
            return vias[int(np.argmax(ok))], (float(pts[k][0]), float(pts[k][1]))
    return None
