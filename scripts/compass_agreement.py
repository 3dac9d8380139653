"""Where the route compass and the straight compass point: both computed at every step of
mjcov-eval's episodes of one policy (docs/learning.md, thirteenth session).

    python scripts/compass_agreement.py td3:runs/td3-route-s2/checkpoints/step-700000.pt \
        --seeds 1000-1004

Each episode is mjcov-eval's (``mjcov.evaluate.run_episode``); at every step where both
compasses have a target, it notes whether their bearings differ by more than 45 degrees
and the two distances (route length, straight line). Prints one JSON line per policy,
then a table, over all steps and from step LATE on. A planner policy runs with the
compass's open cells tracked; a learned policy must have been trained with ``--compass``.
"""

from __future__ import annotations

import json
import math
import statistics
from typing import Any

from mjcov import route
from mjcov.evaluate import make_policy, map_local, run_episode

from _episodes import parser, settings  # beside this script

LATE = 1000
"""Steps from which the late phase's figures are counted."""
APART_DEG = 45.0
"""Bearings further apart than this count as pointing elsewhere."""


class Agreement:
    """Collects, step by step, how the two compasses' readings compare."""

    def __init__(self) -> None:
        self.apart: list[tuple[bool, bool]] = []  # (late, apart) per step
        self.dists: list[tuple[bool, float, float]] = []  # (late, route m, straight m)

    def __call__(self, env: Any) -> None:
        x, y, _ = env._pose
        cell = env.config.world.cell_size
        by_route = route.offset(env.maps.sensed_grid(), env.maps.open_grid(), cell, x, y,
                                route.cells_for(env.robot.radius, cell))
        straight = env.maps.nearest_open(x, y)
        if by_route is None or straight is None:
            return
        turn = math.atan2(by_route[1], by_route[0]) - math.atan2(straight[1], straight[0])
        late = env.steps >= LATE
        gap = abs(math.degrees(math.atan2(math.sin(turn), math.cos(turn))))
        self.apart.append((late, gap > APART_DEG))
        self.dists.append((late, by_route[2], math.hypot(*straight)))

    def record(self, env: Any) -> dict[str, Any]:
        """The readings, for the episode's record (run_episode's ``measure``)."""
        return {"apart": self.apart, "dists": self.dists}


def env_kwargs_for(spec: str) -> dict[str, Any]:
    """What the env needs for both compasses: a planner runs with the open cells tracked;
    a learned policy must have them already (ValueError otherwise)."""
    _, policy = make_policy(spec, 0)
    if not hasattr(policy, "env_kwargs"):
        return {"compass": True}
    if policy.env_kwargs.get("compass"):
        return {}
    raise ValueError(f"{spec}: trained without --compass (the compasses need its open cells)")


Job = tuple[str, int, int, dict[str, Any]]
"""(policy spec, grid size, map seed, env kwargs) of one episode."""


def episode(job: Job) -> dict[str, Any]:
    """One episode of one policy: mjcov-eval's record and the compasses' readings."""
    spec, grid, seed, kwargs = job
    agreement = Agreement()
    return run_episode(spec, grid, seed, env_kwargs=kwargs, measure=agreement.record,
                       watch=agreement)


def _share(flags: list[bool]) -> float:
    return statistics.fmean(flags) if flags else math.nan


def _median(values: list[float]) -> float:
    return statistics.median(values) if values else math.nan


def summary(spec: str, eps: list[dict[str, Any]]) -> dict[str, Any]:
    """Shares of steps pointing elsewhere and median distances, all steps and late ones."""
    apart = [a for e in eps for a in e["apart"]]
    dists = [d for e in eps for d in e["dists"]]
    return {"spec": spec, "episodes": len(eps), "steps_compared": len(apart),
            "apart": _share([a for _, a in apart]),
            "apart_early": _share([a for late, a in apart if not late]),
            "apart_late": _share([a for late, a in apart if late]),
            "route_m": _median([r for _, r, _ in dists]),
            "straight_m": _median([s for _, _, s in dists]),
            "route_m_late": _median([r for late, r, _ in dists if late]),
            "straight_m_late": _median([s for late, _, s in dists if late])}


def main() -> None:
    ap = parser(__doc__, "mjcov-eval policy specs (greedy, ..., or td3:PATH trained with "
                "--compass)", seeds="1000-1004", workers=1)
    args = ap.parse_args()
    try:
        policies, seeds = settings(args)
        kwargs = {p: env_kwargs_for(p) for p in policies}  # refused before any episode
        jobs = [(p, args.grid_size, s, kwargs[p]) for p in policies for s in seeds]
        eps = list(map_local(episode, jobs, args.workers, ordered=True))
    except (ValueError, OSError) as e:  # a bad spec or checkpoint too (PolicyError)
        ap.exit(2, f"compass_agreement.py: {e}\n")
    rows = [summary(p, [e for e in eps if e["spec"] == p]) for p in policies]
    for r in rows:
        print(json.dumps(r))
    print(f"{'policy':60s} {'steps':>6s} {'apart %':>8s} {'late %':>7s} "
          f"{'route m':>8s} {'straight m':>10s} {'late: route':>11s} {'straight':>9s}")
    for r in rows:
        print(f"{r['spec']:60s} {r['steps_compared']:6d} {100 * r['apart']:8.1f} "
              f"{100 * r['apart_late']:7.1f} {r['route_m']:8.2f} {r['straight_m']:10.2f} "
              f"{r['route_m_late']:11.2f} {r['straight_m_late']:9.2f}")


if __name__ == "__main__":
    main()
