"""The compass part of the observation: towards the nearest open floor cell."""

import math

import numpy as np
import pytest

from mjcov.env import COMPASS_FEATURES, CoverageEnv

MAPS = {"map_size": 6, "map_scales": (1, 2, 4, 8, 16)}


def _drive(env: CoverageEnv, steps: int, seed: int = 0) -> np.ndarray:
    actions = np.repeat(np.random.default_rng(seed).uniform(-1, 1, (steps // 10, 2)), 10, axis=0)
    obs = None
    for a in actions:
        obs = env.step(a)[0]
    return obs


def test_compass_is_off_by_default_and_leaves_the_layout_alone():
    plain, with_compass = CoverageEnv(**MAPS), CoverageEnv(compass=True, **MAPS)
    assert "compass" not in plain.obs_layout
    assert {k: v for k, v in with_compass.obs_layout.items() if k != "compass"} == plain.obs_layout
    start = plain.observation_space.shape[0]
    assert with_compass.obs_layout["compass"] == (start, start + 4, (len(COMPASS_FEATURES),))
    assert with_compass.observation_space.shape == (start + 4,)


def test_compass_points_at_the_nearest_open_cell_from_the_heading():
    env = CoverageEnv(compass=True, **MAPS)
    env.reset(seed=3)
    a, b, _ = env.obs_layout["compass"]
    for chunk in range(6):
        obs = _drive(env, 50, seed=chunk)
        sin_b, cos_b, dist, flag = obs[a:b].tolist()
        x, y, yaw = env._pose
        open_cells = np.flatnonzero(env.maps.open)
        assert flag == 1.0 and open_cells.size > 0
        i, j = np.divmod(open_cells, 40)
        d = np.hypot((i + 0.5) * 0.1 - x, (j + 0.5) * 0.1 - y)
        k = int(np.argmin(d))
        want = math.atan2((j[k] + 0.5) * 0.1 - y, (i[k] + 0.5) * 0.1 - x)
        got = yaw + math.atan2(sin_b, cos_b)  # the bearing is from the heading
        assert math.cos(got - want) == pytest.approx(1.0, abs=1e-5)
        assert sin_b ** 2 + cos_b ** 2 == pytest.approx(1.0, abs=1e-5)
        assert dist == pytest.approx(d[k] / (d[k] + env.config.max_range), abs=1e-5)


def test_compass_reads_zero_when_no_cell_is_open():
    env = CoverageEnv(compass=True, **MAPS)
    env.reset(seed=1)
    env.maps.open[:] = False
    assert env._compass(*env._pose) == (0.0, 0.0, 0.0, 0.0)


def test_same_seed_same_compass_trajectory():
    runs = []
    for _ in range(2):
        env = CoverageEnv(compass=True, **MAPS)
        env.reset(seed=7)
        runs.append(_drive(env, 60, seed=2))
    np.testing.assert_array_equal(runs[0], runs[1])
