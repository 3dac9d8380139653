"""Exploration noise for the learner's actions (pure numpy).

Fujimoto's TD3 adds independent Gaussian noise to each action. Around a saturated action
that noise averages out within a few steps, so a robot pressed into a box hardly ever
tries to back off. Correlated noise (an AR(1) process: a discretised Ornstein-Uhlenbeck
process, as in the DDPG paper) keeps its sign for about ``1 / (1 - rho)`` steps, long
enough to turn or reverse, with the same stationary std.
"""

from __future__ import annotations

import math
from collections.abc import Callable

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


class StuckBursts:
    """Random pushes for a stuck robot: after ``after`` steps in a row without progress,
    one uniform random action held for ``length`` steps.

    White or correlated noise around a saturated action (pressed into a box) never
    reverses; a held random action often does, and the replay then holds what backing off
    is worth. ``after`` = 0 turns it off (no random draws at all). Collection only: the
    evaluated policy is the actor's own.
    """

    def __init__(self, dim: int, after: int, length: int, rng: np.random.Generator) -> None:
        self.dim, self.after, self.length, self.rng = dim, after, length, rng
        self.held = np.zeros(dim)
        self.reset()

    def reset(self) -> None:
        """A new episode: no stall counted, no burst under way."""
        self.stalled, self.left = 0, 0

    def observe(self, progressed: bool) -> None:
        """Record whether the last step made progress (e.g. covered new floor)."""
        self.stalled = 0 if progressed else self.stalled + 1

    def __call__(self) -> np.ndarray | None:
        """The burst's action for this step, or None to let the policy act."""
        if self.left:
            self.left -= 1
            return self.held
        if self.after and self.stalled >= self.after:
            self.held = self.rng.uniform(-1.0, 1.0, self.dim)
            self.left, self.stalled = self.length - 1, 0
            return self.held
        return None


class Exploration:
    """How the collecting policy departs from the actor: stuck bursts, else the actor's
    action plus exploration noise, clipped to [-1, 1]. Progress is new coverage, read
    from the env's ``info["coverage"]`` (needed only when bursts are on)."""

    def __init__(self, noise: ExplorationNoise, bursts: StuckBursts) -> None:
        self.noise, self.bursts = noise, bursts
        self.coverage = 0.0

    def reset(self, info: dict) -> None:
        """A new episode, with the info of its reset."""
        if self.bursts.after and "coverage" not in info:
            raise ValueError(f"stuck_steps={self.bursts.after} needs an env whose info holds "
                             f"'coverage' (as MjCoverage-v0's does); use 0 with this env")
        self.noise.reset()
        self.bursts.reset()
        self.coverage = info.get("coverage", 0.0)

    def __call__(self, act: Callable[[], np.ndarray]) -> np.ndarray:
        """This step's action; ``act()`` (the actor's) is called only when it is used."""
        burst = self.bursts()
        if burst is not None:
            return burst
        return np.clip(act() + self.noise(), -1.0, 1.0)

    def observe(self, info: dict) -> None:
        """After the step: did it cover new floor?"""
        if self.bursts.after:
            coverage = info["coverage"]
            self.bursts.observe(coverage > self.coverage)
            self.coverage = coverage
