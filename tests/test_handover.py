"""Handover starts: a driver (a planner, or the policy) begins a share of the training
episodes and hands the robot over part-covered (mjcov.handover, CoverageEnv.hand_over,
the training run's wiring)."""

import dataclasses
import typing

import numpy as np
import pytest
import torch

import mjcov
from mjcov.config import EnvConfig
from mjcov.env import CoverageEnv
from mjcov.gridmix import make_mixed_env
from mjcov import handover
from mjcov.handover import POLICY_STEP_FACTOR, HandoverStart, coverage_env
from mjcov.policies import HANDOVER_DRIVERS, ONLINE_PLANNERS, OWN_POLICY
from mjcov.runconfig import LEARNING_OPTIONS, TrainConfig
from mjcov.train import TRAIN_SEEDS, Trainer
from mjcov.trainutil import make_env
from toy_envs import QUIET, SMALL, PointGoal

SMALL_MAP = dict(grid_size=20, stall_clock=50)
"""2 m maps: a planner covers one in a few hundred steps."""
OVERSHOOT = 0.05
"""Coverage that the step which reaches the handover goal may add past it."""


def _env(share: float = 1.0, coverage: tuple[float, float] = (0.3, 0.5),
         planner: str = "boustrophedon", **kwargs: object) -> HandoverStart:
    cfg = EnvConfig.from_kwargs(**(SMALL_MAP | kwargs))
    return HandoverStart(make_env(mjcov.ENV_ID, cfg), share, planner, coverage)


def test_hands_over_within_the_range_with_fresh_counts():
    env = _env()
    base = coverage_env(env)
    for seed in range(4):
        obs, info = env.reset(seed=seed)
        assert info["handover_steps"] > 0
        assert 0.3 <= info["coverage"] < 0.5 + OVERSHOOT
        assert info["steps"] == 0 and info["path_length"] == 0.0 and info["collisions"] == 0
        assert obs[base.obs_layout["clock"][0]] == 0.0  # the stall count restarted
        a, b, _ = base.obs_layout["maps"]
        assert obs[a:b].any()  # the maps the robot built on the way
    env.close()


def test_the_time_limit_counts_from_the_handover():
    env = _env(time_limit_factor=0.2)
    _, info = env.reset(seed=3)
    limit = info["max_episode_steps"]
    assert info["handover_steps"] > limit  # the planner drove past the policy's own limit
    for k in range(1, limit + 1):
        *_, terminated, truncated, info = env.step(np.zeros(2, np.float32))
        assert info["steps"] == k and not terminated
        assert truncated == (k == limit)
    env.close()


def test_share_zero_is_the_plain_env():
    env, plain = _env(share=0.0), make_env(mjcov.ENV_ID, EnvConfig.from_kwargs(**SMALL_MAP))
    for seed in (0, 7):
        (a, ia), (b, ib) = env.reset(seed=seed), plain.reset(seed=seed)
        assert np.array_equal(a, b) and "handover_steps" not in ia and ib["steps"] == 0
    env.close()
    plain.close()


def test_a_share_hands_over_some_episodes_and_replays_by_seed():
    env = _env(share=0.5, coverage=(0.05, 0.1))
    first = [env.reset(seed=s) for s in range(10)]
    assert 0 < sum("handover_steps" in info for _, info in first) < 10
    for s in reversed(range(10)):  # the same seed: the same start, whatever came before
        obs, info = env.reset(seed=s)
        assert np.array_equal(obs, first[s][0])
        assert info.get("handover_steps") == first[s][1].get("handover_steps")
    env.close()


def test_an_episode_that_ends_on_the_way_starts_again_plainly(monkeypatch):
    env = _env(share=1.0)
    base = coverage_env(env)
    plain, _ = base.reset(seed=5)
    real_step = base.step

    def flipped(action):
        obs, r, _, truncated, info = real_step(action)
        return obs, r, True, truncated, info  # as if the robot left the arena

    monkeypatch.setattr(base, "step", flipped)
    obs, info = env.reset(seed=5)
    assert "handover_steps" not in info and info["coverage"] < 0.3
    assert np.array_equal(obs, plain)
    env.close()


def test_on_a_mix_of_grid_sizes_it_drives_the_env_last_reset():
    cfg = EnvConfig.from_kwargs(**SMALL_MAP)
    env = HandoverStart(make_mixed_env(mjcov.ENV_ID, cfg, (20, 16)), 1.0, "greedy", (0.2, 0.3))
    for seed in (0, 1):
        _, info = env.reset(seed=seed)
        assert coverage_env(env).config.world.grid_size == (20, 16)[seed % 2]
        assert info["handover_steps"] > 0 and info["coverage"] >= 0.2
    env.close()


@pytest.mark.parametrize("coverage", [(0.5, 0.99), (0.6, 0.5), (-0.1, 0.5)])
def test_a_bad_coverage_range_is_refused(coverage):
    with pytest.raises(ValueError, match=r"handover coverage"):
        _env(coverage=coverage)


def test_needs_a_coverage_env():
    with pytest.raises(ValueError, match="needs MjCoverage-v0; got PointGoal"):
        HandoverStart(PointGoal(), 1.0, "greedy", (0.1, 0.2))
    with pytest.raises(RuntimeError, match=r"reset\(\) before hand_over"):
        CoverageEnv().hand_over()


@pytest.mark.parametrize("over, match", [
    (dict(handover_share=1.5), "handover_share"),
    (dict(handover_coverage=(0.5,)), "handover_coverage"),
    (dict(handover_coverage=(0.5, 1.0)), "handover_coverage"),
    (dict(handover_share=0.5, env_id="Pendulum-v1"), "handover_share needs env_id"),
])
def test_train_config_checks(over, match):
    with pytest.raises(ValueError, match=match):
        TrainConfig(**over)


def test_the_config_names_the_drivers_and_resumes_record_them():
    planner = typing.get_type_hints(TrainConfig)["handover_planner"]
    assert set(typing.get_args(planner)) == set(HANDOVER_DRIVERS)
    assert set(HANDOVER_DRIVERS) - set(ONLINE_PLANNERS) == {OWN_POLICY}
    assert {"handover_share", "handover_planner", "handover_coverage"} <= set(LEARNING_OPTIONS)


def test_a_training_run_hands_over_and_evaluates_plainly(tmp_path):
    cfg = TrainConfig(total_steps=60, learning_starts=30, eval_every=60, eval_episodes=1,
                      eval_max_steps=20, buffer_size=200, out=str(tmp_path),
                      handover_share=1.0, handover_coverage=(0.1, 0.2), **QUIET)
    env_cfg = EnvConfig.from_kwargs(**SMALL_MAP, time_limit_factor=0.1)
    trainer = Trainer(cfg, SMALL, env_cfg, log=lambda s: None)
    assert isinstance(trainer.env, HandoverStart)
    assert not isinstance(trainer.evaluator.env, HandoverStart)
    # the run's first training episode, reset with the first seed its seed_rng draws
    first_seed = int(np.random.default_rng([cfg.seed, 1]).integers(*TRAIN_SEEDS,
                                                                    dtype=np.uint64))
    alone = HandoverStart(make_env(mjcov.ENV_ID, env_cfg), 1.0, "boustrophedon", (0.1, 0.2))
    handed, info = alone.reset(seed=first_seed)
    alone.close()
    assert info["handover_steps"] > 0
    result = trainer.run()
    assert result.step == 60 and trainer.episodes >= 1
    # the first stored transition starts where the planner handed over
    assert np.array_equal(trainer.replay.state_dict()["obs"][0], handed)


def test_hand_over_restarts_the_stall_count_and_its_clock():
    env = CoverageEnv(**SMALL_MAP)
    env.reset(seed=2)
    for _ in range(10):  # standing still: no new floor after the first step or so
        obs, *_, info = env.step(np.zeros(2, np.float32))
    clock = env.obs_layout["clock"][0]
    assert obs[clock] > 0.1 and info["steps"] == 10
    obs, info = env.hand_over()
    assert obs[clock] == 0.0 and info["steps"] == 0 and info["coverage"] > 0
    *_, info = env.step(np.zeros(2, np.float32))
    assert env.step(np.zeros(2, np.float32))[0][clock] == pytest.approx(2 / 50)
    env.close()


def test_the_stall_limit_counts_from_the_handover():
    env = CoverageEnv(**SMALL_MAP, stall_limit=30)
    env.reset(seed=4)
    for _ in range(20):  # at rest from the reset: no new floor
        *_, truncated, _ = env.step(np.zeros(2, np.float32))
    assert not truncated
    env.hand_over()
    for k in range(1, 31):
        *_, truncated, info = env.step(np.zeros(2, np.float32))
        assert truncated == (k == 30) and info["steps"] == k
    env.close()


def test_a_planner_that_runs_out_of_steps_hands_over_below_the_range(monkeypatch):
    monkeypatch.setattr(handover, "STEP_FACTOR", 0.05)
    env = _env(coverage=(0.9, 0.95))
    _, info = env.reset(seed=1)
    cap = 0.05 * info["max_episode_steps"]
    assert info["handover_steps"] == int(np.ceil(cap)) and info["coverage"] < 0.9
    env.close()


@pytest.mark.parametrize("planner", ["oracle", "nope"])
def test_only_an_online_planner_drives(planner):
    with pytest.raises(ValueError, match=rf"planner='{planner}'"):
        _env(planner=planner)
    with pytest.raises(ValueError, match=rf"handover_planner='{planner}'"):
        TrainConfig(handover_planner=planner)


def test_the_policy_drives_on_what_it_observes_and_stops_after_two_time_limits():
    seen = []

    def forward(obs):  # drives straight on; never reaches the goal on a 2 m map
        seen.append(obs.copy())
        return np.array([0.3, 0.3], np.float32)

    cfg = EnvConfig.from_kwargs(**SMALL_MAP, time_limit_factor=0.1)
    env = HandoverStart(make_env(mjcov.ENV_ID, cfg), 1.0, OWN_POLICY, (0.9, 0.95), forward)
    obs, info = env.reset(seed=3)
    cap = POLICY_STEP_FACTOR * info["max_episode_steps"]
    assert info["handover_steps"] == len(seen) == cap and info["coverage"] < 0.9
    assert info["steps"] == 0 and info["path_length"] == 0.0
    plain = CoverageEnv(**SMALL_MAP, time_limit_factor=0.1)
    fresh, fresh_info = plain.reset(seed=3)
    assert np.array_equal(seen[0], fresh)  # its first look is the reset's observation
    assert not np.array_equal(seen[1], seen[0])  # then what its steps show it
    assert info["coverage"] > fresh_info["coverage"]
    env.close()
    plain.close()


def test_the_policy_driver_needs_a_policy():
    with pytest.raises(ValueError, match="planner='policy' needs the policy"):
        _env(planner=OWN_POLICY)


def test_a_training_run_hands_over_with_its_own_actor(tmp_path):
    cfg = TrainConfig(total_steps=40, learning_starts=20, eval_every=40, eval_episodes=1,
                      eval_max_steps=10, buffer_size=100, out=str(tmp_path / "a"),
                      handover_share=1.0, handover_planner=OWN_POLICY,
                      handover_coverage=(0.1, 0.2), **QUIET)
    env_cfg = EnvConfig.from_kwargs(**SMALL_MAP, time_limit_factor=0.1)
    trainer = Trainer(cfg, SMALL, env_cfg, log=lambda s: None)
    twin = Trainer(dataclasses.replace(cfg, out=str(tmp_path / "b")), SMALL, env_cfg,
                   log=lambda s: None)  # the same seed: the same actor, until it learns

    def driven_by(run: Trainer, seed: int) -> tuple[np.ndarray, dict]:
        alone = HandoverStart(make_env(mjcov.ENV_ID, env_cfg), 1.0, OWN_POLICY, (0.1, 0.2),
                              lambda obs: run.scaler.to_env(run.act(obs)))
        try:
            return alone.reset(seed=seed)
        finally:
            alone.close()

    first_seed = int(np.random.default_rng([cfg.seed, 1]).integers(*TRAIN_SEEDS,
                                                                    dtype=np.uint64))
    handed, info = driven_by(twin, first_seed)
    assert info["handover_steps"] > 0
    trainer.run()
    assert np.array_equal(trainer.replay.state_dict()["obs"][0], handed)
    with torch.no_grad():  # the trained actor, changed so that it drives: its own handover
        trainer.nets.actor.head.bias.fill_(0.5)
    obs, _ = trainer.env.reset(seed=first_seed)
    assert np.array_equal(obs, driven_by(trainer, first_seed)[0])
    assert not np.array_equal(obs, handed)
    for run in (trainer, twin):
        run.env.close()
        run.evaluator.env.close()
