"""Known-map planning: the base class of aco, ga and oracle, and the ordering problem
aco and ga solve.

The ordering problem: the coverage cells are the lanes, maximal straight runs of
reachable free tool cells along one axis, each driven end to end in either direction.
A tour is an order of the lanes with a direction for each; its cost is the lanes'
length plus the shortest-path transitions between one lane's exit and the next's entry.
Maps wider than TILE tool cells are planned tile by tile, the tiles in snake order.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from mjcov.policies.astar import adjacent, astar, distances, shortcut
from mjcov.policies.base import PlannerBase
from mjcov.policies.follow import Target
from mjcov.policies.geometry import KNOWN_MAP_SLACK, ONLINE_CLEARANCE
from mjcov.policies.grid import MapView, ToolGrid

EXACT_DIST_BUDGET = 400_000
"""Node settlements allowed for exact all-pairs endpoint distances; beyond it each search
stops after NEAR_ENDPOINTS endpoints and the rest fall back to the octile distance."""
NEAR_ENDPOINTS = 24
"""Endpoints settled per distance search when the exact budget is exceeded."""
TILE = 34
"""Tool cells per side of the tiles a large map is planned in, one after another in snake
order (keeps the ordering problems, and their dense cost matrices, small)."""


def octile_matrix(g: ToolGrid, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(len a, len b) octile distances in tool widths between node lists a and b."""
    ai, aj = np.divmod(np.asarray(a), g.m)
    bi, bj = np.divmod(np.asarray(b), g.m)
    dx = np.abs(ai[:, None] - bi[None, :])
    dy = np.abs(aj[:, None] - bj[None, :])
    return np.maximum(dx, dy) + (math.sqrt(2) - 1) * np.minimum(dx, dy)


def node_distances(g: ToolGrid, sources: list[int], targets: list[int], reach: int) -> np.ndarray:
    """(len sources, len targets) path costs in tool widths on a graph of ``reach``
    reachable nodes: exact within the budget, else exact to the nearest targets and octile
    beyond."""
    uniq, row_of = np.unique(np.asarray(sources, dtype=np.int64), return_inverse=True)
    exact = uniq.size * reach <= EXACT_DIST_BUDGET
    tset = set(targets)
    out = octile_matrix(g, uniq, np.array(targets))
    for r, s in enumerate(uniq.tolist()):
        d = distances(g, s, targets=tset, stop_after=None if exact else NEAR_ENDPOINTS)
        row = d[targets]
        out[r] = np.where(np.isfinite(row), row, out[r])
    return out[row_of]


def lanes_along(g: ToolGrid, reachable: np.ndarray, axis: int) -> list[list[int]]:
    """Maximal runs of reachable nodes joined by edges along ``axis`` (1: lanes go north
    in each column; 0: lanes go east in each row), in sweep order."""
    m = g.m
    bit, step, stride = (1, 1, m) if axis == 1 else (0, m, 1)
    lanes: list[list[int]] = []
    for line in range(m):
        run: list[int] = []
        for pos in range(m):
            node = line * stride + pos * step
            if reachable[node] and run and g.bits[run[-1]] >> bit & 1:
                run.append(node)
                continue
            if run:
                lanes.append(run)
            run = [node] if reachable[node] else []
        if run:
            lanes.append(run)
    return lanes


@dataclass(frozen=True)
class LaneProblem:
    """Lanes and transition costs (metres). State s = 2 * lane + flipped; row 2S of
    ``trans`` is the start; ``trans[a, b]`` goes from a's exit to b's entry."""

    lanes: list[list[int]]
    trans: np.ndarray
    lane_cost: float

    @property
    def size(self) -> int:
        """S, the number of lanes."""
        return len(self.lanes)

    def cost(self, states: np.ndarray) -> np.ndarray:
        """Tour costs in metres for state sequences of shape (S,) or (P, S)."""
        st = np.atleast_2d(states)
        prev = np.concatenate((np.full((st.shape[0], 1), 2 * self.size), st[:, :-1]), axis=1)
        total = self.trans[prev, st].sum(axis=1) + self.lane_cost
        return total if np.ndim(states) == 2 else total[0]

    def nodes(self, states: np.ndarray) -> list[int]:
        """The tool cells in visiting order."""
        out: list[int] = []
        for s in np.asarray(states).tolist():
            lane = self.lanes[s // 2]
            out.extend(lane[::-1] if s % 2 else lane)
        return out


def lane_problem(g: ToolGrid, reachable: np.ndarray, start: int, reach: int) -> LaneProblem:
    """The ordering problem on the axis with fewer lanes (vertical on ties); ``reach``: the
    number of nodes reachable in the whole graph (sizes the distance searches)."""
    lanes = min((lanes_along(g, reachable, a) for a in (1, 0)), key=len)
    ends = [lane[0] for lane in lanes] + [lane[-1] for lane in lanes]
    s = len(lanes)
    d = node_distances(g, ends + [start], ends, reach) * g.tool_width
    entry = np.array([(lane_id if f == 0 else s + lane_id) for lane_id in range(s) for f in (0, 1)])
    exit_ = np.array([(s + lane_id if f == 0 else lane_id) for lane_id in range(s) for f in (0, 1)])
    trans = np.empty((2 * s + 1, 2 * s))
    trans[:2 * s] = d[exit_][:, entry]
    trans[2 * s] = d[2 * s][entry]
    lane_cost = sum(len(lane) - 1 for lane in lanes) * g.tool_width
    return LaneProblem(lanes, trans, float(lane_cost))


def nearest_neighbour_tour(p: LaneProblem) -> np.ndarray:
    """Greedy tour: from the start, always the cheapest next lane end (a seed for aco/ga)."""
    s = p.size
    avail = np.ones(2 * s, dtype=bool)
    cur, out = 2 * s, []
    for _ in range(s):
        nxt = int(np.argmin(np.where(avail, p.trans[cur], np.inf)))
        out.append(nxt)
        avail[2 * (nxt // 2):2 * (nxt // 2) + 2] = False
        cur = nxt
    return np.array(out, dtype=np.int64)


def snake_tiles(m: int, tile: int) -> list[tuple[int, int, int, int]]:
    """Tiles (i0, i1, j0, j1) of at most ``tile`` cells a side covering an m x m grid, in
    boustrophedon order (up the first column of tiles, down the next, ...)."""
    cuts = np.linspace(0, m, -(-m // tile) + 1).round().astype(int)
    spans = list(zip(cuts[:-1].tolist(), cuts[1:].tolist()))
    return [(i0, i1, j0, j1) for c, (i0, i1) in enumerate(spans)
            for (j0, j1) in (spans if c % 2 == 0 else spans[::-1])]


def route_targets(g: ToolGrid, start: int, nodes: list[int]) -> list[Target]:
    """Targets for ``nodes`` in order, with A* routes where consecutive ones are not
    adjacent; unreachable nodes are skipped."""
    out: list[Target] = []
    prev = start
    for n in nodes:
        if n == prev or adjacent(g, prev, n):
            out.append(Target(n))
        else:
            route = astar(g, prev, n)
            if route is None:
                continue
            out.append(Target(n, route=route))
        prev = n
    return out


class KnownMapPlanner(PlannerBase):
    """Plans the tour once on the true map at reset, then follows it (re-routing around
    what sensing adds to the map) and cleans up."""

    known_map = True

    def __init__(self, seed: int = 0, **kwargs: float) -> None:
        super().__init__(**kwargs)
        self.seed = seed

    def _inflation(self, view: MapView) -> float:
        """The true map marks cells whose centre lies in a box: keep off the half-cell band
        around them, less a little slack so the first free row stays coverable."""
        return self.radius + max(view.cell_size / 2 - KNOWN_MAP_SLACK, ONLINE_CLEARANCE / 2)

    def _obstacles(self, view: MapView) -> np.ndarray:
        """The true map, corrected by sensing: a box edge just short of a free cell centre
        is not in the map (it marks centres inside boxes) but its hit cell is sensed."""
        if view.true_occupancy is None:
            raise ValueError(f"planner {self.name!r} is a known-map planner: "
                             f"MapView.true_occupancy must be given")
        return view.true_occupancy | view.sensed_obstacles

    def _setup(self, view: MapView) -> None:
        """Plan the whole tour (timed in ``plan_time_s``) and queue it."""
        t0 = time.perf_counter()
        g = self.grid
        self.rng = np.random.default_rng(self.seed)
        reachable = np.isfinite(distances(g, self.node)) & g.free
        self.reach = int(reachable.sum())
        tiles = snake_tiles(g.m, TILE)
        self.budget_share = 1.0 / len(tiles)
        order, start = [], self.node
        for i0, i1, j0, j1 in tiles:
            part = np.zeros((g.m, g.m), dtype=bool)
            part[i0:i1, j0:j1] = True
            part = part.ravel() & reachable
            if part.any():
                order += self._plan(part, start)
                start = order[-1]
        self.tour_targets = route_targets(g, self.node, order)
        self.targets.extend(self.tour_targets)
        self.plan_time_s = time.perf_counter() - t0

    def _plan(self, reachable: np.ndarray, start: int) -> list[int]:
        """The ``reachable`` tool cells in visiting order, from node ``start`` (subclasses)."""
        raise NotImplementedError

    def planned_points(self, start: tuple[float, float]) -> list[tuple[float, float]]:
        """The planned tour as a polyline from ``start`` (for plots and tests)."""
        g = self.grid
        pts = [start]
        for t in self.tour_targets:
            nodes = shortcut(g, t.route)[1:] if t.route else [t.node]
            pts.extend(g.point(n) for n in nodes)
        return pts
