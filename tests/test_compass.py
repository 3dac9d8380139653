"""The compass part of the observation: towards the nearest open floor cell."""

import math
import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from mjcov.env import CoverageEnv
from mjcov.observation import COMPASS_FEATURES
from mjcov.rollout import CheckpointPolicy, make_env, rollout
from mjcov.vector import CoverageVectorEnv
from policy_files import write_policy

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
        n, c = env.config.world.grid_size, env.config.world.cell_size
        i, j = np.divmod(open_cells, n)
        d = np.hypot((i + 0.5) * c - x, (j + 0.5) * c - y)
        k = int(np.argmin(d))
        want = math.atan2((j[k] + 0.5) * c - y, (i[k] + 0.5) * c - x)
        got = yaw + math.atan2(sin_b, cos_b)  # the bearing is from the heading
        assert math.cos(got - want) == pytest.approx(1.0, abs=1e-5)
        assert sin_b ** 2 + cos_b ** 2 == pytest.approx(1.0, abs=1e-5)
        assert dist == pytest.approx(d[k] / (d[k] + env.config.max_range), abs=1e-5)


def test_compass_reads_zero_when_no_cell_is_open():
    env = CoverageEnv(compass=True, **MAPS)
    env.reset(seed=1)
    a, b, _ = env.obs_layout["compass"]
    assert env._obs[a:b].tolist()[3] == 1.0
    env.maps.open[:] = False
    env.ring.free_cells = lambda *args: np.zeros(0, np.intp)  # the ring sees nothing new
    env._sense()
    assert env._obs[a:b].tolist() == [0.0, 0.0, 0.0, 0.0]


def test_compass_with_the_open_channel_passes_the_gymnasium_checker():
    env = CoverageEnv(compass=True, open_map=True, **MAPS)
    assert env.obs_layout["maps"][2] == (5, 3, 6, 6)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=True)
    env.reset(seed=4)
    obs = _drive(env, 200)
    assert env.observation_space.contains(obs)


def test_vector_env_gives_the_single_envs_compass():
    venv = CoverageVectorEnv(2, processes=1, compass=True, **MAPS)
    singles = [CoverageEnv(compass=True, **MAPS) for _ in range(2)]
    obs, _ = venv.reset(seed=5)
    np.testing.assert_array_equal(obs, np.stack([e.reset(seed=5 + i)[0]
                                                 for i, e in enumerate(singles)]))
    rng = np.random.default_rng(1)
    for _ in range(30):
        act = rng.uniform(-1, 1, (2, 2)).astype(np.float32)
        obs = venv.step(act)[0]
        np.testing.assert_array_equal(obs, np.stack([e.step(act[i])[0]
                                                     for i, e in enumerate(singles)]))
    venv.close()


def test_a_compass_policy_brings_its_compass_to_evaluation(tmp_path):
    """POLICY_ARGS carries ``compass``: a checkpoint trained with it gets it back; one saved
    before the setting existed (no ``compass`` among its env arguments) keeps its layout."""
    old = CheckpointPolicy.load(write_policy(tmp_path / "old.pt", dict(MAPS)))
    assert "compass" not in make_env(old).unwrapped.obs_layout
    policy = CheckpointPolicy.load(write_policy(tmp_path / "compass.pt",
                                                dict(compass=True, **MAPS)))
    assert policy.env_kwargs["compass"] is True
    env = make_env(policy)
    assert env.unwrapped.obs_layout["compass"][1] == env.observation_space.shape[0]
    traj = rollout(env, policy, seed=0, max_steps=5)
    assert traj.qpos.shape[0] == 6  # the reset and five steps


def test_same_seed_same_compass_trajectory():
    runs = []
    for _ in range(2):
        env = CoverageEnv(compass=True, **MAPS)
        env.reset(seed=7)
        runs.append(_drive(env, 60, seed=2))
    np.testing.assert_array_equal(runs[0], runs[1])
