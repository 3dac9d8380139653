"""A native vector env: several worlds stepped together on a thread pool.

``mujoco.mj_step`` releases the GIL, so the physics of the worlds (about 3/4 of an env
step) runs in parallel while the Python sensing of one world overlaps the physics of
another. Measured here this beats both one env and Gymnasium's AsyncVectorEnv (whose
pipes and pickling cost more than the physics on 2 cores); see docs/benchmarks.md.
Gymnasium's ``make_vec("MjCoverage-v0", num_envs=n)`` builds it.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from mjcov.env import CoverageEnv


class CoverageVectorEnv(gym.vector.VectorEnv):
    """``num_envs`` CoverageEnvs with Gymnasium 1.x next-step autoreset.

    After an episode ends, the next ``step`` resets that world (ignoring its action) and
    returns the first observation of the new episode with reward 0, as Gymnasium's own
    vector envs do by default. Sub-env ``i`` seeded with ``seed + i``.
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
        self._chunks = [list(range(num_envs))[k::threads] for k in range(threads)]
        self._pool = ThreadPoolExecutor(max_workers=threads - 1) if threads > 1 else None
        self._done = np.zeros(num_envs, dtype=bool)
        self._results: list[Any] = [None] * num_envs

    def _map(self, fn) -> None:
        """Run ``fn(i)`` for every world, the chunks in parallel."""
        def run(chunk: list[int]) -> None:
            for i in chunk:
                fn(i)
        futures = [self._pool.submit(run, c) for c in self._chunks[1:]] if self._pool else []
        run(self._chunks[0])
        for f in futures:
            f.result()

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        seeds = seed if isinstance(seed, list) else [
            None if seed is None else seed + i for i in range(self.num_envs)]
        if len(seeds) != self.num_envs:
            raise ValueError(f"reset got {len(seeds)} seeds for {self.num_envs} envs")
        self._map(lambda i: self._results.__setitem__(
            i, self.envs[i].reset(seed=seeds[i], options=options)))
        self._done[:] = False
        obs = np.stack([r[0] for r in self._results])
        infos: dict[str, Any] = {}
        for i, (_, info) in enumerate(self._results):
            infos = self._add_info(infos, info, i)
        return obs, infos

    def step(self, actions):
        actions = np.asarray(actions)
        if actions.shape != self.action_space.shape:
            raise ValueError(f"actions must have shape {self.action_space.shape}; got {actions.shape}")

        def one(i: int) -> None:
            if self._done[i]:
                obs, info = self.envs[i].reset()
                self._results[i] = (obs, 0.0, False, False, info)
            else:
                self._results[i] = self.envs[i].step(actions[i])

        self._map(one)
        obs = np.stack([r[0] for r in self._results])
        rewards = np.array([r[1] for r in self._results], dtype=np.float64)
        terminated = np.array([r[2] for r in self._results], dtype=bool)
        truncated = np.array([r[3] for r in self._results], dtype=bool)
        self._done = terminated | truncated
        infos: dict[str, Any] = {}
        for i, r in enumerate(self._results):
            infos = self._add_info(infos, r[4], i)
        return obs, rewards, terminated, truncated, infos

    def render(self):
        return tuple(env.render() for env in self.envs)

    def close_extras(self, **kwargs: Any) -> None:
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None
        for env in self.envs:
            env.close()
