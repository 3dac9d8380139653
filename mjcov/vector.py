"""A native vector env: the physics of all its worlds stepped together, off the GIL.

The physics (about 3/4 of an env step) of every world runs in one ``mujoco.batch`` call
on MuJoCo's own C thread pool (mjcov.batchphysics); sensing, coverage and reward then
finish each world in Python. Gymnasium's ``make_vec("MjCoverage-v0", num_envs=n)``
builds it. Measured figures are in docs/benchmarks.md.
"""

from __future__ import annotations

import os
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from mjcov.batchphysics import BatchPhysics
from mjcov.env import CoverageEnv


class CoverageVectorEnv(gym.vector.VectorEnv):
    """``num_envs`` CoverageEnvs with Gymnasium 1.x next-step autoreset.

    After an episode ends, the next ``step`` resets that world (ignoring its action) and
    returns the first observation of the new episode with reward 0, as Gymnasium's own
    vector envs do by default. Sub-env ``i`` is seeded with ``seed + i``. Every world
    steps exactly as a single CoverageEnv would (tested).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": ["rgb_array"]}

    def __init__(self, num_envs: int, num_threads: int | None = None, **kwargs: Any) -> None:
        if not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs={num_envs!r} must be an integer >= 1")
        self.num_envs = num_envs
        self.envs = [CoverageEnv(**kwargs) for _ in range(num_envs)]
        self.render_mode = self.envs[0].render_mode
        self.single_observation_space = self.envs[0].observation_space
        self.single_action_space = self.envs[0].action_space
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        threads = num_threads or min(num_envs, os.cpu_count() or 1)
        self.physics = BatchPhysics(self.envs, threads)
        self._done = np.zeros(num_envs, dtype=bool)

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        seeds = seed if isinstance(seed, list) else [
            None if seed is None else seed + i for i in range(self.num_envs)]
        if len(seeds) != self.num_envs:
            raise ValueError(f"reset got {len(seeds)} seeds for {self.num_envs} envs")
        results = [env.reset(seed=s, options=options) for env, s in zip(self.envs, seeds)]
        self.physics.load(list(range(self.num_envs)))
        self._done[:] = False
        infos: dict[str, Any] = {}
        for i, (_, info) in enumerate(results):
            infos = self._add_info(infos, info, i)
        return np.stack([r[0] for r in results]), infos

    def step(self, actions):
        actions = np.asarray(actions)
        if actions.shape != self.action_space.shape:
            raise ValueError(f"actions must have shape {self.action_space.shape}; got {actions.shape}")
        controls = {i: env.begin_step(actions[i])
                    for i, env in enumerate(self.envs) if not self._done[i]}
        unstable = self.physics.step(controls) if controls else {}
        results, resets = [], []
        for i, env in enumerate(self.envs):
            if self._done[i]:
                obs, info = env.reset()
                results.append((obs, 0.0, False, False, info))
                resets.append(i)
            else:
                results.append(env.finish_step(unstable[i]))
        if resets:
            self.physics.load(resets)
        terminated = np.array([r[2] for r in results], dtype=bool)
        truncated = np.array([r[3] for r in results], dtype=bool)
        self._done = terminated | truncated
        infos: dict[str, Any] = {}
        for i, r in enumerate(results):
            infos = self._add_info(infos, r[4], i)
        return (np.stack([r[0] for r in results]), np.array([r[1] for r in results]),
                terminated, truncated, infos)

    def render(self):
        return tuple(env.render() for env in self.envs)

    def close_extras(self, **kwargs: Any) -> None:
        for env in self.envs:
            env.close()
