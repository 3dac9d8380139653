"""Training maps of several grid sizes: a curriculum over map size (issue 6).

The policy's observation does not grow with the arena (egocentric crops, a compass, a
clock), so one policy can train on maps of several sizes at once. Each size has its own
MjCoverage-v0 env; every reset picks one of them by its seed, so the training-map seeds
still decide the whole map. Evaluation and the saved policy keep the env's own grid size.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from mjcov.config import EnvConfig
from mjcov.trainutil import make_env


def with_grid_size(env_cfg: EnvConfig, grid_size: int) -> EnvConfig:
    """``env_cfg`` on maps of ``grid_size`` cells a side (obstacles scale with the area)."""
    return dataclasses.replace(env_cfg, world=dataclasses.replace(env_cfg.world,
                                                                  grid_size=grid_size))


class GridSizeMix(gym.Env):
    """Envs that differ in grid size only, behind one Gymnasium interface.

    ``reset(seed=s)`` continues in ``envs[s % len(envs)]``, reset with ``s`` (without a
    seed: ``s`` drawn from this env's ``np_random``); ``step`` goes to the env last reset.
    Repeat an env to weight its size. All of them must share the observation and action
    spaces' shapes.
    """

    def __init__(self, envs: Sequence[gym.Env]) -> None:
        if not envs:
            raise ValueError("GridSizeMix needs at least one env")
        first = envs[0]
        for env in envs[1:]:
            for space in ("observation_space", "action_space"):
                a, b = getattr(first, space), getattr(env, space)
                if a.shape != b.shape or a.dtype != b.dtype:
                    raise ValueError(f"GridSizeMix: the envs' {space}s differ ({a} and {b}); "
                                     "only the grid size may differ")
        self.envs = list(envs)
        self.observation_space, self.action_space = first.observation_space, first.action_space
        self.metadata = first.metadata
        self.current = first

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        if seed is None:  # from this env's RNG: a mix seeded once stays reproducible
            seed = int(self.np_random.integers(2**63 - 1))
        self.current = self.envs[seed % len(self.envs)]
        return self.current.reset(seed=seed, options=options)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        return self.current.step(action)

    def close(self) -> None:
        for env in {id(e): e for e in self.envs}.values():  # a repeated env once
            env.close()


def make_mixed_env(env_id: str, env_cfg: EnvConfig, grid_sizes: Sequence[int]) -> GridSizeMix:
    """A GridSizeMix of ``env_id`` with ``env_cfg`` at each of ``grid_sizes`` (one env per
    distinct size, repeats kept as weights)."""
    built = {g: make_env(env_id, with_grid_size(env_cfg, g)) for g in dict.fromkeys(grid_sizes)}
    return GridSizeMix([built[g] for g in grid_sizes])


def train_and_eval_envs(env_id: str, env_cfg: EnvConfig, grid_sizes: Sequence[int],
                        env_fn: Callable[[], gym.Env] | None = None) -> tuple[gym.Env, gym.Env]:
    """A training run's two envs: for training, ``env_fn()`` or, with ``grid_sizes``, their
    mix; for evaluation, ``env_fn()`` (default: ``env_id`` with ``env_cfg.for_evaluation()``,
    at its size: without the training-only start curriculum)."""
    if env_fn is not None and grid_sizes:
        raise ValueError("train_grid_sizes builds its own envs: give it no env_fn")
    if env_fn is None:
        train_env = (make_mixed_env(env_id, env_cfg, grid_sizes) if grid_sizes
                     else make_env(env_id, env_cfg))
        return train_env, make_env(env_id, env_cfg.for_evaluation())
    return env_fn(), env_fn()
