"""Classical coverage planners on a coarse tool grid: pure numpy, no physics.

Online (see only the robot's own maps): ``spiral`` (Spiral-STC with obstacle handling),
``boustrophedon`` (BA*), ``greedy`` (nearest-frontier greedy search). Known-map (see the
true occupancy grid): ``aco``, ``ga`` (lane orderings by ant colony and genetic algorithm)
and ``oracle`` (boustrophedon decomposition with a shortest tour over its cells).

Every planner has the Planner interface: ``reset(view)`` then ``next_waypoint(view)`` each
control step, which returns a point in metres or None once coverage is done. All of them
plan on a tool grid of footprint-sized cells (mjcov.policies.grid), follow the plan with
the same follower (mjcov.policies.follow) and end with the same cleanup phase
(mjcov.policies.cleanup) for cells next to obstacles that their pattern left uncovered.
"""

from __future__ import annotations

from mjcov.policies.aco import ACOPlanner
from mjcov.policies.base import Planner, PlannerBase
from mjcov.policies.boustrophedon import BAStarPlanner
from mjcov.policies.ga import GAPlanner
from mjcov.policies.greedy import GreedyPlanner
from mjcov.policies.grid import MapView, ToolGrid
from mjcov.policies.oracle import OraclePlanner
from mjcov.policies.spiral import SpiralPlanner

PLANNERS: dict[str, type[PlannerBase]] = {
    "spiral": SpiralPlanner,
    "boustrophedon": BAStarPlanner,
    "greedy": GreedyPlanner,
    "aco": ACOPlanner,
    "ga": GAPlanner,
    "oracle": OraclePlanner,
}
"""Planner classes by name."""
PLANNER_NAMES = tuple(PLANNERS)
"""Accepted planner names."""
KNOWN_MAP_PLANNERS = tuple(name for name, cls in PLANNERS.items() if cls.known_map)
"""Names of the planners that are given the true map."""
ONLINE_PLANNERS = tuple(name for name, cls in PLANNERS.items() if not cls.known_map)
"""Names of the planners that see only the robot's own maps."""
OWN_POLICY = "policy"
"""The handover driver that is the policy being trained (mjcov.handover)."""
HANDOVER_DRIVERS = (*ONLINE_PLANNERS, OWN_POLICY)
"""What may drive a training episode's first part before it is handed over: a planner
that sees only the robot's own maps, or the policy itself (a known-map planner would
drive by the true map)."""


def make_planner(name: str, seed: int = 0) -> Planner:
    """A new planner by name; ``seed`` drives the stochastic ones (aco, ga)."""
    cls = PLANNERS.get(name)
    if cls is None:
        raise ValueError(f"unknown planner {name!r}; accepted: {', '.join(PLANNER_NAMES)}")
    return cls(seed=seed) if cls.known_map else cls()


__all__ = ["HANDOVER_DRIVERS", "KNOWN_MAP_PLANNERS", "ONLINE_PLANNERS", "OWN_POLICY",
           "PLANNER_NAMES", "PLANNERS", "MapView", "Planner", "PlannerBase", "ToolGrid",
           "make_planner"]
