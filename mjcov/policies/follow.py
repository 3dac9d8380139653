"""Following a plan: the concrete path of points to the next coverage targets.

The algorithms queue Targets (tool cells to visit, or cleanup spots); the follower turns
them into points (direct when adjacent or in plain view, else A* with line-of-sight
shortcuts), merges straight runs into one waypoint, pops points as the robot reaches them,
backs off when late sensing leaves the robot too close to an obstacle, and gives up on a
point the robot stops getting closer to.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from mjcov.policies.astar import adjacent, astar, shortcut
from mjcov.policies.cleanup import cleanup_spot
from mjcov.policies.geometry import NUDGE, escape_point, same_direction
from mjcov.policies.grid import MapView, ToolGrid

ARRIVE_FRAC = 0.1
"""Tool widths within which a coverage point at a turn counts as reached."""
PASS_FRAC = 0.5
"""Tool widths within which a point the robot drives through (mid-run, transit) counts."""
TIGHT_FRAC = 0.25
"""Fraction of arrive_tol within which a turn point counts as reached whatever comes next."""
TOUCH_UPS = 2
"""Extra spots at most per tool cell right after visiting it next to an obstacle."""
DIRECT_SPAN = 3.0
"""Tool widths within which a spot is driven to straight when the segment is clear."""
LOOKAHEAD = 16
"""Most points held in the concrete path, and merged into one straight run."""
STUCK_STEPS = 50
"""Control steps without getting closer to the current point before it is abandoned."""
STUCK_PROGRESS = 0.02
"""Metres the distance to the current point must shrink by to count as progress."""


@dataclass
class Target:
    """A visit the algorithm asks for: tool cell ``node``, at its waypoint or at ``point``
    (reached through node ``via``); ``route`` is a node path already found to it."""

    node: int
    point: tuple[float, float] | None = None
    via: int | None = None
    route: list[int] | None = None
    cover: bool = True


Item = tuple[float, float, int, int]
"""One concrete path point: x, y, its tool node, and its kind (one of the four below)."""
TRANSIT, COVER, SPOT, ESCAPE = 0, 1, 2, 3
"""Item kinds: a point passed through, a visit at a node's waypoint, a visit elsewhere,
and a point to back off to from an obstacle sensed too late."""


class Follower:
    """Mixin of PlannerBase: the path-following half of a planner.

    Expects ``grid``, ``path``, ``targets``, ``node``, ``last_point``, ``last_kind``,
    ``position``, ``obstacle_map``, the tolerances and the bookkeeping arrays set by
    PlannerBase.reset, and ``_on_arrive``.
    """

    grid: ToolGrid
    path: deque[Item]
    targets: deque[Target]

    def _lookahead(self) -> tuple[float, float]:
        """Merge the straight run at the head of the path; return its last point."""
        path = self.path
        dx, dy = path[0][0] - self.last_point[0], path[0][1] - self.last_point[1]
        end = 0
        while end + 1 < len(path):
            a, b = path[end], path[end + 1]
            if not same_direction(dx, dy, b[0] - a[0], b[1] - a[1]):
                break
            end += 1
        self._run_end = end
        return path[end][0], path[end][1]

    def _advance(self, view: MapView) -> None:
        """Pop the points of the current run up to the farthest one the robot has reached.

        Points inside a straight run count within pass_tol; the run's end (a turn) within
        arrive_tol, and only once the next leg from where the robot really is is clear
        (or the robot is within TIGHT_FRAC of it), so cutting a corner cannot clip one.
        """
        path, x, y = self.path, view.x, view.y
        end = min(self._run_end, len(path) - 1)
        hit = -1
        for i in range(end):
            if math.hypot(path[i][0] - x, path[i][1] - y) <= self.pass_tol:
                hit = i
        d = math.hypot(path[end][0] - x, path[end][1] - y) if path else math.inf
        if d <= self.arrive_tol and (d <= TIGHT_FRAC * self.arrive_tol or end + 1 >= len(path)
                                     or self.grid.checker.segment_clear((x, y), path[end + 1][:2])):
            hit = end
        for _ in range(hit + 1):
            self._pop()
        if hit >= 0:
            self._touch_up(view)

    def _touch_up(self, view: MapView) -> None:
        """At a turn next to an obstacle, first cover what the block still lacks from the
        spot that covers most of it (cheaper now than in the cleanup phase)."""
        g, node = self.grid, self.node
        if (node is None or g.at_nominal[node] or self.last_kind not in (COVER, SPOT)
                or self.touch_ups[node] >= TOUCH_UPS):
            return
        sx, sy = g.block(node)
        todo = self._todo_buffer  # all False outside this call
        todo[sx, sy] = ~view.covered[sx, sy] & ~self.obstacle_map[sx, sy]
        spot = cleanup_spot(g, node, todo) if todo[sx, sy].any() else None
        todo[sx, sy] = False
        if spot is not None and g.checker.segment_clear(self.last_point, spot[1]):
            self.touch_ups[node] += 1
            self.path.appendleft((spot[1][0], spot[1][1], node, SPOT))

    def _back_off(self, x: float, y: float) -> None:
        """If the robot stands too close to an obstacle for its next leg to be clear (late
        sensing), first send it to a nearby point from which that leg is clear."""
        chk = self.grid.checker
        head = self.path[0]
        if (head[3] == ESCAPE or chk.fits(np.array((x, y)))[0]
                or chk.segment_clear((x, y), head[:2])):
            return
        p = escape_point(chk, (x, y), head[:2], self.grid.tool_width)
        if p is not None:
            self.path.appendleft((p[0], p[1], head[2], ESCAPE))

    def _pop(self) -> None:
        """Remove the head point, recording a coverage visit."""
        px, py, node, kind = self.path.popleft()
        self.node, self.last_point, self.last_kind = node, (px, py), kind
        if kind in (COVER, SPOT):
            self.visited[node] = self.done[node] = True
            self._on_arrive(node)

    def _check_stuck(self, x: float, y: float) -> None:
        """Abandon the current run when the robot stops getting closer to its end."""
        if not self.path:
            return
        end = min(self._run_end, len(self.path) - 1)
        goal = (round(self.path[end][0], 6), round(self.path[end][1], 6))
        d = math.hypot(goal[0] - x, goal[1] - y)
        if goal != self._stuck_goal:
            self._stuck_goal, self._stuck_best, self._stuck_count = goal, d, 0
        elif d < self._stuck_best - STUCK_PROGRESS:
            self._stuck_best, self._stuck_count = d, 0
        else:
            self._stuck_count += 1
        if self._stuck_count >= STUCK_STEPS:
            for _ in range(end + 1):
                self._pop()
            self.last_point = (x, y)
            self.node = self.grid.nearest_node(x, y)
            self._stuck_goal = None
            self._replan_path()

    def _expand(self) -> None:
        """Turn queued targets into concrete path points, up to LOOKAHEAD of them."""
        while self.targets and len(self.path) < LOOKAHEAD:
            t = self.targets.popleft()
            items = self._route(t)
            if items is None:
                self.done[t.node] = True
                continue
            self.path.extend(items)

    def _route(self, t: Target) -> list[Item] | None:
        """Points from the end of the current path to target ``t``; None if unreachable."""
        g = self.grid
        prev = self.path[-1][2] if self.path else self.node
        start = self.path[-1][:2] if self.path else self.position
        goal = t.node if t.via is None else t.via
        if prev is not None and math.dist(start, g.point(prev)) > NUDGE:
            prev = g.nearest_node(*start)  # off its node's waypoint: join the graph nearby
        if prev is None or not g.free[goal]:
            return None
        if t.point is not None and not (g.checker.fits(np.array(t.point))[0]
                                        and g.checker.segment_clear(g.point(goal), t.point)):
            return None
        kind = SPOT if t.cover else TRANSIT
        if (t.point is not None and math.dist(start, t.point) <= DIRECT_SPAN * g.tool_width
                and g.checker.segment_clear(start, t.point)):
            return [(t.point[0], t.point[1], t.node, kind)]
        nodes = self._node_path(t, prev, goal)
        if nodes is None:
            return None
        items: list[Item] = [(*g.point(n), n, TRANSIT) for n in nodes[1:]]
        if t.point is None:
            items[-1] = (*g.point(goal), goal, COVER if t.cover else TRANSIT)
        else:
            items.append((t.point[0], t.point[1], t.node, kind))
        if not g.checker.segment_clear(start, items[0][:2]):
            items.insert(0, (*g.point(prev), prev, TRANSIT))
        return items

    def _node_path(self, t: Target, prev: int, goal: int) -> list[int] | None:
        """Node path prev..goal: given, trivial, one edge, or A* with shortcuts."""
        g = self.grid
        if prev == goal:
            return [prev] if t.point is not None else [prev, goal]
        if t.route and t.route[0] == prev and t.route[-1] == goal and all(g.free[t.route]):
            nodes = t.route
        elif adjacent(g, prev, goal):
            return [prev, goal]
        else:
            nodes = astar(g, prev, goal)
            if nodes is None:
                return None
        return shortcut(g, nodes)

    def _run_clear(self, x: float, y: float) -> bool:
        """True when the straight legs from the robot through the current run are clear."""
        if not self.path:
            return True
        end = min(self._run_end, len(self.path) - 1)
        pts = np.array([(x, y)] + [self.path[i][:2] for i in range(end + 2) if i < len(self.path)])
        return bool(self.grid.checker.segments_clear(pts[:-1], pts[1:]).all())

    def _replan_path(self) -> None:
        """Put the path's coverage points back into the target queue and drop the rest."""
        back = [Target(node=n, point=(x, y) if kind == SPOT else None)
                for x, y, n, kind in self.path if kind in (COVER, SPOT)]
        self.path.clear()
        self.targets.extendleft(reversed(back))
