"""Training on maps of several grid sizes (mjcov.gridmix, --train-grid-sizes)."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from mjcov import checkpoint
from mjcov.config import EnvConfig
from mjcov.gridmix import GridSizeMix, make_mixed_env, with_grid_size
from mjcov.runconfig import TrainConfig
from mjcov.resume import option_changes
from mjcov.runlog import LATEST
from mjcov.train import Trainer
from mjcov.trainutil import layout_of
from toy_envs import QUIET, SMALL

SMALL_ENV = EnvConfig.from_kwargs(grid_size=16, map_size=4, map_scales=[1, 2],
                                  time_limit_factor=0.2, stall_limit=20)


def make(cfg: EnvConfig) -> gym.Env:
    return gym.make("MjCoverage-v0", **cfg.to_kwargs())


def grid_of(env: gym.Env) -> int:
    return env.unwrapped.config.world.grid_size


def test_with_grid_size_changes_the_size_only() -> None:
    big = with_grid_size(SMALL_ENV, 24)
    assert big.world.grid_size == 24
    assert big.to_kwargs() == SMALL_ENV.to_kwargs() | {"grid_size": 24}


def test_each_reset_gives_the_episode_of_the_env_its_seed_picks() -> None:
    mix = make_mixed_env("MjCoverage-v0", SMALL_ENV, [16, 24, 24])
    assert [grid_of(e) for e in mix.envs] == [16, 24, 24]
    assert mix.envs[1] is mix.envs[2]  # one env per size; a repeat weights it
    plain = {g: make(with_grid_size(SMALL_ENV, g)) for g in (16, 24)}
    actions = np.random.default_rng(0).uniform(-1, 1, (6, 2)).astype(np.float32)
    for seed, grid in [(3, 16), (4, 24), (5, 24), (6, 16)]:
        obs, info = mix.reset(seed=seed)
        want, want_info = plain[grid].reset(seed=seed)
        assert grid_of(mix.current) == grid
        np.testing.assert_array_equal(obs, want)
        assert info["coverage"] == want_info["coverage"]
        for a in actions:
            got, want = mix.step(a), plain[grid].step(a)
            np.testing.assert_array_equal(got[0], want[0])
            assert got[1:4] == want[1:4]
    mix.close()


def test_unseeded_resets_of_a_mix_seeded_once_are_reproducible() -> None:
    """Gymnasium's contract: reset(seed=s) once, then reset() gives the same episodes
    each time, whichever size each reset picks (an env never seeded itself included)."""
    def episodes() -> tuple[list[np.ndarray], list[int]]:
        mix = make_mixed_env("MjCoverage-v0", SMALL_ENV, [16, 24])
        obs, grids = [mix.reset(seed=4)[0]], [grid_of(mix.current)]  # seeds grid 16 only
        for _ in range(6):
            obs.append(mix.reset()[0])
            grids.append(grid_of(mix.current))
        mix.close()
        return obs, grids
    (a, grids), (b, again) = episodes(), episodes()
    assert grids == again and grids[0] == 16 and 24 in grids
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)


def test_a_mix_refuses_envs_that_sense_differently() -> None:
    other = EnvConfig.from_kwargs(**(SMALL_ENV.to_kwargs() | {"map_size": 6}))
    with pytest.raises(ValueError, match="observation_spaces differ"):
        GridSizeMix([make(SMALL_ENV), make(other)])
    with pytest.raises(ValueError, match="at least one env"):
        GridSizeMix([])


@pytest.mark.parametrize("kwargs, fragment", [
    ({"train_grid_sizes": (40, 4)}, "train_grid_sizes=4 is out of range: accepted [8, 500]"),
    ({"train_grid_sizes": (40,), "env_id": "Pendulum-v1"}, "train_grid_sizes needs env_id")])
def test_bad_grid_sizes_are_refused(kwargs: dict, fragment: str) -> None:
    with pytest.raises(ValueError) as e:
        TrainConfig(**kwargs)
    assert fragment in str(e.value)


def test_trainer_trains_on_the_mix_and_evaluates_at_the_env_size(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    seen: list[int] = []
    reset = GridSizeMix.reset

    def recording_reset(self: GridSizeMix, **kwargs):  # type: ignore[no-untyped-def]
        out = reset(self, **kwargs)
        seen.append(grid_of(self.current))
        return out

    monkeypatch.setattr(GridSizeMix, "reset", recording_reset)
    cfg = TrainConfig(total_steps=120, learning_starts=60, utd_ratio=0.25, eval_every=120,
                      eval_episodes=1, eval_max_steps=5, buffer_size=200, out=str(tmp_path),
                      train_grid_sizes=(16, 24), **QUIET)
    trainer = Trainer(cfg, SMALL, SMALL_ENV, log=lambda s: None)
    assert isinstance(trainer.env, GridSizeMix)
    assert grid_of(trainer.evaluator.env) == 16
    trainer.run()
    assert set(seen) == {16, 24}  # both sizes trained on
    saved = checkpoint.load(tmp_path / LATEST)["obs_layout"]  # the policy's, not one flat part
    assert saved == layout_of(make(SMALL_ENV), trainer.obs_dim) and "maps" in saved
    with pytest.raises(ValueError, match="give it no env_fn"):
        Trainer(cfg, SMALL, SMALL_ENV, env_fn=lambda: make(SMALL_ENV), log=lambda s: None)


def test_a_resume_records_new_grid_sizes_and_lists_equal_tuples() -> None:
    cfg = TrainConfig(train_grid_sizes=(40, 100))
    old = {"seed": 0}  # written before the option existed: it trained at the env's size
    assert option_changes(old, cfg) == {"train_grid_sizes": [[], [40, 100]]}
    assert option_changes({"train_grid_sizes": [40, 100]}, cfg) == {}
    assert option_changes({}, cfg) == {}
