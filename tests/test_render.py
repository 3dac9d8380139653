"""mjcov-render: the MP4 and PNG it writes, the trail and rollout bookkeeping, and its
one-line errors on bad input. Rendering needs OpenGL (MUJOCO_GL=egl through Mesa): when
no context can be made these tests fail, with the reason, rather than skip."""

from typing import Any
import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import imageio
import numpy as np
import pytest
import torch

import mjcov
from mjcov import checkpoint
from mjcov.config import EnvConfig
from mjcov.render import RenderError, TopDownRenderer, require_gl, simplify_path
from mjcov.rollout import RandomPolicy, load_checkpoint_policy, make_env, rollout
from policy_files import write_policy

W, H, STEPS = 160, 120, 40
DRIVE = (0.9, 0.6)
"""Wheel torques of the test checkpoint's actor: a wide arc, so coverage shows behind it."""


def _blue_share(frame: np.ndarray) -> float:
    """Share of pixels in the covered colour (blue well above red; nothing else is)."""
    f = frame.astype(np.int16)
    return float(((f[..., 2] - f[..., 0]) > 80).mean())


def _decode(path: Path) -> list[np.ndarray]:
    """Every frame of a video (not list(reader): its len() is inf, list() then fails)."""
    with imageio.get_reader(path, format="FFMPEG") as reader:
        return [frame for frame in reader]


def _cli(*args: str, cwd: Path, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mjcov.cli.render", *args], cwd=cwd,
                          env={**os.environ, "MUJOCO_GL": "egl", **env}, capture_output=True,
                          text=True, timeout=120)


def _write_checkpoint(path: Path, grid_size: int = 20, **task: Any) -> Path:
    """A real mjcov checkpoint whose actor always outputs DRIVE, with every env setting."""
    env_kwargs = EnvConfig.from_kwargs(grid_size=grid_size, **task).to_kwargs()
    return write_policy(path, env_kwargs, DRIVE)


@pytest.fixture(scope="module", autouse=True)
def gl():
    """Fail (not skip) every test here when no OpenGL context can be made."""
    try:
        require_gl()
        env = gym.make(mjcov.ENV_ID, grid_size=10)
        env.reset(seed=0)
        TopDownRenderer(env.unwrapped.model, 32, 32).close()
        env.close()
    except RenderError as exc:
        pytest.fail(f"offscreen rendering is unavailable: {exc}")


@pytest.fixture(scope="module")
def video(tmp_path_factory):
    """One checkpoint render (MP4 + PNG) shared by the output tests."""
    tmp = tmp_path_factory.mktemp("video")
    ckpt = _write_checkpoint(tmp / "drive.pt")
    res = _cli("--checkpoint", str(ckpt), "--out", "v.mp4", "--png", "v.png", "--seed", "1",
               "--max-steps", str(STEPS), "--width", str(W), "--height", str(H), cwd=tmp)
    assert res.returncode == 0, res.stderr
    frames = _decode(tmp / "v.mp4")
    return tmp, frames, res


def test_mp4_decodes_with_the_expected_frames(video):
    tmp, frames, res = video
    assert len(frames) == STEPS + 1  # the reset state and one per step
    assert frames[0].shape == (H, W, 3)
    assert "wrote v.mp4 and v.png: 41 frames" in res.stdout
    assert not [p.name for p in tmp.iterdir() if p.name.startswith(".")]  # no temp files


def test_frames_change_and_the_covered_colour_grows(video):
    _, frames, _ = video
    stack = np.stack(frames).astype(np.int16)
    assert np.abs(stack - stack[0]).max(axis=(1, 2, 3))[1:].min() > 0  # every frame differs
    shares = [_blue_share(f) for f in frames]
    assert shares[-1] > 3 * shares[0] and shares[-1] > 0.01, shares
    assert min(np.diff(shares)) > -0.002, shares  # grows, up to compression noise


def test_png_is_the_last_frame(video):
    tmp, frames, _ = video
    png = imageio.v3.imread(tmp / "v.png")
    assert png.shape == (H, W, 3)
    assert np.abs(png.astype(int) - frames[-1]).mean() < 6  # equal up to H.264 loss


def test_random_policy_several_episodes_and_follow_camera(tmp_path):
    res = _cli("--policy", "random", "--episodes", "2", "--max-steps", "10", "--camera", "follow",
               "--width", "96", "--height", "64", "--grid-size", "12", "--out", "r.mp4",
               cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert len(_decode(tmp_path / "r.mp4")) == 22


def test_checkpoint_sets_the_env_and_grid_size_overrides(tmp_path):
    policy = load_checkpoint_policy(_write_checkpoint(tmp_path / "c.pt", grid_size=14))
    for override, expected in ((None, 14), (18, 18)):
        env = make_env(policy, override)
        assert env.unwrapped.config.world.grid_size == expected
        env.close()
    np.testing.assert_allclose(policy.act(np.zeros(policy.actor.obs_layer.weight.shape[0],
                                                   np.float32), {}), DRIVE, rtol=1e-5)


def test_checkpoint_brings_its_sensing_not_its_training_task(tmp_path):
    path = _write_checkpoint(tmp_path / "c.pt", grid_size=14, max_range=1.5,
                             time_limit_factor=0.5, area_weight=3.0, obstacle_density=0.1)
    policy = load_checkpoint_policy(path)
    env = make_env(policy).unwrapped
    assert env.config.max_range == 1.5 and env.config.world.grid_size == 14
    default = EnvConfig()
    assert env.config.time_limit_factor == default.time_limit_factor
    assert env.config.reward == default.reward
    assert env.config.world.obstacle_density == default.world.obstacle_density
    env.close()


def test_rollout_records_every_covered_cell_once():
    env = gym.make(mjcov.ENV_ID, grid_size=20)
    traj = rollout(env, RandomPolicy(1), seed=4, max_steps=80)
    grid = env.unwrapped.grid.covered_grid()
    assert len(traj) == 81 and traj.steps[-1] == 80
    assert np.array_equal(traj.covered_grid(), grid)
    assert len(set(traj.cells.tolist())) == len(traj.cells) == grid.sum()
    assert np.all(np.diff(traj.coverage) >= 0) and np.all(np.diff(traj.path_length) >= 0)
    env.close()


def test_trail_simplification_stays_within_tolerance():
    rng = np.random.default_rng(0)
    xy = np.cumsum(rng.normal(0, 0.03, (500, 2)), axis=0)
    tol = 0.01
    kept = simplify_path(xy, tol)
    assert kept[0] == 0 and kept[-1] == len(xy) - 1 and np.all(np.diff(kept) > 0)
    for t in range(len(xy)):  # causal: last kept point <= t, chord to t covers what it skips
        a = kept[np.searchsorted(kept, t, side="right") - 1]
        seg, run = xy[t] - xy[a], xy[a + 1:t] - xy[a]
        if len(run):
            u = np.clip(run @ seg / max(seg @ seg, 1e-18), 0, 1)
            assert np.linalg.norm(run - u[:, None] * seg, axis=1).max() <= tol + 1e-9


def test_cached_trail_draws_like_a_fresh_one():
    env = gym.make(mjcov.ENV_ID, grid_size=20)
    traj = rollout(env, RandomPolicy(2), seed=5, max_steps=60)
    env.close()
    import mujoco

    model, xy = traj.model, traj.positions
    data = mujoco.MjData(model)
    data.qpos[:] = traj.qpos[-1]
    mujoco.mj_kinematics(model, data)
    mujoco.mj_camlight(model, data)
    incremental = TopDownRenderer(model, W, H)
    for t in range(1, len(xy)):  # grows frame by frame, reusing its segments
        frame = incremental.draw(data, path=xy[:t + 1], start=xy[0], end=xy[t])
    fresh = TopDownRenderer(model, W, H)
    assert np.array_equal(frame, fresh.draw(data, path=xy, start=xy[0], end=xy[-1]))
    incremental.close()
    fresh.close()


def _bad_inputs(tmp: Path) -> dict[str, list[str]]:
    (tmp / "empty.pt").write_bytes(b"")
    (tmp / "corrupt.pt").write_bytes(b"PK\x03\x04 this is not a torch file" * 10)
    torch.save({"state_dict": {"w": torch.zeros(3)}}, tmp / "foreign.pt")
    (tmp / "adir.mp4").mkdir()
    small = ["--width", "64", "--height", "48", "--max-steps", "3"]
    return {
        "missing checkpoint": ["--checkpoint", "nope.pt"],
        "empty checkpoint": ["--checkpoint", "empty.pt"],
        "corrupt checkpoint": ["--checkpoint", "corrupt.pt"],
        "foreign checkpoint": ["--checkpoint", "foreign.pt"],
        "no such folder": ["--policy", "random", "--out", "no/such/dir/x.mp4", *small],
        "output is a folder": ["--policy", "random", "--out", "adir.mp4", *small],
        "png in no such folder": ["--policy", "random", "--png", "no/such/x.png", *small],
        "width 0": ["--policy", "random", "--width", "0"],
        "width 100000": ["--policy", "random", "--width", "100000"],
        "odd height": ["--policy", "random", "--height", "121"],
        "not an mp4": ["--policy", "random", "--out", "x.avi"],
        "unknown policy": ["--policy", "nope", *small],
        "both sources": ["--policy", "random", "--checkpoint", "x.pt", *small],
        "bad camera": ["--policy", "random", "--camera", "side"],
        "grid size": ["--policy", "random", "--grid-size", "3"],
    }


def test_bad_inputs_give_one_line_errors_and_no_output(tmp_path):
    for name, args in _bad_inputs(tmp_path).items():
        before = set(tmp_path.rglob("*"))
        res = _cli(*args, cwd=tmp_path)
        lines = res.stderr.strip().splitlines()
        assert res.returncode == 2, (name, res.stderr)
        assert len(lines) == 1 and lines[0].startswith("mjcov-render: error: "), (name, res.stderr)
        assert "Traceback" not in res.stderr + res.stdout, name
        assert set(tmp_path.rglob("*")) == before, name  # nothing written, no temp files
        assert not (tmp_path / "coverage.mp4").exists(), name


def test_no_gl_context_is_one_clear_line(tmp_path):
    res = _cli("--policy", "random", "--max-steps", "2", cwd=tmp_path, MUJOCO_GL="bogus")
    assert res.returncode == 2 and "Traceback" not in res.stderr
    line, = res.stderr.strip().splitlines()
    assert "OpenGL" in line and "MUJOCO_GL=bogus" in line and "MUJOCO_GL=egl" in line
    assert not list(tmp_path.iterdir())


def test_render_sizes_are_checked():
    env = gym.make(mjcov.ENV_ID, grid_size=10)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="out of range"):
        TopDownRenderer(env.unwrapped.model, 0, 48)
    env.close()


def test_default_films_the_shipped_policy(tmp_path, gl):
    from mjcov import names

    assert names.SHIPPED_CHECKPOINT.exists(), "the shipped policy is missing from assets/"
    out = tmp_path / "shipped.mp4"
    r = _cli("--out", str(out), "--max-steps", "5", "--width", "64", "--height", "64",
             cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert len(_decode(out)) == 6


def test_exported_policy_loads_and_is_small(tmp_path):
    src = _write_checkpoint(tmp_path / "full.pt")
    full = checkpoint.load(src)  # a trainer's checkpoint also holds critics and optimisers
    full["networks"]["critic"] = {"w": torch.zeros(256, 256)}
    full["optimisers"] = {"critic": {"state": {0: {"exp_avg": torch.zeros(256, 256)}}}}
    full["history"], full["replay_file"] = [{"from_step": 0, "machine": "m"}], "replay.npz"
    checkpoint.save(src, full)
    dst = tmp_path / "slim.pt"
    r = subprocess.run([sys.executable, str(Path(__file__).parent.parent / "scripts" /
                        "export_policy.py"), str(src), str(dst)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    slim = checkpoint.load(dst)
    assert set(slim["networks"]) == {"actor"} and not slim["optimisers"]
    assert slim["history"] == full["history"] and slim["replay_file"] is None
    assert dst.stat().st_size < src.stat().st_size / 4
    policy = load_checkpoint_policy(dst)
    assert policy.act(np.zeros(int(slim["obs_dim"]), np.float32), {}).shape == (2,)


def test_eval_gives_a_checkpoint_the_planners_time_limit(tmp_path):
    from mjcov.env import CoverageEnv
    from mjcov.evaluate import run_episode

    path = _write_checkpoint(tmp_path / "c.pt", grid_size=12, time_limit_factor=0.2)
    rec = run_episode(f"td3:{path}", 12, 5)
    _, info = CoverageEnv(grid_size=12).reset(seed=5)
    assert not rec["terminated"] and rec["steps"] == info["max_episode_steps"]


def test_render_acts_with_one_thread_like_eval(tmp_path):
    """mjcov-eval acts with one torch thread per episode; so must mjcov-render, or the same
    seed drives a different path (float sums differ with the thread count)."""
    from mjcov.rollout import load_policy

    before = torch.get_num_threads()
    try:
        torch.set_num_threads(2)
        load_policy("random")
        assert torch.get_num_threads() == 2  # not a network: left alone
        load_checkpoint_policy(_write_checkpoint(tmp_path / "p.pt"))
        assert torch.get_num_threads() == 1
    finally:
        torch.set_num_threads(before)
