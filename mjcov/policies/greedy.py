"""Greedy search (the paper's "Greedy Search"): always drive to the nearest tool cell that
still needs covering, i.e. the nearest point of the coverage frontier.

Ties among the four neighbours go to the one straight ahead, then left, right and back,
which keeps runs straight; farther cells are found by Dijkstra over the tool graph.
Only sensed obstacles are known; unknown cells count as free.
"""

from __future__ import annotations

import math

from mjcov.policies.astar import nearest
from mjcov.policies.base import PlannerBase
from mjcov.policies.follow import LOOKAHEAD, Target
from mjcov.policies.grid import DIRS, MapView

TURN_PREFERENCE = (0, 1, 3, 2)
"""Quarter turns tried for the next neighbour: straight, left, right, back."""


def heading_index(yaw: float) -> int:
    """The 4-connected direction (index into DIRS[:4]) closest to heading ``yaw``."""
    return int(round(yaw / (math.pi / 2))) % 4


class GreedyPlanner(PlannerBase):
    """Nearest-frontier greedy coverage on the tool grid, online."""

    name = "greedy"
    known_map = False

    def _setup(self, view: MapView) -> None:
        """Start heading the way the robot faces."""
        self.heading = heading_index(view.yaw)

    def _extend(self, view: MapView) -> bool:
        """The current cell, a straight run of neighbours, or the nearest needy cell."""
        g, cur = self.grid, self.node
        if self.needs(cur, view):
            self.targets.append(Target(cur))
            self.done[cur] = True
            return True
        for turn in TURN_PREFERENCE:
            d = (self.heading + turn) % 4
            run = self._straight_run(cur, d, view)
            if run:
                self.heading = d
                self.targets.extend(Target(n) for n in run)
                return True
        path = nearest(g, cur, lambda u: self.needs(u, view))
        if path is None:
            return False
        step = path[-1] - path[-2]
        for d in range(4):
            if DIRS[d][0] * g.m + DIRS[d][1] == step:
                self.heading = d
        self.targets.append(Target(path[-1], route=path))
        return True

    def _straight_run(self, cur: int, d: int, view: MapView) -> list[int]:
        """Cells needing coverage straight along direction ``d`` from ``cur`` (the choices
        greedy would make one by one, since straight ahead is preferred)."""
        g, run = self.grid, []
        off = DIRS[d][0] * g.m + DIRS[d][1]
        while len(run) < LOOKAHEAD and g.bits[cur] >> d & 1 and self.needs(cur + off, view):
            cur += off
            run.append(cur)
        return run
