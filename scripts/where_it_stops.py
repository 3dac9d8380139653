"""Where a policy stops: at each step it stands or turns on the spot, what floor was left
to drive to, and whether its compass said so (docs/learning-log.md, fifteenth session).

    python scripts/where_it_stops.py td3:assets/checkpoints/td3_grid40.pt --seeds 1000-1009

Each episode is mjcov-eval's (``mjcov.evaluate.run_episode``). Its stopped steps are the
ones mjcov-eval counts (``mjcov.metrics.stopped_mask``: the centre within 5 cm of where
it was 50 steps before). At each, it notes what the route compass reads (whether it knows
an open cell, and the route's length), whether the robot touches a wall or a box, and how
far the nearest reachable floor not yet covered really is: a straight line on the true map,
which the policy never sees. It also notes whether the route ends at a sliver (fewer than
PATCH open cells in the target's 3 x 3 neighbourhood) while a patch (PATCH or more) is
open somewhere on the robot's map, and, at the end of the episode, the share of the
uncovered floor that lies in patches of the true map (twenty-second session). Prints one
JSON line per policy, then a table. A planner runs with the compass's open cells
tracked; a learned policy must have been trained with ``--compass``.
"""

from __future__ import annotations

import math
from typing import Any

from mjcov import route
from mjcov.evaluate import run_episode
from mjcov.metrics import STOP_WINDOW, stopped_mask
from mjcov.observation import neighbourhood_counts

from _episodes import compass_kwargs, mean, median, parser, print_rows, run  # beside it


PATCH = 5
"""Open cells in a 3 x 3 neighbourhood that make a patch (``--compass-patch 5``)."""

Row = tuple[float, bool, float, bool, bool]
"""One step's readings: route length (m, NaN: no open cell known), touching, true distance
to uncovered floor (m), the route ends at a sliver, a patch is open on the robot's map."""


class Readings:
    """At the start and after each step: the robot's position and a :data:`Row`."""

    def __init__(self) -> None:
        self.path: list[tuple[float, float]] = []
        self.rows: list[Row] = []

    def __call__(self, env: Any) -> None:
        plan, (x, y, _), c = env.compass_plan(), env.pose, env.config.world.cell_size
        self.path.append((x, y))
        open_cells = env.maps.open_grid()
        counts = neighbourhood_counts(open_cells)
        self.rows.append((math.nan if plan is None else route.reading(plan, c, x, y)[2],
                          env.sim.in_contact(), env.grid.nearest_uncovered(x, y, c),
                          plan is not None and bool(counts[plan.target] < PATCH),
                          bool((open_cells & (counts >= PATCH)).any())))


def left_in_patches(env: Any) -> dict[str, float]:
    """At the end: the share of the uncovered reachable floor (true map) in patches."""
    uncovered = env.layout.reachable & ~env.grid.covered_grid()
    inside = uncovered & (neighbourhood_counts(uncovered) >= PATCH)
    return {"left_in_patches": float(inside.sum() / max(int(uncovered.sum()), 1))}


def episode(job: tuple[str, int, int, dict[str, Any]]) -> dict[str, Any]:
    """One episode of one policy: the readings at its stopped steps (and all steps' floor
    distances, to compare with)."""
    spec, grid, seed, kwargs = job
    readings = Readings()
    rec = run_episode(spec, grid, seed, env_kwargs=kwargs, watch=readings,
                      measure=left_in_patches)
    mask = stopped_mask(readings.path)  # entry k: after step STOP_WINDOW + k
    stops = [readings.rows[STOP_WINDOW + k] for k, stopped in enumerate(mask) if stopped]
    return rec | {"stops": stops, "floor_m_steps": [row[2] for row in readings.rows[1:]]}


def summary(spec: str, eps: list[dict[str, Any]]) -> dict[str, Any]:
    """Per episode: stopped steps; over all stopped steps: the shares with an open cell
    known and in contact, and median distances."""
    stops = [s for e in eps for s in e["stops"]]
    known = [s for s in stops if not math.isnan(s[0])]
    return {"spec": spec, "episodes": len(eps), "coverage": mean(e["coverage"] for e in eps),
            "stopped_steps": mean(len(e["stops"]) for e in eps),
            "known": mean(not math.isnan(s[0]) for s in stops),
            "route_m": median(s[0] for s in known), "touching": mean(s[1] for s in stops),
            "floor_m": median(s[2] for s in stops),
            "floor_m_all_steps": median(f for e in eps for f in e["floor_m_steps"]),
            "sliver": mean(s[3] for s in known),
            "sliver_patch_open": mean(s[3] and s[4] for s in known),
            "left_in_patches": mean(e["left_in_patches"] for e in eps)}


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
                      ("all steps", "10.2f", lambda r: r["floor_m_all_steps"]),
                      ("sliver %", "9.1f", lambda r: 100 * r["sliver"]),
                      ("+patch %", "9.1f", lambda r: 100 * r["sliver_patch_open"]),
                      ("left in patches %", "18.1f", lambda r: 100 * r["left_in_patches"])])


if __name__ == "__main__":
    main()
