"""The border a policy leaves: replay evaluation episodes with the border between covered
and uncovered reachable floor measured at the end (docs/learning-log.md, twelfth session).

    python scripts/border_at_end.py td3:runs/td3-border-s2/checkpoints/step-700000.pt \
        td3:assets/checkpoints/td3_grid40.pt --seeds 1000-1019

Each episode is mjcov-eval's (``mjcov.evaluate.run_episode``) on the same seed and
grid; the border is counted on its last state (``mjcov.coverage.count_border``). Prints
one JSON line per policy, then a table: mean coverage, border length (m), uncovered
reachable area (m²) and border per uncovered m² (more compact uncovered pieces give less).
"""

from __future__ import annotations

from typing import Any

from mjcov.coverage import count_border
from mjcov.evaluate import run_episode

from _episodes import mean, parser, print_rows, run  # beside this script


def left_uncovered(env) -> dict[str, float]:
    """What an episode leaves: the border's length (m) and the uncovered reachable area (m²)."""
    border = count_border(env.grid.covered_grid(), env.layout.reachable)
    return {"border_m": border * env.config.world.cell_size,
            "uncovered_m2": (1.0 - env.grid.coverage) * env.layout.reachable_area}


def episode(job: tuple[str, int, int]) -> dict[str, Any]:
    """One episode of one policy: mjcov-eval's record and what it leaves uncovered."""
    spec, grid, seed = job
    return run_episode(spec, grid, seed, measure=left_uncovered)


def summary(spec: str, eps: list[dict[str, Any]]) -> dict[str, Any]:
    """Means over one policy's episodes (border per m² over those that left floor)."""
    return {"spec": spec, "episodes": len(eps), "coverage": mean(e["coverage"] for e in eps),
            "border_m": mean(e["border_m"] for e in eps),
            "uncovered_m2": mean(e["uncovered_m2"] for e in eps),
            "border_per_uncovered_m2": mean(
                e["border_m"] / e["uncovered_m2"] for e in eps if e["uncovered_m2"] > 0)}


def main() -> None:
    ap = parser(__doc__, "mjcov-eval policy specs (td3:PATH, boustrophedon, ...)",
                seeds="1000-1019", workers=2)
    policies, eps = run(ap, episode)
    rows = [summary(p, [e for e in eps if e["spec"] == p]) for p in policies]
    print_rows(rows, [("cov %", "6.1f", lambda r: 100 * r["coverage"]),
                      ("border m", "9.1f", lambda r: r["border_m"]),
                      ("uncov m2", "9.2f", lambda r: r["uncovered_m2"]),
                      ("m per m2", "9.1f", lambda r: r["border_per_uncovered_m2"])])


if __name__ == "__main__":
    main()
