"""Oracle (known map): boustrophedon cellular decomposition with a shortest tour over
its cells.

Lanes (tool-cell runs) in consecutive columns that join one-to-one belong to the same
cell; a split or a merge (a critical point: one lane meeting two) starts new cells. Each
cell is swept back and forth lane by lane, entered at one of its four corners. The tour
picks the cell order and corners with the least total path: exactly (Held-Karp dynamic
programming) up to EXACT_CELLS cells, else greedy plus 2-opt, with the corners then
chosen optimally for that order.
Both sweep axes are tried and the shorter plan is kept.
"""

from __future__ import annotations

import numpy as np

from mjcov.policies.grid import ToolGrid
from mjcov.policies.tour import KnownMapPlanner, lanes_along, node_distances

EXACT_CELLS = 11
"""Most cells ordered exactly by dynamic programming."""
TWO_OPT_CELLS = 400
"""Most cells improved by 2-opt (beyond it: greedy order only)."""
TWO_OPT_PASSES = 3
"""Full 2-opt passes at most."""
VARIANTS = 4
"""Ways to sweep a cell: starting lane (first or last) x direction of the first lane."""


def decompose(g: ToolGrid, lanes: list[list[int]], axis: int) -> list[list[int]]:
    """Cells as lists of lane indices in sweep order (boustrophedon decomposition)."""
    m = g.m
    lane_of = {n: k for k, lane in enumerate(lanes) for n in lane}
    bit, off = (0, m) if axis == 1 else (1, 1)
    right: list[set[int]] = [set() for _ in lanes]
    left: list[set[int]] = [set() for _ in lanes]
    for k, lane in enumerate(lanes):
        for n in lane:
            nb = lane_of.get(n + off)
            if nb is not None and g.bits[n] >> bit & 1:
                right[k].add(nb)
                left[nb].add(k)
    nxt = {k: next(iter(r)) for k, r in enumerate(right)
           if len(r) == 1 and len(left[next(iter(r))]) == 1}
    heads = set(range(len(lanes))) - set(nxt.values())
    cells = []
    for h in sorted(heads):
        cell = [h]
        while cell[-1] in nxt:
            cell.append(nxt[cell[-1]])
        cells.append(cell)
    return cells


def sweep(lanes: list[list[int]], cell: list[int], variant: int) -> list[int]:
    """Node sequence sweeping ``cell``: variant bit 0 reverses the lane order, bit 1 runs
    the first lane backwards; lanes then alternate."""
    order = cell[::-1] if variant & 1 else cell
    out: list[int] = []
    for k, lane_id in enumerate(order):
        lane = lanes[lane_id]
        out.extend(lane[::-1] if (k + (variant >> 1)) % 2 else lane)
    return out


def _tour_cost(order: list[int], start: np.ndarray, w: np.ndarray,
               inner: np.ndarray) -> tuple[float, list[int]]:
    """Least cost of visiting cells in ``order`` and the corners achieving it (Viterbi)."""
    cost = start[order[0]] + inner[order[0]]
    back = []
    for a, b in zip(order, order[1:]):
        tot = cost[:, None] + w[a, :, b, :] + inner[b][None, :]
        back.append(np.argmin(tot, axis=0))
        cost = tot.min(axis=0)
    v = int(np.argmin(cost))
    variants = [v]
    for bp in reversed(back):
        variants.append(int(bp[variants[-1]]))
    return float(cost.min()), variants[::-1]


def _exact(start: np.ndarray, w: np.ndarray, inner: np.ndarray) -> list[int]:
    """Held-Karp over (visited set, last cell, corner); returns the cheapest cell order."""
    c = start.shape[0]
    full = (1 << c) - 1
    flat_w = w.reshape(c * VARIANTS, c * VARIANTS) + inner.reshape(1, -1)
    dp = np.full((1 << c, c * VARIANTS), np.inf)
    parent = np.full((1 << c, c * VARIANTS), -1, dtype=np.int64)
    for k in range(c):
        dp[1 << k, k * VARIANTS:(k + 1) * VARIANTS] = start[k] + inner[k]
    for mask in range(1, full + 1):
        cur = dp[mask]
        if not np.isfinite(cur).any():
            continue
        tot = cur[:, None] + flat_w
        best, arg = tot.min(axis=0), tot.argmin(axis=0)
        for k in range(c):
            if mask >> k & 1:
                continue
            sl = slice(k * VARIANTS, (k + 1) * VARIANTS)
            nm = mask | 1 << k
            better = best[sl] < dp[nm, sl]
            dp[nm, sl] = np.where(better, best[sl], dp[nm, sl])
            parent[nm, sl] = np.where(better, arg[sl], parent[nm, sl])
    state, mask, order = int(np.argmin(dp[full])), full, []
    while state >= 0:
        order.append(state // VARIANTS)
        state, mask = int(parent[mask, state]), mask & ~(1 << (state // VARIANTS))
    return order[::-1]


def reverse_variant(lanes: int, variant: int) -> int:
    """The variant that sweeps a cell of ``lanes`` lanes along the same path backwards."""
    return (variant & 1 ^ 1) | ((variant >> 1 ^ (lanes - 1) & 1 ^ 1) << 1)


def _greedy(first: np.ndarray, w: np.ndarray) -> list[tuple[int, int]]:
    """Nearest-neighbour tour of (cell, corner) pairs from the start."""
    c = first.shape[0]
    left = np.ones(c, dtype=bool)
    cost, tour = first, []
    for _ in range(c):
        k, v = divmod(int(np.argmin(np.where(left[:, None], cost, np.inf))), VARIANTS)
        tour.append((k, v))
        left[k] = False
        cost = w[k, v]
    return tour


def _two_opt(tour: list[tuple[int, int]], first: np.ndarray, w: np.ndarray,
             rev: list[list[int]]) -> list[tuple[int, int]]:
    """2-opt on the cell order: reversing a stretch reverses each cell's sweep too, and
    path costs are symmetric, so only the two joins change."""
    def join(a: tuple[int, int] | None, b: tuple[int, int] | None) -> float:
        if b is None:
            return 0.0
        return float(first[b] if a is None else w[a[0], a[1], b[0], b[1]])

    for _ in range(TWO_OPT_PASSES):
        improved = False
        for i in range(len(tour) - 1):
            for j in range(i + 1, len(tour)):
                a, b, c = tour[i - 1] if i else None, tour[i], tour[j]
                d = tour[j + 1] if j + 1 < len(tour) else None
                rb, rc = (b[0], rev[b[0]][b[1]]), (c[0], rev[c[0]][c[1]])
                if join(a, rc) + join(rb, d) < join(a, b) + join(c, d) - 1e-9:
                    tour[i:j + 1] = [(k, rev[k][v]) for k, v in reversed(tour[i:j + 1])]
                    improved = True
        if not improved:
            break
    return tour


def _heuristic(first: np.ndarray, w: np.ndarray, rev: list[list[int]]) -> list[int]:
    """Greedy nearest cell order, then 2-opt (corners are re-chosen optimally after)."""
    tour = _greedy(first, w)
    if len(tour) <= TWO_OPT_CELLS:
        tour = _two_opt(tour, first, w, rev)
    return [k for k, _ in tour]


class OraclePlanner(KnownMapPlanner):
    """Known-map boustrophedon decomposition with a shortest tour over its cells."""

    name = "oracle"

    def _plan(self, reachable: np.ndarray, start: int) -> list[int]:
        """Decompose, tour the cells, for both sweep axes; keep the cheaper plan."""
        plans = [self._plan_axis(reachable, start, axis) for axis in (1, 0)]
        return min(plans, key=lambda p: p[0])[1]

    def _plan_axis(self, reachable: np.ndarray, start: int, axis: int) -> tuple[float, list[int]]:
        """(estimated cost in tool widths, node order) for sweeping along ``axis``."""
        g = self.grid
        lanes = lanes_along(g, reachable, axis)
        if not lanes:
            return 0.0, []
        cells = decompose(g, lanes, axis)
        seqs = [[sweep(lanes, cell, v) for v in range(VARIANTS)] for cell in cells]
        entries = [s[0] for cs in seqs for s in cs]
        exits = [s[-1] for cs in seqs for s in cs]
        c = len(cells)
        d = node_distances(g, exits + [start], entries, self.reach)
        w = d[:-1].reshape(c, VARIANTS, c, VARIANTS)
        first = d[-1].reshape(c, VARIANTS)
        inner = np.array([[_sweep_cost(g, s) for s in cs] for cs in seqs])
        if c <= EXACT_CELLS:
            order = _exact(first, w, inner)
        else:
            rev = [[reverse_variant(len(cell), v) for v in range(VARIANTS)] for cell in cells]
            order = _heuristic(first, w, rev)
        cost, variants = _tour_cost(order, first, w, inner)
        return cost, [n for k, v in zip(order, variants) for n in seqs[k][v]]


def _sweep_cost(g: ToolGrid, seq: list[int]) -> float:
    """Octile length of a sweep's node sequence in tool widths."""
    if len(seq) < 2:
        return 0.0
    i, j = np.divmod(np.asarray(seq), g.m)
    dx, dy = np.abs(np.diff(i)), np.abs(np.diff(j))
    return float((np.maximum(dx, dy) + (np.sqrt(2) - 1) * np.minimum(dx, dy)).sum())
