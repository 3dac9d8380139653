"""Training episodes handed over part-covered: a planner drives their first part.

An episode of the training's time limit (factor 1, about 1000 steps at grid 40) ends
near 65% coverage, so a policy trained on such episodes barely sees the late phase that
fills two thirds of an evaluation episode: a robot on mostly covered floor, looking for
the last slivers. HandoverStart lets a classical online planner (mjcov.planned) begin a
share of the training episodes and hand the robot over at a coverage drawn per episode,
with the maps the robot built on the way: the policy still starts from what it sensed
itself. The planner's steps are neither stored nor counted; the policy's time limit
counts from the handover (CoverageEnv.hand_over).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from mjcov.config import check_range
from mjcov.env import CoverageEnv
from mjcov.gridmix import GridSizeMix
from mjcov.planned import PlannerPolicy
from mjcov.policies import ONLINE_PLANNERS

STEP_FACTOR = 5
"""The planner drives at most this many times the env's time limit before it hands over
(boustrophedon reaches 95% in about 2.6 times it at grid 40)."""
RNG_STREAM = 0x68616E64
"""Second word ("hand") of the seed of a reset's handover draws, ``[seed, RNG_STREAM]``:
a stream apart from the env's own, which draws from ``seed`` alone."""


def coverage_env(env: gym.Env) -> CoverageEnv:
    """The CoverageEnv under ``env``'s wrappers (for a GridSizeMix: the one last reset)."""
    base = env.unwrapped
    if isinstance(base, GridSizeMix):
        base = base.current.unwrapped
    if not isinstance(base, CoverageEnv):
        raise ValueError(f"a handover start needs MjCoverage-v0; got {type(base).__name__}")
    return base


class HandoverStart(gym.Wrapper):
    """A share of resets continue with ``planner`` driving until the coverage reaches a
    goal drawn uniformly from ``coverage`` = (low, high), then return the observation
    there. The planner stops earlier, below the range, when it is done or after
    STEP_FACTOR time limits (none of 40 handovers at grid 40 did); the env's stall and
    time limits do not apply while it drives. An episode that ends while it drives (the
    robot flipped or left the arena, the physics diverged) is reset again plainly, with
    the same seed (without one: a new world). Deterministic given the reset's seed.
    ``info`` after a handover holds ``handover_steps``.

    The planner steps the CoverageEnv itself, under any wrappers between: use it on
    ``gym.make``'s env or a GridSizeMix of them, whose wrappers only check. A start beside
    an obstacle (``start_beside_obstacle``) that is handed over is driven away from, so
    that curriculum's share becomes p x (1 - share)."""

    def __init__(self, env: gym.Env, share: float, planner: str,
                 coverage: tuple[float, float]) -> None:
        super().__init__(env)
        goal = coverage_env(env).config.coverage_goal
        low, high = coverage
        if not 0.0 <= low <= high < goal:
            raise ValueError(f"handover coverage={coverage} must satisfy 0 <= low <= high < "
                             f"the env's coverage_goal ({goal})")
        check_range("handover_share", share, 0.0, 1.0)
        if planner not in ONLINE_PLANNERS:  # a known-map planner would drive by the truth
            raise ValueError(f"handover planner={planner!r}; accepted: "
                             f"{', '.join(ONLINE_PLANNERS)}")
        self.share, self.planner, self.coverage = share, planner, (low, high)
        self._rng = np.random.default_rng(RNG_STREAM)

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        if seed is not None:
            self._rng = np.random.default_rng([seed, RNG_STREAM])
        if not self.share or self._rng.random() >= self.share:
            return obs, info
        handed = self._drive(obs, info, self._rng.uniform(*self.coverage))
        return handed if handed is not None else self.env.reset(seed=seed, options=options)

    def _drive(self, obs: np.ndarray, info: dict[str, Any],
               goal: float) -> tuple[np.ndarray, dict[str, Any]] | None:
        """The planner drives to ``goal``; the handed-over (obs, info), or None if the
        episode ended on the way."""
        base = coverage_env(self.env)
        driver = PlannerPolicy(self.planner)
        driver.reset(base)
        steps = 0
        while info["coverage"] < goal and steps < STEP_FACTOR * base.max_episode_steps:
            action = driver.act(obs, info)
            if driver.done:
                break
            obs, _, terminated, _, info = base.step(action)  # its truncations do not apply
            steps += 1
            if terminated or info["physics_unstable"]:
                return None
        obs, info = base.hand_over()
        return obs, info | {"handover_steps": steps}
