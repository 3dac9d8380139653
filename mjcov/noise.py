"""Exploration noise for the learner's actions (pure numpy).

Fujimoto's TD3 adds independent Gaussian noise to each action. Around a saturated action
that noise averages out within a few steps, so a robot pressed into a box hardly ever
tries to back off. Correlated noise (an AR(1) process: a discretised Ornstein-Uhlenbeck
process, as in the DDPG paper) keeps its sign for about ``1 / (1 - rho)`` steps, long
enough to turn or reverse, with the same stationary std.
"""

from __future__ import annotations

import math

import numpy as np


class ExplorationNoise:
    """x_0 = sigma e_0, x_t = rho x_{t-1} + sqrt(1 - rho^2) sigma e_t, e_t ~ N(0, I).

    Every x_t has std ``sigma``; neighbouring steps have correlation ``rho``. With rho = 0
    this draws exactly what ``rng.normal(0, sigma, dim)`` would (independent noise).
    ``reset()`` starts a new episode's sequence.
    """

    def __init__(self, dim: int, sigma: float, rho: float, rng: np.random.Generator) -> None:
        if not 0.0 <= rho < 1.0:
            raise ValueError(f"noise correlation rho={rho!r} is out of range: accepted [0, 1)")
        self.dim, self.sigma, self.rho, self.rng = dim, sigma, rho, rng
        self._scale = math.sqrt(1.0 - rho * rho) * sigma
        self.state: np.ndarray | None = None

    def reset(self) -> None:
        """Forget the previous episode: the next sample is drawn fresh."""
        self.state = None

    def __call__(self) -> np.ndarray:
        """The next noise vector (float64, shape ``(dim,)``)."""
        if self.state is None or self.rho == 0.0:
            self.state = self.rng.normal(0.0, self.sigma, self.dim)
        else:
            self.state = self.rho * self.state + self._scale * self.rng.standard_normal(self.dim)
        return self.state
