"""Where a policy stops: at each step it stands or turns on the spot, what floor was left
to drive to, and whether its compass said so (docs/learning.md, fifteenth session).

    python scripts/where_it_stops.py td3:assets/checkpoints/td3_grid40.pt --seeds 1000-1009

Each episode is mjcov-eval's (``mjcov.evaluate.run_episode``). Its stopped steps are the
ones mjcov-eval counts (``mjcov.metrics.stopped_mask``: the centre within 5 cm of where
it was 50 steps before). At each, it notes what the route compass reads (whether it knows
an open cell, and the route's length), whether the robot touches a wall or a box, and how
far the nearest reachable floor not yet covered really is: a straight line on the true map,
which the policy never sees. Prints one JSON line per policy, then a table. A planner runs
with the compass's open cells tracked; a learned policy must have been trained with
``--compass``.
"""

from __future__ import annotations

import math
from typing import Any

from mjcov.evaluate import run_episode
from mjcov.metrics import STOP_WINDOW, stopped_mask

from _episodes import compass_kwargs, mean, median, parser, print_rows, run  # beside it


class Readings:
    """At the start and after each step: the robot's position, the route compass's length
    (NaN when it knows no open cell), whether the robot touches anything, and the true
    distance to uncovered floor."""

    def __init__(self) -> None:
        self.path: list[tuple[float, float]] = []
        self.rows: list[tuple[float, bool, float]] = []

    def __call__(self, env: Any) -> None:
        target = env.compass_target(by_route=True)
        x, y, _ = env.pose
        self.path.append((x, y))
        self.rows.append((math.nan if target is None else target[2], env.sim.in_contact(),
                          env.grid.nearest_uncovered(x, y, env.config.world.cell_size)))


def episode(job: tuple[str, int, int, dict[str, Any]]) -> dict[str, Any]:
    """One episode of one policy: the readings at its stopped steps (and all steps' floor
    distances, to compare with)."""
    spec, grid, seed, kwargs = job
    readings = Readings()
    rec = run_episode(spec, grid, seed, env_kwargs=kwargs, watch=readings)
    mask = stopped_mask(readings.path)  # entry k: after step STOP_WINDOW + k
    stops = [readings.rows[STOP_WINDOW + k] for k, stopped in enumerate(mask) if stopped]
    return rec | {"stops": stops, "floor_m_steps": [f for _, _, f in readings.rows[1:]]}


def summary(spec: str, eps: list[dict[str, Any]]) -> dict[str, Any]:
    """Per episode: stopped steps; over all stopped steps: the shares with an open cell
    known and in contact, and median distances."""
    stops = [s for e in eps for s in e["stops"]]
    known = [route for route, _, _ in stops if not math.isnan(route)]
    return {"spec": spec, "episodes": len(eps), "coverage": mean(e["coverage"] for e in eps),
            "stopped_steps": mean(len(e["stops"]) for e in eps),
            "known": mean(not math.isnan(route) for route, _, _ in stops),
            "route_m": median(known), "touching": mean(t for _, t, _ in stops),
            "floor_m": median(f for _, _, f in stops),
            "floor_m_all_steps": median(f for e in eps for f in e["floor_m_steps"])}


def main() -> None:
    ap = parser(__doc__, "mjcov-eval policy specs (greedy, ..., or td3:PATH trained with "
                "--compass)", seeds="1000-1009", workers=2)
    policies, eps = run(ap, episode, per_policy=lambda spec: (compass_kwargs(spec),))
    rows = [summary(p, [e for e in eps if e["spec"] == p]) for p in policies]
    print_rows(rows, [("cov %", "6.1f", lambda r: 100 * r["coverage"]),
                      ("stopped", "8.0f", lambda r: r["stopped_steps"]),
                      ("known %", "8.1f", lambda r: 100 * r["known"]),
                      ("route m", "8.2f", lambda r: r["route_m"]),
                      ("touching %", "11.1f", lambda r: 100 * r["touching"]),
                      ("floor m", "8.2f", lambda r: r["floor_m"]),
                      ("all steps", "10.2f", lambda r: r["floor_m_all_steps"])])


if __name__ == "__main__":
    main()
