"""Benchmark the route compass's planner against the straight compass's nearest-cell search.

On seeded random grids (5% of the cells sensed, 20% open, the robot in the middle) and on
the longest route (a wall in the middle, the robot in one corner, the one open cell in
the other: 2 (n - 4) steps) at each grid size, with the env's defaults, times
``mjcov.route.plan`` and ``MultiScaleMaps.nearest_open`` side by side in one loop, so the
ratio route / straight holds under whatever else the machine runs. Medians over --reps
repetitions of --calls calls each; prints a table and a JSON line.

    python scripts/bench_route.py            # grids 40 and 100
    python scripts/bench_route.py --grids 40 100 500 --reps 5
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from typing import Any

import numpy as np

from mjcov import route
from mjcov.config import EnvConfig, check_range
from mjcov.coverage import MultiScaleMaps
from mjcov.machine import describe_machine
from mjcov.mjcf import robot_dims

ENV = EnvConfig()
"""The env's defaults: cell size, map scales and crop."""
CELLS = route.cells_for(robot_dims().radius, ENV.world.cell_size)
"""The route's clearance and look-ahead for the default robot on the default cells."""
CASES = ("random", "far")
"""The grids timed at each size (see the module docstring)."""


def grids(n: int, case: str, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(sensed, open) for a case of CASES."""
    if case not in CASES:
        raise ValueError(f"case={case!r}; accepted: {', '.join(CASES)}")
    if case == "random":
        sensed = rng.random((n, n)) < 0.05
        return sensed, (rng.random((n, n)) < 0.2) & ~sensed
    sensed, open_cells = np.zeros((n, n), bool), np.zeros((n, n), bool)
    sensed[n // 4:3 * n // 4, n // 2] = True
    open_cells[n - 2, n - 2] = True
    return sensed, open_cells


def time_case(n: int, case: str, reps: int, calls: int) -> dict[str, Any]:
    """Median microseconds per call of both searches, and the route's length."""
    sensed, open_cells = grids(n, case, np.random.default_rng(0))
    cell = ENV.world.cell_size
    maps = MultiScaleMaps(n, ENV.map_scales, ENV.map_size, cell, track_open=True)
    maps.open[:] = open_cells.reshape(-1)
    start = (n // 2, n // 2) if case == "random" else (2, 2)
    x, y = (start[0] + 0.5) * cell, (start[1] + 0.5) * cell
    plan_us, near_us, ratios = [], [], []
    for _ in range(reps):
        t0 = time.perf_counter()
        for _ in range(calls):
            got = route.plan(sensed, open_cells, start, CELLS)
        t1 = time.perf_counter()
        for _ in range(calls):
            maps.nearest_open(x, y)
        t2 = time.perf_counter()
        plan_us.append((t1 - t0) / calls * 1e6)
        near_us.append((t2 - t1) / calls * 1e6)
        ratios.append((t1 - t0) / (t2 - t1))
    return {"grid": n, "case": case, "route_steps": got.length if got else None,
            "route_us": statistics.median(plan_us), "straight_us": statistics.median(near_us),
            "ratio": statistics.median(ratios)}


def main() -> None:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("--grids", type=int, nargs="+", default=[40, 100],
                    help="grid sizes (8-500)")
    ap.add_argument("--reps", type=int, default=7, help="repetitions (median), 1-1000")
    ap.add_argument("--calls", type=int, default=50, help="calls per repetition, 1-100000")
    args = ap.parse_args()
    try:
        for n in args.grids:
            check_range("grid_size", n, 8, 500, integer=True)
        check_range("reps", args.reps, 1, 1000, integer=True)
        check_range("calls", args.calls, 1, 100000, integer=True)
    except ValueError as e:
        ap.exit(2, f"bench_route.py: {e}\n")
    rows = [time_case(n, case, args.reps, args.calls)
            for n in args.grids for case in CASES]
    print(f"{'grid':>5s} {'case':>7s} {'steps':>6s} {'route us':>9s} {'straight us':>12s} "
          f"{'ratio':>6s}")
    for r in rows:
        print(f"{r['grid']:5d} {r['case']:>7s} {r['route_steps'] or 0:6d} {r['route_us']:9.1f} "
              f"{r['straight_us']:12.1f} {r['ratio']:6.2f}")
    print(json.dumps({"bench": "route", "machine": describe_machine(), "rows": rows}))


if __name__ == "__main__":
    main()
