"""The common planner interface and the machinery every planner shares.

A planner keeps a queue of coverage targets (tool cells, chosen by its algorithm) and a
short path of concrete points to the next ones (A* routes where they are not adjacent).
``next_waypoint`` is called every control step: it syncs with new sensing, advances past
reached points, gives up on a point the robot stops approaching, and returns the end of
the current straight run. When the algorithm has nothing left, a shared cleanup phase
visits the nearest tool cells that still hold uncovered cells the disc can reach.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Protocol

import numpy as np

from mjcov.policies.cleanup import cleanup_target
from mjcov.policies.follow import ARRIVE_FRAC, PASS_FRAC, TRANSIT, Follower, Item, Target
from mjcov.policies.geometry import ONLINE_CLEARANCE, ROBOT_RADIUS
from mjcov.policies.grid import MapView, ToolGrid, block_any

REFILL_FACTOR = 4
"""Refill attempts per call allowed per tool cell (a guard against a non-terminating loop)."""


class Planner(Protocol):
    """What the waypoint-tracking controller drives."""

    name: str
    known_map: bool

    def reset(self, view: MapView) -> None:
        """Start a new episode from the first view."""

    def next_waypoint(self, view: MapView) -> tuple[float, float] | None:
        """The point (metres) to drive to next; None when the planner considers coverage done."""


class PlannerBase(Follower):
    """Shared follower, sensing sync, lazy coverage bookkeeping and cleanup phase.

    Subclasses set ``name``/``known_map`` and implement ``_setup`` and ``_extend`` (append
    Targets; return False when their method has nothing left to visit).
    """

    name = "base"
    known_map = False

    def __init__(self, radius: float = ROBOT_RADIUS, cleanup: bool = True,
                 arrive_frac: float = ARRIVE_FRAC, pass_frac: float = PASS_FRAC) -> None:
        self.radius, self.cleanup = radius, cleanup
        self.arrive_frac, self.pass_frac = arrive_frac, pass_frac

    # ---- hooks ------------------------------------------------------------------------
    def _inflation(self, view: MapView) -> float:
        """Distance kept from obstacle squares; sensed squares contain the hit face."""
        return self.radius + ONLINE_CLEARANCE

    def _wall(self, view: MapView) -> float:
        """Distance kept from the walls, which are known exactly."""
        return self.radius + ONLINE_CLEARANCE

    def _obstacles(self, view: MapView) -> np.ndarray:
        """The obstacle map this planner may use."""
        return view.sensed_obstacles

    def _setup(self, view: MapView) -> None:
        """Algorithm state for a new episode."""

    def _extend(self, view: MapView) -> bool:
        """Append targets; False when the method is finished."""
        return False

    def _on_arrive(self, node: int) -> None:
        """Called when a coverage visit to ``node`` is reached."""

    # ---- interface --------------------------------------------------------------------
    def reset(self, view: MapView) -> None:
        """Build the tool grid from what may be known and start the algorithm."""
        self.grid = g = ToolGrid(view.grid_size, view.cell_size, self._inflation(view),
                                 self._wall(view), self.radius)
        self.obstacle_map = np.asarray(self._obstacles(view), dtype=bool)
        g.set_obstacles(self.obstacle_map)
        cells = g.m * g.m
        self.visited = np.zeros(cells, dtype=bool)
        self.done = np.zeros(cells, dtype=bool)
        self.cleanup_tries = np.zeros(cells, dtype=np.int64)
        self.exhausted = np.zeros(cells, dtype=bool)
        self.touch_ups = np.zeros(cells, dtype=np.int64)
        self._todo_buffer = np.zeros((g.n, g.n), dtype=bool)
        self.targets: deque[Target] = deque()
        self.path: deque[Item] = deque()
        self.node = g.nearest_node(view.x, view.y)
        self.in_cleanup, self.finished = False, self.node is None
        self.last_point = self.position = (view.x, view.y)
        self.last_kind = TRANSIT
        self.arrive_tol = self.arrive_frac * g.tool_width
        self.pass_tol = self.pass_frac * g.tool_width
        self._run_end = 0
        self._stuck_goal, self._stuck_best, self._stuck_count = None, math.inf, 0
        if not self.finished:
            self._setup(view)

    def next_waypoint(self, view: MapView) -> tuple[float, float] | None:
        """The end of the current straight run of the plan; None once coverage is done."""
        if self.finished:
            return None
        self.position = (view.x, view.y)
        self._sync(view)
        self._advance(view)
        self._check_stuck(view.x, view.y)
        for _ in range(REFILL_FACTOR * self.grid.m * self.grid.m + 16):
            if self.path:
                self._back_off(view.x, view.y)
                return self._lookahead()
            if not self.targets and not self._refill(view):
                break
            self._expand()
        self.finished = True
        return None

    # ---- planning ---------------------------------------------------------------------
    def _refill(self, view: MapView) -> bool:
        """Ask the algorithm for more targets, then the cleanup phase."""
        if self.node is None:
            return False
        if not self.in_cleanup:
            if self._extend(view):
                return True
            self.in_cleanup = True
        if not self.cleanup:
            return False
        t = cleanup_target(self, view)
        if t is not None:
            self.targets.append(t)
        return t is not None

    def _sync(self, view: MapView) -> None:
        """Follow new sensing: update the tool grid and re-route what it touched."""
        self.obstacle_map = np.asarray(self._obstacles(view), dtype=bool)
        changed = self.grid.set_obstacles(self.obstacle_map)
        if changed is None:
            return
        flat = changed.ravel()
        if self.node is None or not self.grid.free[self.node]:
            self.node = self.grid.nearest_node(view.x, view.y)
        if any(flat[item[2]] for item in self.path) or not self._run_clear(view.x, view.y):
            self._replan_path()

    # ---- coverage bookkeeping ---------------------------------------------------------
    def needs(self, node: int, view: MapView) -> bool:
        """True when ``node`` is free, unvisited and some cell of its block is uncovered."""
        if self.done[node] or not self.grid.free[node]:
            return False
        sx, sy = self.grid.block(node)
        if (view.covered[sx, sy] | self.obstacle_map[sx, sy]).all():
            self.done[node] = True
            return False
        return True

    def refresh_done(self, view: MapView) -> None:
        """Bulk version of ``needs``' coverage test for every tool cell at once."""
        todo = ~(view.covered | self.obstacle_map)
        self.done |= ~block_any(self.grid, todo)
