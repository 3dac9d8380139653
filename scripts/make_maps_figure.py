"""Render docs/img/maps_open.png: the robot's own maps, every channel at three scales.

BA* drives held-out map 1000 with ``open_map=True`` for --steps steps; the figure shows
the whole of each level (the observation crops a window of it around the robot): the
covered share, the sensed-obstacle share and the open channel (seen free, not covered
yet, max-pooled), and the true map's uncovered reachable floor for comparison.

    python scripts/make_maps_figure.py [--seed 1000] [--steps 1500]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mjcov.cli._args import int_in  # noqa: E402
from mjcov.coverage import map_channels  # noqa: E402
from mjcov.env import CoverageEnv  # noqa: E402
from mjcov.planned import PlannerPolicy  # noqa: E402
from mjcov.rollout import rollout  # noqa: E402

OUT = Path(__file__).resolve().parent.parent / "docs" / "img" / "maps_open.png"
SCALES = (1, 4, 16)


def drive(seed: int, steps: int) -> CoverageEnv:
    """The env after BA* has driven ``steps`` steps of map ``seed``."""
    env = CoverageEnv(grid_size=40, open_map=True, map_size=6, map_scales=SCALES)
    rollout(env, PlannerPolicy("boustrophedon"), seed=seed, max_steps=steps)
    return env


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seed", type=int_in(0, 2**31 - 1), default=1000,
                   help="map seed (held-out: 1000-1049)")
    p.add_argument("--steps", type=int_in(0, 100_000), default=1500,
                   help="env steps BA* drives first")
    p.add_argument("--out", type=Path, default=OUT, help="PNG to write")
    a = p.parse_args()
    env = drive(a.seed, a.steps)
    maps, n = env.maps, env.config.world.grid_size
    names = map_channels(True)
    fig, axes = plt.subplots(len(SCALES), len(names) + 1, figsize=(10, 7.5))
    for row, (s, level) in enumerate(zip(SCALES, maps.levels)):
        k = -(-n // s)
        for col, name in enumerate(names):
            ax = axes[row, col]
            ax.imshow(level[col, maps.pad:maps.pad + k, maps.pad:maps.pad + k].T,
                      origin="lower", vmin=0, vmax=1, cmap="viridis")
            ax.set_title(f"{name}, scale {s}", fontsize=9)
        todo = env.layout.reachable & ~env.grid.covered_grid()
        blocks = np.zeros((k * s, k * s), bool)
        blocks[:n, :n] = todo
        axes[row, -1].imshow(blocks.reshape(k, s, k, s).any(axis=(1, 3)).T, origin="lower",
                             vmin=0, vmax=1, cmap="viridis")
        axes[row, -1].set_title(f"true uncovered floor, scale {s}", fontsize=9)
    for ax in axes.flat:
        ax.set_xticks([])
        ax.set_yticks([])
    in_boxes = int((maps.open & env.layout.occupancy.ravel()).sum())
    fig.suptitle(f"BA* on map {a.seed} after {env.steps} steps: {env.grid.coverage:.1%} "
                 f"covered; {int(maps.open.sum())} open cells ({in_boxes} inside a box), "
                 f"{int(todo.sum())} uncovered reachable", fontsize=10)
    fig.tight_layout()
    a.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(a.out, dpi=90)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
