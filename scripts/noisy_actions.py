"""A policy's actions with Gaussian noise added: does a deterministic policy stop because
it stands in a fixed point (an unchanging observation gives the same action again), or
because it has nowhere to go? (docs/learning-log.md, fourteenth session.)

    python scripts/noisy_actions.py td3:assets/checkpoints/td3_grid40.pt --sigmas 0 0.1 0.3

Each episode is mjcov-eval's (``mjcov.evaluate.run_episode``) on the same seed and grid,
with N(0, sigma) added to each wheel action and the sum clipped to [-1, 1]; the noise is
seeded by the map seed, so a run repeats. Sigma 0 is mjcov-eval's own episode. Prints one
JSON line per policy and sigma, then a table: mean coverage, stopped steps (standing or
turning on the spot, ``mjcov.metrics.stopped_steps``), contact onsets and path length.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mjcov.config import check_range
from mjcov.evaluate import run_episode

from _episodes import means, parser, print_rows, run  # beside this script


class Noise:
    """Adds seeded N(0, sigma) to each action and clips the sum to the action box."""

    def __init__(self, sigma: float, seed: int) -> None:
        self.sigma, self.rng = sigma, np.random.default_rng(seed)

    def __call__(self, action: Any) -> np.ndarray:
        a = np.asarray(action, dtype=float)
        return np.clip(a + self.rng.normal(0.0, self.sigma, a.shape), -1.0, 1.0)


def episodes(job: tuple[str, int, int, tuple[float, ...]]) -> list[dict[str, Any]]:
    """One map's episodes of one policy, one for each sigma of noise on its actions."""
    spec, grid, seed, sigmas = job
    return [run_episode(spec, grid, seed, perturb=Noise(s, seed) if s > 0 else None)
            | {"sigma": s} for s in sigmas]


def checked(sigmas: list[float]) -> tuple[float, ...]:
    """The sigmas, each in [0, 2] (ValueError naming the bad one)."""
    for s in sigmas:
        check_range("sigma", s, 0.0, 2.0)
    return tuple(dict.fromkeys(sigmas))


def summary(spec: str, sigma: float, eps: list[dict[str, Any]]) -> dict[str, Any]:
    """Means over one policy's episodes at one sigma."""
    return {"spec": spec, "sigma": sigma, "episodes": len(eps)} | means(
        eps, ("coverage", "stopped_steps", "collisions", "path_length_m"))


def main() -> None:
    ap = parser(__doc__, "mjcov-eval policy specs (td3:PATH, greedy, ...)",
                seeds="1000-1049", workers=2)
    ap.add_argument("--sigmas", type=float, nargs="+", default=[0.0, 0.1, 0.3],
                    help="standard deviations of the noise on each action (0-2; 0: none)")
    _, per_map = run(ap, episodes, shared=lambda args: (checked(args.sigmas),))
    eps = [e for map_eps in per_map for e in map_eps]
    runs = dict.fromkeys((e["spec"], e["sigma"]) for e in eps)  # in the order they ran
    rows = [summary(p, s, [e for e in eps if (e["spec"], e["sigma"]) == (p, s)])
            for p, s in runs]
    print_rows(rows, [("sigma", "5.2f", lambda r: r["sigma"]),
                      ("cov %", "6.1f", lambda r: 100 * r["coverage"]),
                      ("stopped", "8.0f", lambda r: r["stopped_steps"]),
                      ("contacts", "8.1f", lambda r: r["collisions"]),
                      ("length m", "8.1f", lambda r: r["path_length_m"])])


if __name__ == "__main__":
    main()
