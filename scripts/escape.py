"""How a policy gets away from a box: short episodes that start beside a box or wall,
facing it, as the recovery curriculum's do (docs/learning-log.md, twenty-third session).

    python scripts/escape.py td3:assets/checkpoints/td3_grid40.pt --seeds 1000-1049

Each episode is mjcov-eval's (``mjcov.evaluate.run_episode``) on the same map seed, with
``start_beside_obstacle=1`` (so every episode starts beside an obstacle) and cut after
--steps steps. Prints one JSON line per policy, then a table: the steps spent touching a
box or wall, the contact onsets, how far the robot got from its start (m) and the
coverage it reached.
"""

from __future__ import annotations

import math
from typing import Any

from mjcov.config import check_range
from mjcov.evaluate import run_episode

from _episodes import means, parser, print_rows, run  # beside this script


class Contacts:
    """After the reset and each step: whether the robot touches something, and where it is."""

    def __init__(self) -> None:
        self.touching: list[bool] = []
        self.path: list[tuple[float, float]] = []

    def __call__(self, env: Any) -> None:
        self.touching.append(env.sim.in_contact())
        self.path.append(env.pose[:2])


def episode(job: tuple[str, int, int, int]) -> dict[str, Any]:
    """One short episode of one policy from a start beside an obstacle."""
    spec, grid, seed, steps = job
    seen = Contacts()
    rec = run_episode(spec, grid, seed, max_steps=steps, watch=seen,
                      env_kwargs={"start_beside_obstacle": 1.0})
    (x0, y0), (x1, y1) = seen.path[0], seen.path[-1]
    return rec | {"contact_steps": sum(seen.touching[1:]), "away_m": math.hypot(x1 - x0, y1 - y0)}


def summary(spec: str, eps: list[dict[str, Any]]) -> dict[str, Any]:
    """Means over one policy's episodes."""
    return {"spec": spec, "episodes": len(eps)} | means(
        eps, ("steps", "contact_steps", "collisions", "away_m", "coverage"))


def main() -> None:
    ap = parser(__doc__, "mjcov-eval policy specs (td3:PATH, greedy, ...)",
                seeds="1000-1049", workers=2)
    ap.add_argument("--steps", type=int, default=100,
                    help="env steps per episode (1-100000; 100: 10 s)")

    def steps(args: Any) -> tuple[int]:
        check_range("steps", args.steps, 1, 100_000, integer=True)
        return (args.steps,)

    policies, eps = run(ap, episode, shared=steps)
    rows = [summary(p, [e for e in eps if e["spec"] == p]) for p in policies]
    print_rows(rows, [("touching", "8.1f", lambda r: r["contact_steps"]),
                      ("contacts", "8.2f", lambda r: r["collisions"]),
                      ("away m", "7.2f", lambda r: r["away_m"]),
                      ("cov %", "6.1f", lambda r: 100 * r["coverage"])])


if __name__ == "__main__":
    main()
