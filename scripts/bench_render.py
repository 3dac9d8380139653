"""Benchmark: render and encode a 1000-step episode at 640x480, against raw mujoco.Renderer.

Rolls out a bounce heuristic (drive straight, turn on the spot towards the open side
when the front is near) so that the trail is long, then times, each repetition:

- raw: a default ``mujoco.Renderer`` (shadows, reflections, multisampling on) drawing
  the same replayed states from the top camera: update_scene + render, nothing else;
- raw-fast: the same Renderer with the settings mjcov.render uses (shadows,
  reflections, multisampling, sites off);
- frames: mjcov.video.episode_frames (coverage texture, trail, markers, overlay);
- mp4: frames streamed to ffmpeg and encoded (mjcov.video.write_video), end to end.

Prints a table and a JSON line; medians over the repetitions.
Usage: python scripts/bench_render.py [--steps 1000] [--reps 3] [--width 640] [--height 480]
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import statistics
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402

import mjcov  # noqa: E402
from mjcov import names  # noqa: E402
from mjcov.cli._args import int_in  # noqa: E402
from mjcov.machine import describe_machine, usable_cpus  # noqa: E402
from mjcov.render import MAX_SIDE, MIN_SIDE  # noqa: E402
from mjcov.rollout import rollout  # noqa: E402
from mjcov.video import RenderConfig, episode_frames, write_video  # noqa: E402

NEAR = 0.35
"""Front distance in metres below which the bounce policy turns."""


class BouncePolicy:
    """Drive; when the front is near, turn on the spot to the more open side for a while."""

    def __init__(self, num_rays: int, max_range: float, seed: int = 0) -> None:
        self.k, self.max_range = num_rays, max_range
        self.rng, self.turning, self.turn = np.random.default_rng(seed), 0, 1.0

    def act(self, obs: np.ndarray, info: dict) -> np.ndarray:
        r = obs[:self.k] * self.max_range
        front = min(r[0], r[1], r[-1])
        if self.turning == 0 and front < NEAR:
            left, right = r[2:self.k // 2 - 1].mean(), r[self.k // 2 + 2:-2].mean()
            self.turn = 1.0 if left > right else -1.0
            self.turning = int(self.rng.integers(6, 20))
        if self.turning:
            self.turning -= 1
            return np.array([-self.turn, self.turn], np.float32)
        return np.array([1.0, 1.0], np.float32)


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def raw_renderer(traj, width: int, height: int, fast: bool) -> None:
    """Replay the states through a plain mujoco.Renderer on the top camera."""
    model = copy.deepcopy(traj.model)  # as built: episode_frames changes visual settings
    if fast:
        model.vis.quality.offsamples = 0
    renderer = mujoco.Renderer(model, height=height, width=width)
    option = mujoco.MjvOption()
    if fast:
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        option.sitegroup[:] = 0
    data, cam = mujoco.MjData(model), model.camera(names.TOP_CAMERA).id
    for q in traj.qpos:
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_camlight(model, data)
        renderer.update_scene(data, camera=cam, scene_option=option)
        renderer.render()
    renderer.close()


def _args() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int_in(1, 10**6), default=1000, help="env steps of the episode")
    p.add_argument("--reps", type=int_in(1, 1000), default=3,
                   help="repetitions (medians are reported)")
    p.add_argument("--width", type=int_in(MIN_SIDE, MAX_SIDE), default=640,
                   help="frame width in pixels")
    p.add_argument("--height", type=int_in(MIN_SIDE, MAX_SIDE), default=480,
                   help="frame height in pixels")
    p.add_argument("--seed", type=int_in(0, 2**31 - 1), default=0, help="world and policy seed")
    return p.parse_args()


def _report(args: argparse.Namespace, traj, times: dict[str, list[float]], t_roll: float,
            mp4_bytes: int) -> None:
    """The table, the 20 s target check and one JSON line."""
    frames = len(traj)
    med = {k: statistics.median(v) for k, v in times.items()}
    print(f"{frames} frames ({traj.steps[-1]} steps, path {traj.path_length[-1]:.1f} m, "
          f"coverage {100 * traj.coverage[-1]:.1f}%) at {args.width}x{args.height}, "
          f"{args.reps} reps, {usable_cpus()} CPUs, load average {os.getloadavg()[0]:.1f} "
          f"(other processes share the cores); rollout {t_roll:.2f} s")
    print(f"{'case':<10}{'median s':>10}{'frames/s':>10}{'min s':>8}{'max s':>8}")
    for k, v in times.items():
        print(f"{k:<10}{med[k]:>10.2f}{frames / med[k]:>10.1f}{min(v):>8.2f}{max(v):>8.2f}")
    per_1000 = med["mp4"] * 1000 / max(int(traj.steps[-1]), 1)
    print(f"mp4: {mp4_bytes / 1e6:.2f} MB; a 1000-step episode renders and encodes in "
          f"{per_1000:.1f} s (target <= 20 s: {'met' if per_1000 <= 20 else 'MISSED'})")
    print(json.dumps({"frames": frames, "width": args.width, "height": args.height,
                      "reps": args.reps, "cpus": usable_cpus(),
                      "machine": describe_machine(),
                      "loadavg_1min": round(os.getloadavg()[0], 2), "rollout_s": round(t_roll, 3),
                      "median_s": {k: round(v, 3) for k, v in med.items()},
                      "fps": {k: round(frames / v, 1) for k, v in med.items()},
                      "all_s": {k: [round(x, 3) for x in v] for k, v in times.items()}}))


def main() -> None:
    args = _args()
    try:  # the video's own checks (even sides), before any work
        rcfg = RenderConfig(policy="bounce", width=args.width, height=args.height)
    except ValueError as e:
        raise SystemExit(f"bench_render.py: error: {e}") from None
    env = gym.make(mjcov.ENV_ID)
    cfg = env.unwrapped.config
    policy = BouncePolicy(cfg.num_rangefinders, cfg.max_range, args.seed)
    t0 = time.perf_counter()
    traj = rollout(env, policy, seed=args.seed, max_steps=args.steps)
    t_roll = time.perf_counter() - t0
    env.close()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "bench.mp4"
        cases = {
            "raw": lambda: raw_renderer(traj, args.width, args.height, fast=False),
            "raw-fast": lambda: raw_renderer(traj, args.width, args.height, fast=True),
            "frames": lambda: [None for _ in episode_frames(traj, args.width, args.height)],
            "mp4": lambda: write_video([traj], out, rcfg, progress=False),
        }
        times: dict[str, list[float]] = {k: [] for k in cases}
        for _ in range(args.reps):
            for name, fn in cases.items():
                times[name].append(_timed(fn))
        _report(args, traj, times, t_roll, out.stat().st_size)


if __name__ == "__main__":
    main()
