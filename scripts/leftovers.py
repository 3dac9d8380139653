"""What floor a policy has left when it reaches a coverage level: along the boxes and
walls, or in whole regions? (docs/learning-log.md, twenty-fourth session: handover starts.)

    python scripts/leftovers.py td3:assets/checkpoints/td3_grid40.pt boustrophedon \\
        --seeds 1000-1019 --level 0.8

Each episode is mjcov-eval's (``mjcov.evaluate.run_episode``) on the same map seed. At
the first step where the coverage reaches --level, the uncovered reachable floor is
measured: the share of it within --near metres of a box or the arena's wall, how many
4-connected pieces it is in, and the shares in small pieces (under 10 cells) and in the
largest piece. Prints one JSON line per policy (means over the episodes that reached the
level), then a table.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mjcov.config import check_range
from mjcov.evaluate import run_episode
from mjcov.worldgen import component_labels, dilate_disc

from _episodes import means, parser, print_rows, run  # beside this script

FIELDS = ("near_share", "pieces", "small_share", "largest_share")
"""What leftover_stats measures."""
SMALL_PIECE = 10
"""Cells below which a piece of uncovered floor counts as small: about 0.1 m² at 0.1 m
cells, less than the footprint's disc of 0.3 m (0.07 m²) plus a ring."""


def leftover_stats(uncovered: np.ndarray, occupancy: np.ndarray,
                   near_cells: float) -> dict[str, float]:
    """The uncovered cells' share within ``near_cells`` cell widths of an occupied cell or
    of the grid's edge, their number of 4-connected pieces, and the shares in pieces of
    fewer than SMALL_PIECE cells and in the largest piece (all 0 when nothing is
    uncovered)."""
    total = int(uncovered.sum())
    if not total:
        return dict.fromkeys(FIELDS, 0.0)
    walled = np.pad(occupancy, 1, constant_values=True)  # the wall just outside the grid
    near = dilate_disc(walled, near_cells)[1:-1, 1:-1]
    labels = component_labels(uncovered)
    sizes = np.bincount(labels[labels > 0])[1:]  # the size of each piece
    return {"near_share": float((uncovered & near).sum()) / total,
            "pieces": float(labels.max()),
            "small_share": float(sizes[sizes < SMALL_PIECE].sum()) / total,
            "largest_share": float(sizes.max()) / total}


class AtLevel:
    """After the reset and each step: the leftovers the first time coverage >= level."""

    def __init__(self, level: float, near_m: float) -> None:
        self.level, self.near_m = level, near_m
        self.stats: dict[str, float] | None = None

    def __call__(self, env: Any) -> None:
        if self.stats is None and env.grid.coverage >= self.level:
            uncovered = env.layout.reachable & ~env.grid.covered_grid()
            near = self.near_m / env.config.world.cell_size
            self.stats = leftover_stats(uncovered, env.layout.occupancy, near)
            self.stats["at_step"] = float(env.steps)


def episode(job: tuple[str, int, int, float, float]) -> dict[str, Any]:
    """One episode of one policy, with its leftovers at the level (None: not reached)."""
    spec, grid, seed, level, near_m = job
    seen = AtLevel(level, near_m)
    rec = run_episode(spec, grid, seed, watch=seen)
    return rec | {"leftovers": seen.stats}


def summary(spec: str, eps: list[dict[str, Any]]) -> dict[str, Any]:
    """Means over one policy's episodes that reached the level."""
    got = [e["leftovers"] for e in eps if e["leftovers"] is not None]
    return {"spec": spec, "episodes": len(eps), "reached": len(got)} | means(
        got, (*FIELDS, "at_step"))  # NaN (JSON null) where none reached it


def main() -> None:
    ap = parser(__doc__, "mjcov-eval policy specs (td3:PATH, boustrophedon, ...)",
                seeds="1000-1019", workers=2)
    ap.add_argument("--level", type=float, default=0.8,
                    help="coverage at which the leftovers are measured (0.01-0.99)")
    ap.add_argument("--near", type=float, default=0.3,
                    help="metres from a box or wall that count as along it (0-2)")

    def level_and_near(args: Any) -> tuple[float, float]:
        check_range("level", args.level, 0.01, 0.99)
        check_range("near", args.near, 0.0, 2.0)
        return args.level, args.near

    policies, eps = run(ap, episode, shared=level_and_near)
    rows = [summary(p, [e for e in eps if e["spec"] == p]) for p in policies]
    print_rows(rows, [("reached", "7d", lambda r: r["reached"]),
                      ("at step", "7.0f", lambda r: r["at_step"]),
                      ("near %", "6.1f", lambda r: 100 * r["near_share"]),
                      ("pieces", "6.1f", lambda r: r["pieces"]),
                      ("small %", "7.1f", lambda r: 100 * r["small_share"]),
                      ("largest %", "9.1f", lambda r: 100 * r["largest_share"])])


if __name__ == "__main__":
    main()
