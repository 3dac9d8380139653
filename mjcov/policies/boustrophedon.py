"""BA* (Viet et al., 2013): online boustrophedon motions, and A* back to the nearest
backtracking point when a motion ends at a critical point.

A boustrophedon motion steps to the first of north, south, east, west that is free and
uncovered, which sweeps back-and-forth columns. When no neighbour qualifies, the
backtracking points are the covered cells on the corner of an uncovered region (BA*'s
mu(s) >= 1 test on the 8 neighbours); the robot drives to the nearest one by path cost
along an A* path smoothed by line of sight (A*SPT) and starts a new motion there.
"""

from __future__ import annotations

import numpy as np

from mjcov.policies.astar import nearest
from mjcov.policies.base import PlannerBase
from mjcov.policies.follow import LOOKAHEAD, Target
from mjcov.policies.grid import DIRS, MapView, ToolGrid

BM_ORDER = (1, 3, 0, 2)
"""Direction priority of a boustrophedon motion, as DIRS indices: N, S, E, W."""
_MU_TERMS = ((0, (1, 0), (1, -1)), (0, (1, 0), (1, 1)), (2, (-1, 0), (-1, -1)),
             (2, (-1, 0), (-1, 1)), (3, (0, -1), (-1, -1)), (3, (0, -1), (1, -1)))
"""BA*'s mu terms b(s1,s8), b(s1,s2), b(s5,s6), b(s5,s4), b(s7,s6), b(s7,s8): the DIRS
bit of the edge to s_i, the offset of s_i, and the offset of s_j."""


def backtracking_points(g: ToolGrid, todo: np.ndarray) -> np.ndarray:
    """(m*m,) covered free cells with mu(s) >= 1, where b(si, sj) = 1 when si is free and
    uncovered (and reachable by an edge) and sj is not; ``todo`` is free-and-uncovered.
    Where there are none, covered cells with an edge to an uncovered 4-neighbour."""
    m = g.m
    pad = np.zeros((m + 2, m + 2), dtype=bool)
    pad[1:-1, 1:-1] = todo.reshape(m, m)
    bits = g.bits_arr.reshape(m, m)

    def at(di: int, dj: int) -> np.ndarray:
        return pad[1 + di:1 + di + m, 1 + dj:1 + dj + m]

    mu = np.zeros((m, m), dtype=np.int64)
    for bit, (ai, aj), (bi, bj) in _MU_TERMS:
        mu += ((bits >> bit & 1) == 1) & at(ai, aj) & ~at(bi, bj)
    covered_free = g.free.reshape(m, m) & ~todo.reshape(m, m)
    points = covered_free & (mu >= 1)
    if not points.any():
        # mu assumes every free neighbour is reachable by an edge; where sensed obstacles
        # cut edges between free cells it can miss a region: fall back to any covered
        # cell with an edge to an uncovered 4-neighbour.
        for bit in range(4):
            di, dj = DIRS[bit]
            points |= covered_free & ((bits >> bit & 1) == 1) & at(di, dj)
    return points.ravel()


class BAStarPlanner(PlannerBase):
    """BA*: boustrophedon motions with A* backtracking, online on the tool grid."""

    name = "boustrophedon"
    known_map = False

    def _setup(self, view: MapView) -> None:
        """No backtracking point tried yet."""
        self.blacklist: set[int] = set()
        self.backtracked_to: int | None = None

    def _extend(self, view: MapView) -> bool:
        """The next boustrophedon stretch, else a backtrack; False when neither exists."""
        run = self._motion(view)
        if run:
            self.backtracked_to = None
            self.targets.extend(Target(n) for n in run)
            return True
        if self.backtracked_to is not None:
            self.blacklist.add(self.backtracked_to)
        path = self._backtrack(view)
        if path is None:
            return False
        self.backtracked_to = path[-1]
        self.targets.append(Target(path[-1], route=path, cover=False))
        return True

    def _motion(self, view: MapView) -> list[int]:
        """The next straight stretch of the boustrophedon motion from the current cell."""
        g, cur = self.grid, self.node
        run = [cur] if self.needs(cur, view) else []
        first = None
        while len(run) < LOOKAHEAD:
            d = next((d for d in BM_ORDER if g.bits[cur] >> d & 1
                      and (cur + DIRS[d][0] * g.m + DIRS[d][1]) not in run
                      and self.needs(cur + DIRS[d][0] * g.m + DIRS[d][1], view)), None)
            if d is None or (first is not None and d != first):
                break
            first = d
            cur += DIRS[d][0] * g.m + DIRS[d][1]
            run.append(cur)
        return run

    def _backtrack(self, view: MapView) -> list[int] | None:
        """Path to the nearest backtracking point, by path cost; None when there is none."""
        self.refresh_done(view)
        todo = self.grid.free & ~self.done
        bp = backtracking_points(self.grid, todo)
        for node in self.blacklist:
            bp[node] = False
        return nearest(self.grid, self.node, lambda u: bool(bp[u]))
