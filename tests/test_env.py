"""MjCoverage-v0: the Gymnasium contract, determinism, reward terms, physics and sensing."""

import math
import warnings

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import mjcov
from mjcov import names


def make(**kwargs):
    return gym.make(mjcov.ENV_ID, **kwargs)


def test_check_env_passes_without_warnings():
    env = make(render_mode="rgb_array", width=64, height=64).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=False)
    env.close()
    env.close()  # twice is allowed


def test_make_by_module_path_and_make_vec():
    env = gym.make("mjcov:MjCoverage-v0")
    assert env.observation_space.shape == (2070,)
    env.close()
    venv = gym.make_vec(mjcov.ENV_ID, num_envs=2)
    obs, info = venv.reset(seed=0)
    assert obs.shape == (2, 2070)
    obs, r, te, tr, info = venv.step(np.zeros((2, 2), np.float32))
    assert r.shape == (2,) and "coverage" in info
    venv.close()


def _rollout(seed, steps=150):
    env = make()
    obs, info = env.reset(seed=seed)
    rng = np.random.default_rng(123)
    traj = [obs]
    for _ in range(steps):
        obs, r, te, tr, info = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        traj.append(obs)
        traj.append(np.array([r, info["coverage"], info["path_length"]]))
    boxes = env.unwrapped.layout.boxes.copy()
    env.close()
    return boxes, traj


def test_same_seed_same_world_and_trajectory():
    b1, t1 = _rollout(5)
    b2, t2 = _rollout(5)
    b3, _ = _rollout(6, steps=1)
    assert np.array_equal(b1, b2)
    assert all(np.array_equal(a, b) for a, b in zip(t1, t2))
    assert not np.array_equal(b1, b3)


def test_random_control_long_run_has_zero_mujoco_warnings():
    env = make(grid_size=40)
    env.reset(seed=2)
    rng = np.random.default_rng(2)
    for _ in range(3000):
        _, _, te, tr, _ = env.step(rng.uniform(-1, 1, 2))
        if te or tr:
            assert sum(w.number for w in env.unwrapped.data.warning) == 0
            env.reset()
    assert sum(w.number for w in env.unwrapped.data.warning) == 0


def test_ranges_agree_with_mj_ray_and_the_rangefinder_sensors():
    env = make(num_rangefinders=24, max_range=3.0)
    env.reset(seed=3)
    u = env.unwrapped
    for _ in range(30):
        _, _, _, _, info = env.step([0.6, 1.0])
    m, d = u.model, u.data
    geomgroup = np.zeros(6, np.uint8)
    geomgroup[names.OBSTACLE_GROUP] = 1
    chassis = m.body(names.ROBOT_PREFIX + names.CHASSIS_BODY).id
    expected = []
    for i in range(24):
        sid = m.site(names.ROBOT_PREFIX + names.RANGEFINDER_SITE.format(i=i)).id
        geomid = np.zeros(1, np.int32)
        dist = mujoco.mj_ray(m, d, d.site_xpos[sid], d.site_xmat[sid].reshape(3, 3)[:, 2],
                             geomgroup, 1, chassis, geomid)
        expected.append(3.0 if dist < 0 or dist > 3.0 else dist)
    np.testing.assert_allclose(info["ranges"], expected, atol=1e-9)
    assert min(expected) < 3.0  # something was in range
    m.opt.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
    mujoco.mj_forward(m, d)
    sensor = np.where(d.sensordata < 0, 3.0, d.sensordata)
    np.testing.assert_allclose(info["ranges"], sensor, atol=1e-9)


def test_footprint_rays_hit_the_floor_at_the_centres_of_the_footprint_cells():
    from mjcov.coverage import footprint_cells
    from mjcov.sensors import FOOTPRINT_EYE_HEIGHT

    u = make().unwrapped
    u.reset(seed=5)
    fp, rng, n, c = u.footprint, np.random.default_rng(0), u.grid.n, u.config.world.cell_size
    side = u.config.world.arena_side
    for x, y in rng.uniform(-0.1, side + 0.1, (200, 2)):
        cells = fp.cast(x, y)
        assert cells == footprint_cells(x, y, fp.radius, c, n)  # the floor is under every cell
        m = len(cells)
        hits = fp.eye + fp.dist[:m, None] * fp.vec[: 3 * m].reshape(m, 3)
        i, j = np.divmod(cells, n)
        np.testing.assert_allclose(hits[:, :2], np.stack([i + 0.5, j + 0.5], 1) * c, atol=1e-9)
        np.testing.assert_allclose(hits[:, 2], 0.0, atol=1e-9)
        assert fp.eye[2] == FOOTPRINT_EYE_HEIGHT


def _drive(env, action, steps):
    env.reset(seed=0)
    u = env.unwrapped
    # clear the arena around the robot: start in the middle, no boxes
    for _ in range(steps):
        env.step(action)
    return u.sim.pose(), u.sim.velocity(u.sim.pose()[2])


def test_equal_torques_drive_straight_and_opposite_torques_turn_as_predicted():
    env = make(grid_size=100, num_obstacles=0)
    env.reset(seed=0)
    u = env.unwrapped
    x0, y0, yaw0 = u.sim.pose()
    for _ in range(10):  # 1 s
        env.step([0.5, 0.5])
    x, y, yaw = u.sim.pose()
    lateral = -(x - x0) * math.sin(yaw0) + (y - y0) * math.cos(yaw0)
    forward = (x - x0) * math.cos(yaw0) + (y - y0) * math.sin(yaw0)
    assert forward > 0.15 and abs(lateral) < 0.01 and abs(yaw - yaw0) < 0.01
    for _ in range(10):
        env.step([-1.0, 1.0])
    speed, yaw_rate = u.sim.velocity(u.sim.pose()[2])
    dims = u.robot
    predicted = 2 * dims.max_speed / (2 * dims.half_track)  # wheels at -v_max and +v_max
    assert yaw_rate == pytest.approx(predicted, rel=0.05) and abs(speed) < 0.02


def test_grid_500_resets_and_steps():
    env = make(grid_size=500)
    obs, info = env.reset(seed=0)
    assert obs.shape == (2070,) and info["coverage"] > 0
    for _ in range(20):
        obs, *_ = env.step([1.0, 1.0])
    assert env.observation_space.contains(obs)


@pytest.mark.parametrize("kwargs, name", [
    ({"grid_size": 7}, "grid_size"), ({"grid_size": 501}, "grid_size"),
    ({"grid_size": 40.5}, "grid_size"), ({"cell_size": 0.0}, "cell_size"),
    ({"num_obstacles": -1}, "num_obstacles"), ({"num_rangefinders": 2}, "num_rangefinders"),
    ({"frame_skip": 0}, "frame_skip"), ({"coverage_goal": 1.5}, "coverage_goal"),
    ({"alpha": float("nan")}, "alpha"), ({"beta": -1.0}, "beta"),
    ({"render_mode": "ansi"}, "render_mode"), ({"bogus": 1}, "bogus"),
    ({"open_map": 2}, "open_map"), ({"open_map": "false"}, "open_map"),
    ({"compass": 1}, "compass"), ({"map_scales": 4}, "map_scales=4 must be a sequence"),
    ({"grid_size": np.int64(40)}, r"must be a Python int .*convert it with int\(\)"),
    ({"render_mode": "rgb_array", "width": "abc"}, "width='abc'"),
    ({"render_mode": "rgb_array", "height": 8}, "height=8"),
])
def test_bad_arguments_fail_at_make_time(kwargs, name):
    with warnings.catch_warnings(), pytest.raises(ValueError, match=name):
        warnings.simplefilter("ignore")  # gymnasium warns about an unknown render_mode first
        make(**kwargs)


def test_bad_actions():
    env = make()
    env.reset(seed=0)
    for bad in ([float("nan"), 0.0], [0.0, float("inf")]):
        with pytest.raises(ValueError, match="finite"):
            env.step(bad)
    for bad in ([0.0, 0.0, 0.0], [[0.5, 0.5]], np.zeros((1, 2))):  # not flattened
        with pytest.raises(ValueError, match="shape"):
            env.step(bad)
    for bad in ("ab", np.array(["a", "b"]), np.array([1 + 2j, 0.0])):
        with pytest.raises(ValueError, match="must be two real numbers"):
            env.step(bad)
    env.step([5.0, -5.0])  # clipped, not an error
    assert tuple(env.unwrapped.data.ctrl) == (1.0, -1.0)


def test_map_scales_of_numpy_integers_are_ints() -> None:
    from mjcov.config import EnvConfig

    assert EnvConfig.from_kwargs(map_scales=np.array([1, 2, 4])).map_scales == (1, 2, 4)
    assert type(EnvConfig.from_kwargs(map_scales=np.array([1, 2])).map_scales[0]) is int


def test_physics_instability_is_flagged_and_reset_recovers():
    env = make()
    env.reset(seed=0)
    u = env.unwrapped
    u.data.qvel[:] = 1e12  # blow the physics up
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        _, _, te, tr, info = env.step([0.0, 0.0])
    assert info["physics_unstable"] and tr
    obs, info = env.reset()
    _, _, _, _, info = env.step([1.0, 1.0])
    assert not info["physics_unstable"] and np.isfinite(obs).all()


def test_coverage_goal_terminates():
    env = make(coverage_goal=0.02)
    env.reset(seed=0)
    for _ in range(200):
        _, _, te, tr, info = env.step([1.0, 0.8])
        if te:
            break
    assert te and info["coverage"] >= 0.02


def test_time_limit_truncates():
    env = make(time_limit_factor=0.01)
    _, info = env.reset(seed=0)
    limit = info["max_episode_steps"]
    for t in range(limit):
        _, _, te, tr, _ = env.step([0.0, 0.0])
    assert tr and not te and t + 1 == limit


def test_stall_limit_truncates_a_robot_that_covers_nothing_new():
    env = make(stall_limit=5)
    env.reset(seed=3)
    flags = [env.step(np.zeros(2, np.float32))[3] for _ in range(5)]
    assert flags == [False] * 4 + [True]  # standing still: no new cells after the first
    env.reset(seed=3)
    for _ in range(30):  # driving straight keeps finding new floor
        _, _, te, tr, _ = env.step(np.ones(2, np.float32))
        assert not tr


def test_bad_stall_limit_is_rejected_at_make():
    with pytest.raises(ValueError, match="stall_limit"):
        make(stall_limit=0)


def test_open_map_channel_is_the_seen_floor_not_covered_yet_max_pooled():
    env = make(open_map=True, map_size=6, map_scales=(1, 2, 4, 8, 16)).unwrapped
    obs, _ = env.reset(seed=3)
    assert obs.shape == (16 + 6 + 5 * 3 * 6 * 6,)
    assert env.obs_layout["maps"][2] == (5, 3, 6, 6)
    maps, occupancy = env.maps, env.layout.occupancy.ravel()
    actions = np.repeat(np.random.default_rng(0).uniform(-1, 1, (40, 2)), 10, axis=0)
    for a in actions:
        env.step(a)
        assert not (maps.open & env.grid.covered).any()
    # the ring saw much floor; hardly any of it lies in a box (a ray grazing a corner)
    assert maps.open.sum() > 100
    assert (maps.open & occupancy).sum() <= 0.02 * maps.open.sum() + 2
    fine = maps.open.reshape(40, 40)
    for s, level in zip(maps.scales, maps.levels):  # each map cell: any open fine cell
        k = -(-40 // s)
        blocks = np.zeros((k * s, k * s), bool)
        blocks[:40, :40] = fine
        want = blocks.reshape(k, s, k, s).any(axis=(1, 3))
        got = level[2, maps.pad:maps.pad + k, maps.pad:maps.pad + k]
        np.testing.assert_array_equal(got, want.astype(np.float32))
    a, b, shape = env.obs_layout["maps"]
    crops = env._obs[a:b].reshape(shape)
    assert crops[-1, 2].max() == 1.0  # the coarsest crop sees the whole arena


def test_pose_is_the_physics_pose_after_reset_and_each_step():
    env = make(grid_size=16).unwrapped
    env.reset(seed=4)
    assert env.pose == env.sim.pose()
    for _ in range(5):
        env.step(np.array([0.8, 0.3]))
        assert env.pose == env.sim.pose()
