"""Where the route compass and the straight compass point: both computed at every step of
mjcov-eval's episodes of one policy (docs/learning-log.md, thirteenth session).

    python scripts/compass_agreement.py td3:runs/td3-route-s2/checkpoints/step-700000.pt \
        --seeds 1000-1004

Each episode is mjcov-eval's (``mjcov.evaluate.run_episode``); at every step where both
compasses have a target, it notes whether their bearings differ by more than 45 degrees
and the two distances (route length, straight line). Prints one JSON line per policy,
then a table, over all steps and from step LATE on. A planner policy runs with the
compass's open cells tracked; a learned policy must have been trained with ``--compass``.
"""

from __future__ import annotations

import math
from typing import Any

from mjcov.evaluate import run_episode

from _episodes import compass_kwargs, mean, median, parser, print_rows, run  # beside it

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
        if env.steps == 0:  # the start: compared from the first step on
            return
        by_route, straight = env.compass_target(True), env.compass_target(False)
        if by_route is None or straight is None:
            return
        turn = math.atan2(by_route[1], by_route[0]) - math.atan2(straight[1], straight[0])
        late = env.steps >= LATE
        gap = abs(math.degrees(math.atan2(math.sin(turn), math.cos(turn))))
        self.apart.append((late, gap > APART_DEG))
        self.dists.append((late, by_route[2], straight[2]))

    def record(self, env: Any) -> dict[str, Any]:
        """The readings, for the episode's record (run_episode's ``measure``)."""
        return {"apart": self.apart, "dists": self.dists}


Job = tuple[str, int, int, dict[str, Any]]
"""(policy spec, grid size, map seed, env kwargs) of one episode."""


def episode(job: Job) -> dict[str, Any]:
    """One episode of one policy: mjcov-eval's record and the compasses' readings."""
    spec, grid, seed, kwargs = job
    agreement = Agreement()
    return run_episode(spec, grid, seed, env_kwargs=kwargs, measure=agreement.record,
                       watch=agreement)


def summary(spec: str, eps: list[dict[str, Any]]) -> dict[str, Any]:
    """Shares of steps pointing elsewhere and median distances, all steps and late ones."""
    apart = [a for e in eps for a in e["apart"]]
    dists = [d for e in eps for d in e["dists"]]
    return {"spec": spec, "episodes": len(eps), "steps_compared": len(apart),
            "apart": mean([a for _, a in apart]),
            "apart_early": mean([a for late, a in apart if not late]),
            "apart_late": mean([a for late, a in apart if late]),
            "route_m": median([r for _, r, _ in dists]),
            "straight_m": median([s for _, _, s in dists]),
            "route_m_late": median([r for late, r, _ in dists if late]),
            "straight_m_late": median([s for late, _, s in dists if late])}


def main() -> None:
    ap = parser(__doc__, "mjcov-eval policy specs (greedy, ..., or td3:PATH trained with "
                "--compass)", seeds="1000-1004", workers=1)
    policies, eps = run(ap, episode, per_policy=lambda spec: (compass_kwargs(spec),))
    rows = [summary(p, [e for e in eps if e["spec"] == p]) for p in policies]
    print_rows(rows, [("steps", "6d", lambda r: r["steps_compared"]),
                      ("apart %", "8.1f", lambda r: 100 * r["apart"]),
                      ("late %", "7.1f", lambda r: 100 * r["apart_late"]),
                      ("route m", "8.2f", lambda r: r["route_m"]),
                      ("straight m", "10.2f", lambda r: r["straight_m"]),
                      ("late: route", "11.2f", lambda r: r["route_m_late"]),
                      ("straight", "9.2f", lambda r: r["straight_m_late"])])


if __name__ == "__main__":
    main()
