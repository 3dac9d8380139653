"""Render docs/img/world.png: a generated world after a short bounce-heuristic drive.

    python scripts/make_env_figure.py [--seed 3] [--steps 800] [--out docs/img/world.png]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import imageio.v3 as iio
import numpy as np

import mjcov
from mjcov.cli._args import int_in

OUT = Path(__file__).resolve().parent.parent / "docs" / "img" / "world.png"


def bounce(ranges: np.ndarray, max_range: float) -> np.ndarray:
    """Drive ahead; turn on the spot towards the open side when the front is near."""
    n = len(ranges)
    front = min(ranges[0], ranges[1], ranges[-1])
    if front > 0.35:
        return np.array([1.0, 1.0], np.float32)
    left, right = ranges[1: n // 2].mean(), ranges[n // 2 + 1:].mean()
    return np.array([-0.6, 0.6] if left > right else [0.6, -0.6], np.float32)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seed", type=int_in(0, 2**31 - 1), default=3, help="world seed")
    p.add_argument("--steps", type=int_in(0, 100_000), default=800,
                   help="env steps the bounce heuristic drives before the picture")
    p.add_argument("--out", type=Path, default=OUT, help="PNG to write (default: %(default)s)")
    a = p.parse_args()
    env = gym.make(mjcov.ENV_ID, render_mode="rgb_array", width=600, height=600,
                   grid_size=60, num_obstacles=8)
    _, info = env.reset(seed=a.seed)
    for _ in range(a.steps):
        _, _, te, tr, info = env.step(bounce(info["ranges"], 2.0))
        if te or tr:
            break
    a.out.parent.mkdir(parents=True, exist_ok=True)
    iio.imwrite(a.out, env.render())
    print(f"wrote {a.out}: coverage {info['coverage']:.1%}, path {info['path_length']:.1f} m")


if __name__ == "__main__":
    main()
