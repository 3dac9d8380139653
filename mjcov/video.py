"""Film recorded trajectories: replayed frames, an H.264 MP4 and a PNG figure, written
atomically (a temporary file in the target folder, then ``os.replace``).

Rendering happens after the rollout: each recorded qpos goes into a fresh MjData
(``mj_kinematics`` + ``mj_camlight``: 1 us, no physics) and the newly covered cells into
the floor texture. Frames stream to ffmpeg (imageio-ffmpeg's binary) through a pipe, so
encoding runs on the second core while the next frame renders.

Nothing here imports mujoco at module level (see mjcov.render.require_gl).
"""

from __future__ import annotations

import contextlib
import os
import secrets
import subprocess
import tempfile
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO, Literal

import numpy as np

from mjcov import names
from mjcov.config import check_range
from mjcov.overlay import draw_overlay
from mjcov.render import (CAMERA_MODES, MAX_SIDE, MIN_SIDE, TRAIL_TOLERANCE_PX, TopDownRenderer,
                          simplify_path)

VIDEO_SUFFIX, PNG_SUFFIX = ".mp4", ".png"
"""Accepted output file extensions."""
X264_PRESET = "veryfast"
"""libx264 preset. Measured here on 640x480 coverage frames (2 cores): veryfast encodes
525 frames/s at 160 kB per 400 frames; ultrafast 790/s but 3x the size; medium 265/s."""
X264_CRF = 23
"""libx264 constant rate factor (x264's default quality)."""
TRAIL_MAX_SEGMENTS = 8000
"""Trail segments at most; a longer path is simplified with a larger tolerance."""


@dataclass(frozen=True)
class RenderConfig:
    """What to roll out and how to film it (mjcov-render's options)."""

    checkpoint: str | None = field(default=None, metadata={"metavar": "PATH"})
    """A checkpoint written by mjcov-train: its learned policy is filmed (default, without
    --policy: the shipped assets/checkpoints/td3_grid40.pt)."""
    policy: str | None = None
    """A non-learned policy to film instead of a checkpoint: random, or a registered planner."""
    out: str = field(default="coverage.mp4", metadata={"metavar": "FILE"})
    """The MP4 file to write."""
    png: str | None = None
    """Also write the last frame as a PNG figure to this file."""
    seed: int = 0
    """Seed of the generated worlds and of the policy."""
    grid_size: int | None = None
    """Cells per side of the arena; none: the checkpoint's (the env's default for --policy)."""
    episodes: int = 1
    """Episodes to film one after another, each in a new world."""
    max_steps: int | None = None
    """Env steps per episode at most; none: until the episode ends (the env's time limit)."""
    width: int = 640
    """Frame width in pixels (even, for H.264's 4:2:0 chroma)."""
    height: int = 480
    """Frame height in pixels (even)."""
    fps: int = 30
    """Frames per second of the video; one frame per env step (10 steps per simulated second)."""
    camera: Literal["top", "follow"] = "top"
    """top: the fixed overhead camera; follow: a camera tracking the robot from above."""

    def __post_init__(self) -> None:
        if self.checkpoint is None and self.policy is None:
            if not names.SHIPPED_CHECKPOINT.exists():
                raise ValueError("nothing to film: give --checkpoint PATH or --policy NAME "
                                 "(e.g. --policy random)")
            object.__setattr__(self, "checkpoint", str(names.SHIPPED_CHECKPOINT))
        if self.checkpoint is not None and self.policy is not None:
            raise ValueError(f"give --checkpoint or --policy, not both (got checkpoint="
                             f"{self.checkpoint!r}, policy={self.policy!r})")
        _check_suffix("out", self.out, VIDEO_SUFFIX)
        if self.png is not None:
            _check_suffix("png", self.png, PNG_SUFFIX)
        check_range("seed", self.seed, 0, 2**63 - 1, integer=True)
        if self.grid_size is not None:
            check_range("grid_size", self.grid_size, 8, 500, integer=True)
        check_range("episodes", self.episodes, 1, 1000, integer=True)
        if self.max_steps is not None:
            check_range("max_steps", self.max_steps, 1, 10**7, integer=True)
        for name in ("width", "height"):
            value = getattr(self, name)
            check_range(name, value, MIN_SIDE, MAX_SIDE, integer=True)
            if value % 2:
                raise ValueError(f"{name}={value} must be even (H.264 with 4:2:0 chroma)")
        check_range("fps", self.fps, 1, 240, integer=True)
        if self.camera not in CAMERA_MODES:
            raise ValueError(f"camera={self.camera!r}; accepted: {', '.join(CAMERA_MODES)}")


def _check_suffix(name: str, path: str, suffix: str) -> None:
    if Path(path).suffix.lower() != suffix:
        raise ValueError(f"{name}={path!r} must be a {suffix} file")


# -- atomic output -------------------------------------------------------------------
@contextlib.contextmanager
def atomic_outputs(paths: Sequence[Path]) -> Iterator[list[Path]]:
    """Temporary files next to ``paths``; moved onto them only if the block succeeds,
    removed otherwise. Creating them up front checks that every target is writable."""
    temps: list[Path] = []
    try:
        for path in paths:
            if path.is_dir():
                raise OSError(f"cannot write {path}: it is a directory")
            tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.part")
            try:  # os.open, not mkstemp: the umask applies, as to any file the user writes
                os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
            except OSError as exc:
                raise OSError(f"cannot write {path}: {exc.strerror or exc}") from None
            temps.append(tmp)
        yield temps
        for tmp, path in zip(temps, paths):
            os.replace(tmp, path)
    finally:
        for tmp in temps:
            tmp.unlink(missing_ok=True)


class Mp4Writer:
    """RGB frames -> H.264 MP4 through an ffmpeg subprocess; OSError with ffmpeg's reason."""

    def __init__(self, path: Path, width: int, height: int, fps: int) -> None:
        import imageio_ffmpeg

        self.path, self.frames = path, 0
        try:
            exe = imageio_ffmpeg.get_ffmpeg_exe()
        except RuntimeError as exc:  # no bundled binary and none on PATH
            raise OSError(f"cannot encode {path}: no ffmpeg ({exc}); pip install "
                          f"imageio-ffmpeg") from None
        cmd = [exe, "-y", "-loglevel", "error",
               "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{width}x{height}", "-r", str(fps),
               "-i", "-", "-an", "-c:v", "libx264", "-preset", X264_PRESET, "-crf", str(X264_CRF),
               "-pix_fmt", "yuv420p", "-movflags", "+faststart", "-f", "mp4", str(path)]
        self._log: BinaryIO = tempfile.TemporaryFile()
        self._proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                                      stderr=self._log)

    def write(self, frame: np.ndarray) -> None:
        stdin: BinaryIO = self._proc.stdin  # type: ignore[assignment]
        try:
            stdin.write(memoryview(np.ascontiguousarray(frame)))
        except OSError:  # ffmpeg died: report why
            self._proc.wait()
            raise OSError(f"cannot encode {self.path}: {self._reason()}") from None
        self.frames += 1

    def close(self) -> None:
        """Finish the file; OSError if ffmpeg failed."""
        with contextlib.suppress(OSError):
            self._proc.stdin.close()  # type: ignore[union-attr]
        if self._proc.wait() != 0:
            raise OSError(f"cannot encode {self.path}: {self._reason()}")
        self._log.close()

    def abort(self) -> None:
        """Stop ffmpeg without finishing the file."""
        self._proc.kill()
        self._proc.wait()
        self._log.close()

    def _reason(self) -> str:
        self._log.seek(0)
        lines = self._log.read().decode(errors="replace").strip().splitlines()
        return lines[-1] if lines else f"ffmpeg exited with code {self._proc.returncode}"


# -- frames --------------------------------------------------------------------------
def overlay_items(traj: Any, t: int, episode: int = 0, episodes: int = 1) -> list[str]:
    """The overlay's text for state ``t``: step, coverage rate, path length (and episode)."""
    items = [f"step {int(traj.steps[t])}", f"coverage {100.0 * float(traj.coverage[t]):.1f}%",
             f"path {float(traj.path_length[t]):.2f} m"]
    return ([f"episode {episode + 1}/{episodes}"] if episodes > 1 else []) + items


def trail_indices(xy: np.ndarray, tolerance: float) -> np.ndarray:
    """simplify_path, coarsened until the trail fits TRAIL_MAX_SEGMENTS."""
    kept = simplify_path(xy, tolerance)
    while len(kept) > TRAIL_MAX_SEGMENTS:
        tolerance *= 2.0
        kept = simplify_path(xy, tolerance)
    return kept


def episode_frames(traj: Any, width: int, height: int, camera: str = "top",
                   episode: int = 0, episodes: int = 1) -> Iterator[np.ndarray]:
    """The frames of one recorded episode, one per state: coverage so far, the trail,
    the start (black) and the current end (red), and the overlay."""
    import mujoco

    model = traj.model
    renderer = TopDownRenderer(model, width, height, camera)  # type: ignore[arg-type]
    try:
        data = mujoco.MjData(model)
        xy = np.ascontiguousarray(traj.positions)
        kept = trail_indices(xy, TRAIL_TOLERANCE_PX * renderer.metres_per_pixel)
        renderer.set_coverage(np.zeros((traj.grid_size, traj.grid_size), dtype=bool))
        for t in range(len(traj)):
            data.qpos[:] = traj.qpos[t]
            mujoco.mj_kinematics(model, data)
            mujoco.mj_camlight(model, data)
            renderer.mark_cells(traj.new_cells(t))
            j = int(np.searchsorted(kept, t, side="right"))
            path = xy[kept[:j]] if kept[j - 1] == t else np.vstack([xy[kept[:j]], xy[t]])
            frame = renderer.draw(data, path=path, start=xy[0], end=xy[t])
            draw_overlay(frame, overlay_items(traj, t, episode, episodes))
            yield frame
    finally:
        renderer.close()


def write_video(trajs: Sequence[Any], path: Path, cfg: RenderConfig,
                progress: bool = True) -> np.ndarray:
    """Encode every episode's frames into ``path``; return the last frame."""
    from tqdm import tqdm

    writer = Mp4Writer(path, cfg.width, cfg.height, cfg.fps)
    last = None
    try:
        with tqdm(total=sum(len(t) for t in trajs), unit="frame", desc="render",
                  disable=not progress, dynamic_ncols=True) as bar:
            for k, traj in enumerate(trajs):
                for last in episode_frames(traj, cfg.width, cfg.height, cfg.camera, k, len(trajs)):
                    writer.write(last)
                    bar.update()
    except BaseException:
        writer.abort()
        raise
    writer.close()
    assert last is not None
    return last


def write_png(path: Path, frame: np.ndarray) -> None:
    """Save ``frame`` as a PNG (whatever the file's extension)."""
    from PIL import Image

    Image.fromarray(frame).save(path, format="PNG")


def run(cfg: RenderConfig, progress: bool = True) -> str:
    """Roll the policy out, film it, write the files; a one-line summary of what was written.

    Raises ValueError (bad value, PolicyError), OSError (output) or RenderError (GL).
    """
    from tqdm import tqdm

    from mjcov.rollout import load_checkpoint_policy, load_policy, make_env, rollouts

    outputs = [Path(cfg.out)] + ([Path(cfg.png)] if cfg.png else [])
    with atomic_outputs(outputs) as temps:
        policy = (load_checkpoint_policy(cfg.checkpoint) if cfg.checkpoint is not None
                  else load_policy(str(cfg.policy), cfg.seed))
        env = make_env(policy, cfg.grid_size)
        total = cfg.episodes * cfg.max_steps if cfg.max_steps else None
        try:
            with tqdm(total=total, unit="step", desc="rollout", disable=not progress,
                      dynamic_ncols=True) as bar:
                trajs = rollouts(env, policy, cfg.episodes, cfg.seed, cfg.max_steps, bar.update)
        finally:
            env.close()
        last = write_video(trajs, temps[0], cfg, progress)
        if cfg.png:
            write_png(temps[1], last)
    frames = sum(len(t) for t in trajs)
    end = trajs[-1]
    wrote = " and ".join(str(p) for p in outputs)
    return (f"wrote {wrote}: {frames} frames, {len(trajs)} episode(s), {frames / cfg.fps:.1f} s "
            f"at {cfg.fps} fps; last episode: coverage {100 * end.coverage[-1]:.1f}%, "
            f"path {end.path_length[-1]:.2f} m, {int(end.steps[-1])} steps")

