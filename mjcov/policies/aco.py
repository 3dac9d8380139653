"""ACO (known map): a MAX-MIN ant system orders the coverage lanes.

Each ant builds a tour lane by lane from the start, choosing the next lane and direction
with probability proportional to pheromone^ALPHA * (1 / transition)^BETA (or, with
probability Q0, the best such choice, as in Ant Colony System). After each iteration the
pheromone evaporates and the best tour so far deposits 1 / cost on its transitions,
clipped to the MAX-MIN bounds. Deterministic for a seed.
"""

from __future__ import annotations

import numpy as np

from mjcov.policies.tour import KnownMapPlanner, LaneProblem, lane_problem, nearest_neighbour_tour

ANTS = 10
"""Ants per iteration."""
MAX_ITERATIONS = 60
"""Iterations on small problems."""
STEP_BUDGET = 120_000
"""Ant steps (lane choices) allowed in all; bounds the iterations on large problems."""
MIN_ITERATIONS = 3
"""Iterations run however large the problem."""
ALPHA = 1.0
"""Weight of the pheromone."""
BETA = 3.0
"""Weight of the heuristic 1 / transition cost."""
RHO = 0.1
"""Pheromone evaporation per iteration."""
Q0 = 0.5
"""Probability of taking the best-scored next lane rather than sampling one."""
TRANSITION_FLOOR = 0.05
"""Metres added to every transition in the heuristic (adjacent lanes cost ~ 0)."""


def _construct(p: LaneProblem, score: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One ant's tour: a state sequence of length S."""
    s = p.size
    avail = np.ones(2 * s, dtype=bool)
    cur, out = 2 * s, np.empty(s, dtype=np.int64)
    for k in range(s):
        w = np.where(avail, score[cur], 0.0)
        if rng.random() < Q0:
            nxt = int(np.argmax(w))
        else:
            c = np.cumsum(w)
            nxt = min(int(np.searchsorted(c, rng.random() * c[-1], side="right")), 2 * s - 1)
        out[k] = nxt
        avail[2 * (nxt // 2):2 * (nxt // 2) + 2] = False
        cur = nxt
    return out


def solve_aco(p: LaneProblem, rng: np.random.Generator, share: float = 1.0) -> np.ndarray:
    """The best tour (state sequence) the colony finds, with ``share`` of the step budget.
    The greedy tour only sets the initial pheromone level (1 / (RHO * its cost)), as
    MAX-MIN ant systems do."""
    s = p.size
    if s == 0:
        return np.zeros(0, dtype=np.int64)
    eta = (1.0 / (p.trans + TRANSITION_FLOOR)) ** BETA
    best, best_cost = nearest_neighbour_tour(p), np.inf
    tau_max = 1.0 / (RHO * float(p.cost(best)))
    tau_min = tau_max / (2.0 * s)
    tau = np.full(p.trans.shape, tau_max)
    iters = int(np.clip(share * STEP_BUDGET // (ANTS * s), MIN_ITERATIONS, MAX_ITERATIONS))
    for _ in range(iters):
        score = tau ** ALPHA * eta
        tours = np.stack([_construct(p, score, rng) for _ in range(ANTS)])
        costs = p.cost(tours)
        k = int(np.argmin(costs))
        if costs[k] < best_cost:
            best, best_cost = tours[k], float(costs[k])
            tau_max = 1.0 / (RHO * best_cost)
            tau_min = tau_max / (2.0 * s)
        tau *= 1.0 - RHO
        prev = np.concatenate(([2 * s], best[:-1]))
        tau[prev, best] += 1.0 / best_cost
        np.clip(tau, tau_min, tau_max, out=tau)
    return best


class ACOPlanner(KnownMapPlanner):
    """Known-map coverage in the lane order an ant colony finds."""

    name = "aco"

    def _plan(self, reachable: np.ndarray, start: int) -> list[int]:
        """The lanes of ``reachable`` in the colony's order."""
        p = lane_problem(self.grid, reachable, start, self.reach)
        return p.nodes(solve_aco(p, self.rng, self.budget_share))
