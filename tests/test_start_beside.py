"""start_beside_obstacle: a recovery curriculum that starts episodes beside a box or wall,
facing it (mjcov.worldgen.start_beside_obstacle, the env, the training run's envs)."""

import math

import numpy as np
import pytest

from mjcov import worldgen
from mjcov.config import POLICY_ARGS, EnvConfig, WorldConfig
from mjcov.env import CoverageEnv
from mjcov.gridmix import train_and_eval_envs

RADIUS = 0.15


def _start_cell(layout: worldgen.Layout) -> tuple[int, int]:
    c = layout.config.cell_size
    return int(layout.start[0] / c), int(layout.start[1] / c)


def _faces_a_blocked_neighbour(start_ok: np.ndarray, ix: int, iy: int, yaw: float) -> bool:
    n = start_ok.shape[0]
    for dx, dy in worldgen.NEIGHBOURS:
        jx, jy = ix + dx, iy + dy
        blocked = not (0 <= jx < n and 0 <= jy < n) or not start_ok[jx, jy]
        if blocked and math.cos(yaw - math.atan2(dy, dx)) >= math.cos(math.pi / 4) - 1e-9:
            return True
    return False


def test_empty_arena_by_hand():
    # grid 8 of 0.1 m, no boxes: the pose fits (0.17 m from each wall) at the centres
    # 0.25-0.55 m, cells 2-5; the start is on that square's rim, facing outwards
    config = WorldConfig(grid_size=8, num_obstacles=0)
    layout = worldgen.generate(config, RADIUS, seed=0)
    rng = np.random.default_rng(1)
    for _ in range(50):
        moved = worldgen.start_beside_obstacle(layout, rng)
        ix, iy = _start_cell(moved)
        assert 2 <= ix <= 5 and 2 <= iy <= 5 and (ix in (2, 5) or iy in (2, 5))
        # outward: at the rim x = 2 a heading of pi is dead on (cos = 1), 0 is away (-1)
        outward = [(-1, 0)] * (ix == 2) + [(1, 0)] * (ix == 5) + \
                  [(0, -1)] * (iy == 2) + [(0, 1)] * (iy == 5)
        yaw = moved.start[2]
        assert max(math.cos(yaw) * ox + math.sin(yaw) * oy for ox, oy in outward) > 0.0
        assert np.array_equal(moved.reachable, layout.reachable)


def test_random_layouts_start_beside_and_facing():
    for seed in range(300):
        layout = worldgen.generate(WorldConfig(), RADIUS, seed)
        moved = worldgen.start_beside_obstacle(layout, np.random.default_rng(seed))
        start_ok = worldgen.free_centres(layout.boxes, layout.config,
                                         RADIUS + worldgen.START_MARGIN)
        ix, iy = _start_cell(moved)
        x, y, yaw = moved.start
        c = layout.config.cell_size
        assert (x, y) == pytest.approx(((ix + 0.5) * c, (iy + 0.5) * c)), seed
        assert start_ok[ix, iy] and -math.pi <= yaw <= math.pi, seed
        assert _faces_a_blocked_neighbour(start_ok, ix, iy, yaw), seed
        assert moved.reachable[ix, iy] and np.array_equal(moved.boxes, layout.boxes), seed


def test_same_rng_same_start():
    layout = worldgen.generate(WorldConfig(), RADIUS, 7)
    a = worldgen.start_beside_obstacle(layout, np.random.default_rng(3))
    b = worldgen.start_beside_obstacle(layout, np.random.default_rng(3))
    assert a.start == b.start


def test_env_starts_beside_an_obstacle():
    env = CoverageEnv(start_beside_obstacle=1.0)
    env.reset(seed=5)
    start_ok = worldgen.free_centres(env.layout.boxes, env.layout.config,
                                     env.robot.radius + worldgen.START_MARGIN)
    ix, iy = _start_cell(env.layout)
    assert _faces_a_blocked_neighbour(start_ok, ix, iy, env.layout.start[2])
    assert env.sim.pose()[:2] == pytest.approx(env.layout.start[:2], abs=1e-3)
    env.close()


def test_off_is_the_v0_default_bit_for_bit():
    runs = []
    for kwargs in ({}, {"start_beside_obstacle": 0.0}):
        env = CoverageEnv(**kwargs)
        obs, _ = env.reset(seed=11)
        trace = [obs]
        for _ in range(20):
            trace.append(env.step(np.array([0.7, 0.3], np.float32))[0])
        runs.append(np.stack(trace))
        env.close()
    assert np.array_equal(runs[0], runs[1])


def test_training_evaluates_on_the_real_task():
    cfg = EnvConfig.from_kwargs(start_beside_obstacle=0.5)
    train_env, eval_env = train_and_eval_envs("MjCoverage-v0", cfg, ())
    assert train_env.unwrapped.config.start_beside_obstacle == 0.5
    assert eval_env.unwrapped.config.start_beside_obstacle == 0.0
    train_env.close()
    eval_env.close()
    assert "start_beside_obstacle" not in POLICY_ARGS  # the task's, not the policy's


@pytest.mark.parametrize("bad", [-0.1, 1.5])
def test_share_out_of_range(bad):
    with pytest.raises(ValueError, match=r"start_beside_obstacle.*1"):
        EnvConfig.from_kwargs(start_beside_obstacle=bad)
