"""A toy task the trainer tests share: fast to learn, with a known good return."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from mjcov.agent import TD3Config

QUIET = {"progress": False, "save_replay": False, "num_threads": 1}
SMALL = TD3Config(hidden_sizes=(64, 64))


class PointGoal(gym.Env):
    """Drive a point in [-1, 1]^2 to a goal: obs = [pos, goal], pos += 0.25 a, reward = -dist.

    Terminates within 0.1 of the goal; truncates after 10 steps. Zero actions score about
    -10.2 on the evaluation seeds, driving straight at the goal about -1.7.
    """

    observation_space = gym.spaces.Box(-1, 1, (4,), np.float32)
    action_space = gym.spaces.Box(-1, 1, (2,), np.float32)

    def reset(self, seed: int | None = None,
              options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self.pos, self.goal = self.np_random.uniform(-1, 1, (2, 2))
        self.t = 0
        return self._obs(), {}

    def _obs(self) -> np.ndarray:
        return np.concatenate([self.pos, self.goal]).astype(np.float32)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        self.pos = np.clip(self.pos + 0.25 * np.asarray(action), -1, 1)
        self.t += 1
        dist = float(np.linalg.norm(self.pos - self.goal))
        return self._obs(), -dist, dist < 0.1, self.t >= 10, {}
