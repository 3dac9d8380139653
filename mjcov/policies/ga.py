"""GA (known map): a genetic algorithm over the same lane-ordering problem as aco.

A genome is a lane order plus a direction per lane. Tournament selection, order
crossover (OX) of the orders with uniform crossover of the directions, and three
mutations: inversion of a stretch (which also reverses its lanes: a 2-opt move), a swap
of two lanes, and a flip of one lane's direction. The best genomes survive unchanged.
One genome of the first population is the greedy nearest-lane tour. Deterministic for a
seed.
"""

from __future__ import annotations

import numpy as np

from mjcov.policies.tour import KnownMapPlanner, LaneProblem, lane_problem, nearest_neighbour_tour

POPULATION = 40
"""Genomes per generation."""
MAX_GENERATIONS = 150
"""Generations on small problems."""
GENE_BUDGET = 600_000
"""Genes (lanes) bred in all; bounds the generations on large problems."""
MIN_GENERATIONS = 5
"""Generations run however large the problem."""
TOURNAMENT = 3
"""Genomes drawn per selection tournament."""
CROSSOVER_RATE = 0.9
"""Probability that a child is bred by crossover rather than copied."""
MUTATION_RATE = 0.5
"""Probability of each of the three mutations per child."""
ELITE = 2
"""Best genomes carried over unchanged."""


def _states(order: np.ndarray, flip: np.ndarray) -> np.ndarray:
    """State sequences (P, S) of genomes (lane orders and per-lane directions)."""
    return 2 * order + np.take_along_axis(flip, order, axis=-1)


def _select(costs: np.ndarray, rng: np.random.Generator) -> int:
    """Tournament selection: the cheapest of TOURNAMENT random genomes."""
    picks = rng.integers(0, costs.size, TOURNAMENT)
    return int(picks[np.argmin(costs[picks])])


def _crossover(p1: np.ndarray, p2: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Order crossover: a slice of p1, the remaining lanes in p2's order around it."""
    s = p1.size
    a, b = np.sort(rng.choice(s + 1, 2, replace=False))
    seg = p1[a:b]
    rest = p2[~np.isin(p2, seg)]
    return np.concatenate((rest[:a], seg, rest[a:]))


def _mutate(order: np.ndarray, flip: np.ndarray, rng: np.random.Generator) -> None:
    """In place: inversion (reversing the lanes too), swap, direction flip."""
    s = order.size
    if s < 2:
        flip ^= rng.random(s) < MUTATION_RATE
        return
    if rng.random() < MUTATION_RATE:
        a, b = np.sort(rng.choice(s + 1, 2, replace=False))
        flip[order[a:b]] ^= True
        order[a:b] = order[a:b][::-1].copy()
    if rng.random() < MUTATION_RATE:
        a, b = rng.choice(s, 2, replace=False)
        order[[a, b]] = order[[b, a]]
    if rng.random() < MUTATION_RATE:
        flip[rng.integers(0, s)] ^= True


def _initial(p: LaneProblem, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Random genomes plus the greedy tour."""
    s = p.size
    order = np.stack([rng.permutation(s) for _ in range(POPULATION)])
    flip = rng.random((POPULATION, s)) < 0.5
    nn = nearest_neighbour_tour(p)
    order[0] = nn // 2
    flip[0, nn // 2] = nn % 2 == 1
    return order, flip


def solve_ga(p: LaneProblem, rng: np.random.Generator, share: float = 1.0) -> np.ndarray:
    """The best tour (state sequence) the GA finds, with ``share`` of the gene budget."""
    s = p.size
    if s == 0:
        return np.zeros(0, dtype=np.int64)
    order, flip = _initial(p, rng)
    gens = int(np.clip(share * GENE_BUDGET // (POPULATION * s), MIN_GENERATIONS, MAX_GENERATIONS))
    for _ in range(gens):
        costs = p.cost(_states(order, flip))
        elite = np.argsort(costs, kind="stable")[:ELITE]
        new_order, new_flip = [order[e] for e in elite], [flip[e] for e in elite]
        while len(new_order) < POPULATION:
            i, j = _select(costs, rng), _select(costs, rng)
            if rng.random() < CROSSOVER_RATE:
                child = _crossover(order[i], order[j], rng)
                cflip = np.where(rng.random(s) < 0.5, flip[i], flip[j])
            else:
                child, cflip = order[i].copy(), flip[i].copy()
            _mutate(child, cflip, rng)
            new_order.append(child)
            new_flip.append(cflip)
        order, flip = np.stack(new_order), np.stack(new_flip)
    costs = p.cost(_states(order, flip))
    best = int(np.argmin(costs))
    return _states(order[best], flip[best])


class GAPlanner(KnownMapPlanner):
    """Known-map coverage in the lane order a genetic algorithm finds."""

    name = "ga"

    def _plan(self, reachable: np.ndarray, start: int) -> list[int]:
        """The lanes of ``reachable`` in the GA's order."""
        p = lane_problem(self.grid, reachable, start, self.reach)
        return p.nodes(solve_ga(p, self.rng, self.budget_share))
