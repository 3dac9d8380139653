"""Training episodes handed over part-covered: a driver takes their first part.

An episode of the training's time limit (factor 1, about 1000 steps at grid 40) ends
near 65% coverage, so a policy trained on such episodes barely sees the late phase that
fills two thirds of an evaluation episode: a robot on mostly covered floor, looking for
the last slivers. HandoverStart lets a driver begin a share of the training episodes:
a classical online planner (mjcov.planned), or the policy being trained. It hands the
robot over at a coverage drawn per episode, with the maps the robot built on the way:
the policy still starts from what it sensed itself. The driver's steps are neither
stored nor counted; the policy's time limit counts from the handover
(CoverageEnv.hand_over).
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
from mjcov.policies import HANDOVER_DRIVERS, OWN_POLICY

STEP_FACTOR = 5
"""A planner drives at most this many times the env's time limit before it hands over
(boustrophedon reaches 95% in about 2.6 times it at grid 40)."""
POLICY_STEP_FACTOR = 2
"""The policy (never done, and deterministic: where it stalls it stays) drives at most
this many of the env's time limits: with the recipe's training factor 1 and the
benchmark's 3, it hands over within the first two thirds of an evaluation episode."""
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
        """The policy's action for ``obs``."""
        return self._act(obs)


class HandoverStart(gym.Wrapper):
    """A share of resets continue with a driver until the coverage reaches a goal drawn
    uniformly from ``coverage`` = (low, high), then return the observation there.

    ``planner`` is one of HANDOVER_DRIVERS. A planner stops earlier, below the range, when
    it is done or after STEP_FACTOR time limits (none of 40 BA* handovers at grid 40 did).
    OWN_POLICY drives with ``policy``, which maps an observation to the env's action (the
    trainer's deterministic actor); it stops only after POLICY_STEP_FACTOR time limits.
    The env's stall and time limits do not apply while a driver drives. An episode that
    ends on the way (the robot flipped or left the arena, the physics diverged) is reset
    again plainly, with the same seed (without one: a new world). Deterministic given the
    reset's seed (for OWN_POLICY: and the policy's weights). ``info`` after a handover
    holds ``handover_steps``.

    The driver steps the CoverageEnv itself, under any wrappers between: use it on
    ``gym.make``'s env or a GridSizeMix of them, whose wrappers only check. A start beside
    an obstacle (``start_beside_obstacle``) that is handed over is driven away from, so
    that curriculum's share becomes p x (1 - share). Before a run's learning starts the
    actor barely moves: its handovers come at the cap, on mostly uncovered floor."""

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
        if planner not in HANDOVER_DRIVERS:  # a known-map planner would drive by the truth
            raise ValueError(f"handover planner={planner!r}; accepted: "
                             f"{', '.join(HANDOVER_DRIVERS)}")
        if planner == OWN_POLICY and policy is None:
            raise ValueError(f"handover planner={OWN_POLICY!r} needs the policy to drive")
        self.share, self.planner, self.coverage = share, planner, (low, high)
        if planner == OWN_POLICY:  # the driver, and how many time limits it may drive
            self._driver, self._step_factor = lambda: _OwnPolicy(policy), POLICY_STEP_FACTOR
        else:
            self._driver, self._step_factor = lambda: PlannerPolicy(planner), STEP_FACTOR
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
        """The driver drives to ``goal``; the handed-over (obs, info), or None if the
        episode ended on the way."""
        base = coverage_env(self.env)
        driver = self._driver()
        driver.reset(base)
        limit = self._step_factor * base.max_episode_steps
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
