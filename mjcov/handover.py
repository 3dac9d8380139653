"""Training episodes handed over part-covered: a planner drives their first part.

An episode of the training's time limit (factor 1, about 1000 steps at grid 40) ends
near 65% coverage, so a policy trained on such episodes barely sees the late phase that
fills two thirds of an evaluation episode: a robot on mostly covered floor, looking for
the last slivers. HandoverStart lets a classical online planner (mjcov.planned), or the
policy being trained, begin a share of the training episodes and hand the robot over at a coverage drawn per episode,
with the maps the robot built on the way: the policy still starts from what it sensed
itself. The planner's steps are neither stored nor counted; the policy's time limit
counts from the handover (CoverageEnv.hand_over).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

from mjcov.config import check_range
from mjcov.env import CoverageEnv
from mjcov.gridmix import GridSizeMix
from mjcov.planned import PlannerPolicy
from mjcov.policies import ONLINE_PLANNERS

POLICY = "policy"
"""The driver name for the policy being trained: it drives deterministically, as in an
evaluation, so that it hands over the floor its own episodes leave (a planner leaves a
few large regions, the policy many slivers along boxes: scripts/leftovers.py)."""
DRIVERS = (*ONLINE_PLANNERS, POLICY)
"""What may drive a handed-over episode's first part: the planners that see only the
robot's own maps, or the policy itself."""
STEP_FACTOR = 5
"""A planner drives at most this many times the env's time limit before it hands over
(boustrophedon reaches 95% in about 2.6 times it at grid 40)."""
POLICY_STEP_FACTOR = 2
"""The policy drives at most this many time limits: an evaluation episode has three, so
it hands over within the evaluation's late phase even where it stalls short of the goal."""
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


class _OwnPolicy:
    """The policy being trained, with PlannerPolicy's driver interface: it is never done."""

    done = False

    def __init__(self, act: Callable[[np.ndarray], np.ndarray]) -> None:
        self._act = act

    def reset(self, env: gym.Env) -> None:
        """Nothing to bind: the policy sees only the observation."""

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        return self._act(obs)


class HandoverStart(gym.Wrapper):
    """A share of resets continue with ``planner`` driving until the coverage reaches a
    goal drawn uniformly from ``coverage`` = (low, high), then return the observation
    there. ``planner`` is one of DRIVERS; for POLICY, ``policy`` maps an observation to
    the env's action (the trainer's deterministic actor). The driver stops earlier, below
    the range, when it is done or after STEP_FACTOR time limits (POLICY_STEP_FACTOR for
    the policy; none of 40 BA* handovers at grid 40 did); the env's stall and
    time limits do not apply while it drives. An episode that ends while it drives (the
    robot flipped or left the arena, the physics diverged) is reset again plainly, with
    the same seed (without one: a new world). Deterministic given the reset's seed.
    ``info`` after a handover holds ``handover_steps``.

    The planner steps the CoverageEnv itself, under any wrappers between: use it on
    ``gym.make``'s env or a GridSizeMix of them, whose wrappers only check. A start beside
    an obstacle (``start_beside_obstacle``) that is handed over is driven away from, so
    that curriculum's share becomes p x (1 - share)."""

    def __init__(self, env: gym.Env, share: float, planner: str,
                 coverage: tuple[float, float],
                 policy: Callable[[np.ndarray], np.ndarray] | None = None) -> None:
        super().__init__(env)
        goal = coverage_env(env).config.coverage_goal
        low, high = coverage
        if not 0.0 <= low <= high < goal:
            raise ValueError(f"handover coverage={coverage} must satisfy 0 <= low <= high < "
                             f"the env's coverage_goal ({goal})")
        check_range("handover_share", share, 0.0, 1.0)
        if planner not in DRIVERS:  # a known-map planner would drive by the truth
            raise ValueError(f"handover planner={planner!r}; accepted: {', '.join(DRIVERS)}")
        if planner == POLICY and policy is None:
            raise ValueError(f"handover planner={POLICY!r} needs the policy to drive")
        self.share, self.planner, self.coverage = share, planner, (low, high)
        self.policy = policy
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
        own = self.planner == POLICY
        driver = _OwnPolicy(self.policy) if own else PlannerPolicy(self.planner)
        driver.reset(base)
        limit = (POLICY_STEP_FACTOR if own else STEP_FACTOR) * base.max_episode_steps
        steps = 0
        while info["coverage"] < goal and steps < limit:
            action = driver.act(obs, info)
            if driver.done:
                break
            obs, _, terminated, _, info = base.step(action)  # its truncations do not apply
            steps += 1
            if terminated or info["physics_unstable"]:
                return None
        obs, info = base.hand_over()
        return obs, info | {"handover_steps": steps}
