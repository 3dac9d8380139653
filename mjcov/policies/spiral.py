"""Spiral-STC (Gabriely & Rimon), online, with obstacle handling.

The tool grid is grouped into 2 x 2 mega-cells. The robot grows a spanning tree of
mega-cells while it circumnavigates it counter-clockwise in tool cells: in each tool cell
it first looks across the mega-cell side on its right; a tree edge, or a new admissible
mega-cell (which joins the tree), takes it across, else it moves on around its own
mega-cell. The walk ends back at the starting tool cell, having circled every tree edge.

Obstacle handling: a mega-cell is admissible when any of its tool cells is free (not
only when all are, as in plain STC); the walk passes blocked tool cells virtually and the
robot reaches the next free one by A*, so partly blocked mega-cells are still covered.
"""

from __future__ import annotations

from mjcov.policies.base import PlannerBase
from mjcov.policies.follow import LOOKAHEAD, Target
from mjcov.policies.grid import DIRS, MapView

E, N, W, S = 0, 1, 2, 3
"""4-connected direction indices into DIRS."""
AROUND = {(0, 0): E, (1, 0): N, (1, 1): W, (0, 1): S}
"""Counter-clockwise move inside a mega-cell, by quadrant (i % 2, j % 2)."""
ACROSS = {(0, 0): S, (1, 0): E, (1, 1): N, (0, 1): W}
"""The mega-cell side on the robot's right, looked across first, by quadrant."""
WALK_STEPS_PER_MEGA = 8
"""Bound on the walk's length per mega-cell: circling a spanning tree takes 4 tool-cell
moves per mega-cell, so the bound only guards against a walk that cannot close."""


class SpiralPlanner(PlannerBase):
    """Online Spiral-STC on the tool grid."""

    name = "spiral"
    known_map = False

    def _setup(self, view: MapView) -> None:
        """The tree starts as the robot's mega-cell; the walk at its tool cell."""
        self.mega = -(-self.grid.m // 2)
        self.old = {self._mega_of(divmod(self.node, self.grid.m))}
        self.tree: set[tuple[tuple[int, int], tuple[int, int]]] = set()
        self.start = self.cursor = divmod(self.node, self.grid.m)
        self.walk_started = self.walk_done = False
        self.steps_left = WALK_STEPS_PER_MEGA * self.mega * self.mega

    def _mega_of(self, cell: tuple[int, int]) -> tuple[int, int]:
        """The mega-cell holding tool cell ``cell``."""
        return cell[0] // 2, cell[1] // 2

    def _admissible(self, mega: tuple[int, int]) -> bool:
        """A new mega-cell inside the grid with at least one free tool cell."""
        a, b = mega
        if not (0 <= a < self.mega and 0 <= b < self.mega) or mega in self.old:
            return False
        m = self.grid.m
        return any(self.grid.free[i * m + j] for i in (2 * a, 2 * a + 1)
                   for j in (2 * b, 2 * b + 1) if i < m and j < m)

    def _step(self, cell: tuple[int, int]) -> tuple[int, int]:
        """One move of the circumnavigation from tool cell ``cell`` (growing the tree)."""
        quad = (cell[0] % 2, cell[1] % 2)
        here = self._mega_of(cell)
        di, dj = DIRS[ACROSS[quad]]
        there = (here[0] + di, here[1] + dj)
        if (here, there) in self.tree or self._admissible(there):
            if (here, there) not in self.tree:
                self.tree |= {(here, there), (there, here)}
                self.old.add(there)
            return cell[0] + di, cell[1] + dj
        di, dj = DIRS[AROUND[quad]]
        return cell[0] + di, cell[1] + dj

    def _emit(self, cell: tuple[int, int]) -> bool:
        """Queue a visit to ``cell`` if it is a free tool cell."""
        i, j = cell
        m = self.grid.m
        if 0 <= i < m and 0 <= j < m and self.grid.free[i * m + j]:
            self.targets.append(Target(i * m + j))
            return True
        return False

    def _extend(self, view: MapView) -> bool:
        """Walk on, queueing up to LOOKAHEAD free tool cells; False once back at the start."""
        added = 0
        if not self.walk_started:
            self.walk_started = True
            added += self._emit(self.cursor)
        while added < LOOKAHEAD and not self.walk_done:
            self.cursor = self._step(self.cursor)
            self.steps_left -= 1
            if self.cursor == self.start or self.steps_left <= 0:
                self.walk_done = True
            else:
                added += self._emit(self.cursor)
        return added > 0
