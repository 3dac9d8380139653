"""start_beside_obstacle: a recovery curriculum that starts episodes beside a box or wall,
facing it (mjcov.worldgen.start_beside_obstacle, the env, the training run's envs)."""

import math

import numpy as np
import pytest

from gymnasium.utils import seeding

import mjcov
from mjcov import worldgen
from mjcov.config import POLICY_ARGS, EnvConfig, WorldConfig
from mjcov.env import CoverageEnv
from mjcov.gridmix import train_and_eval_envs
from mjcov.train import LATEST, TrainConfig, Trainer, train
from toy_envs import QUIET, SMALL, PointGoal

RADIUS = 0.15


def _start_cell(layout: worldgen.Layout) -> tuple[int, int]:
    c = layout.config.cell_size
    return int(layout.start[0] / c), int(layout.start[1] / c)


def _brute_nearest(boxes: np.ndarray, side: float, x: float, y: float) -> np.ndarray:
    """The nearest points of the walls and box outlines (all within 2 mm of the nearest,
    for ties such as a corner), by sampling them every millimetre (independent of
    worldgen's clamp)."""
    t = np.linspace(0.0, 1.0, 4001)
    outlines = [np.stack([np.zeros_like(t), t * side], 1),
                np.stack([t * side, np.zeros_like(t)], 1),
                np.stack([np.full_like(t, side), t * side], 1),
                np.stack([t * side, np.full_like(t, side)], 1)]
    for cx, cy, hx, hy in boxes:
        xs, ys = cx - hx + 2 * hx * t, cy - hy + 2 * hy * t
        outlines += [np.stack([xs, np.full_like(t, cy - hy)], 1),
                     np.stack([xs, np.full_like(t, cy + hy)], 1),
                     np.stack([np.full_like(t, cx - hx), ys], 1),
                     np.stack([np.full_like(t, cx + hx), ys], 1)]
    pts = np.concatenate(outlines)
    gaps = np.hypot(pts[:, 0] - x, pts[:, 1] - y)
    return pts[gaps <= gaps.min() + 2e-3]


def _bearing_error(start: tuple[float, float, float], points: np.ndarray) -> float:
    """The smallest angle between the start's heading and the bearing of one of ``points``."""
    x, y, yaw = start
    bearings = np.arctan2(points[:, 1] - y, points[:, 0] - x)
    return float(np.min(np.abs((yaw - bearings + np.pi) % (2 * np.pi) - np.pi)))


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
        # the nearest wall: cell 2's centre is 0.25 m from the wall at 0, cell 5's from 0.8
        gaps = {math.pi: 0.1 * ix + 0.05, 0.0: 0.75 - 0.1 * ix,
                -math.pi / 2: 0.1 * iy + 0.05, math.pi / 2: 0.75 - 0.1 * iy}
        nearest = [w for w, gap in gaps.items() if math.isclose(gap, min(gaps.values()))]
        off = min(abs((moved.start[2] - w + math.pi) % (2 * math.pi) - math.pi)
                  for w in nearest)  # either wall of a tied corner
        assert off <= math.pi / 4 + 1e-9
        assert np.array_equal(moved.reachable, layout.reachable)


def test_random_layouts_start_beside_and_facing():
    slack = RADIUS + worldgen.START_MARGIN + math.sqrt(2) * 0.1 + 1e-9  # a rim cell's reach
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
        near = _brute_nearest(layout.boxes, layout.config.arena_side, x, y)
        assert math.hypot(near[0, 0] - x, near[0, 1] - y) <= slack, seed
        assert _bearing_error(moved.start, near) <= worldgen.FACING_SPREAD + 1e-3, seed
        assert moved.reachable[ix, iy] and np.array_equal(moved.boxes, layout.boxes), seed


def test_reachable_follows_the_new_start():
    # a wall-to-wall box splits a 1.6 m arena in two halves; the start's half is reachable
    config = WorldConfig(grid_size=16, num_obstacles=0)
    boxes = np.array([[0.8, 0.8, 0.8, 0.05]])
    cfree = worldgen.free_centres(boxes, config, RADIUS)
    layout = worldgen.Layout(config, RADIUS, boxes, (0.45, 0.35, 0.0),
                             worldgen.box_cells(boxes, 16, 0.1, 0.0), cfree,
                             worldgen.reachable_from(cfree, 4, 3, RADIUS / 0.1))
    halves = set()
    rng = np.random.default_rng(0)
    for _ in range(40):
        moved = worldgen.start_beside_obstacle(layout, rng)
        ix, iy = _start_cell(moved)
        lower = iy < 8
        halves.add(lower)
        assert moved.reachable[:, 8:].any() != lower and moved.reachable[:, :8].any() == lower
    assert halves == {True, False}


def test_the_spread_goes_both_ways():
    # in an empty arena the nearest wall is exact: the heading's error takes both signs
    layout = worldgen.generate(WorldConfig(grid_size=8, num_obstacles=0), RADIUS, seed=0)
    rng, signs = np.random.default_rng(2), set()
    for _ in range(40):
        x, y, yaw = worldgen.start_beside_obstacle(layout, rng).start
        px, py = worldgen.nearest_obstacle_point(layout.boxes, layout.config.arena_side, x, y)
        error = (yaw - math.atan2(py - y, px - x) + math.pi) % (2 * math.pi) - math.pi
        assert abs(error) <= worldgen.FACING_SPREAD + 1e-9
        signs.add(error > 0)
    assert signs == {True, False}


def test_for_evaluation_resets_only_the_training_only_args():
    cfg = EnvConfig.from_kwargs(start_beside_obstacle=0.7, num_obstacles=3, stall_limit=50)
    assert cfg.for_evaluation() == EnvConfig.from_kwargs(num_obstacles=3, stall_limit=50)


def test_same_rng_same_start():
    layout = worldgen.generate(WorldConfig(), RADIUS, 7)
    a = worldgen.start_beside_obstacle(layout, np.random.default_rng(3))
    b = worldgen.start_beside_obstacle(layout, np.random.default_rng(3))
    assert a.start == b.start


def test_env_starts_beside_an_obstacle_untouched_and_seeded():
    env, again, plain = (CoverageEnv(start_beside_obstacle=1.0),
                         CoverageEnv(start_beside_obstacle=1.0), CoverageEnv())
    for seed in range(5):
        env.reset(seed=seed)
        again.reset(seed=seed)
        plain.reset(seed=seed)
        x, y, yaw = env.layout.start
        assert again.layout.start == env.layout.start  # same seed, same start
        assert np.array_equal(plain.layout.boxes, env.layout.boxes)  # and the same world
        near = _brute_nearest(env.layout.boxes, env.layout.config.arena_side, x, y)
        assert _bearing_error(env.layout.start, near) <= worldgen.FACING_SPREAD + 1e-3
        assert env.sim.pose()[:2] == pytest.approx((x, y), abs=1e-3)
        assert not env.sim.in_contact()  # beside, not in
        assert env.step(np.zeros(2, np.float32))[4]["collisions"] == 0
    for e in (env, again, plain):
        e.close()


def test_off_draws_nothing_more_from_the_env_rng():
    # v0's reset draws one world seed from np_random; p = 0 must draw nothing else, so
    # that unseeded resets after a seeded one give the v0 worlds
    env = CoverageEnv(start_beside_obstacle=0.0)
    env.reset(seed=11)
    rng, _ = seeding.np_random(11)
    rng.integers(2**63 - 1)
    assert env.np_random.bit_generator.state == rng.bit_generator.state
    env.close()


def test_training_evaluates_on_the_real_task():
    cfg = EnvConfig.from_kwargs(start_beside_obstacle=0.5)
    train_env, eval_env = train_and_eval_envs(mjcov.ENV_ID, cfg, ())
    assert train_env.unwrapped.config.start_beside_obstacle == 0.5
    assert eval_env.unwrapped.config.start_beside_obstacle == 0.0
    train_env.close()
    eval_env.close()
    assert "start_beside_obstacle" not in POLICY_ARGS  # the task's, not the policy's
    mixed, mixed_eval = train_and_eval_envs(mjcov.ENV_ID, cfg, (40, 12))
    assert {e.unwrapped.config.start_beside_obstacle for e in mixed.envs} == {0.5}
    assert mixed_eval.unwrapped.config.start_beside_obstacle == 0.0
    mixed.close()
    mixed_eval.close()


@pytest.mark.parametrize("bad", [-0.1, 1.5])
def test_share_out_of_range(bad):
    with pytest.raises(ValueError, match=r"start_beside_obstacle.*1"):
        EnvConfig.from_kwargs(start_beside_obstacle=bad)


def test_a_new_start_curriculum_on_resume_keeps_best(tmp_path):
    """best.pt ranks evaluations, which always start anywhere: a resume that changes the
    share keeps it (a real task change, for contrast, starts it afresh)."""
    def cfg(steps: int, **over: object) -> TrainConfig:
        return TrainConfig(**(dict(total_steps=steps, learning_starts=50, eval_every=100,
                                   eval_episodes=1, buffer_size=500, out=str(tmp_path))
                              | QUIET | over))
    train(cfg(100), SMALL, EnvConfig(), env_fn=PointGoal, log=lambda s: None)
    resumed = dict(resume=str(tmp_path / LATEST), change_task=True)
    kept = Trainer(cfg(200, **resumed), SMALL, EnvConfig(start_beside_obstacle=0.5),
                   env_fn=PointGoal, log=lambda s: None)
    fresh = Trainer(cfg(200, **resumed), SMALL, EnvConfig(time_limit_factor=2.0),
                    env_fn=PointGoal, log=lambda s: None)
    assert kept.best is not None and fresh.best is None
    for t in (kept, fresh):
        t.env.close()
        t.evaluator.env.close()
