"""The trainer's helpers: evaluation on held-out seeds, signals, devices, action scaling
(resuming a run and its history: mjcov.resume)."""

from __future__ import annotations

import math
import random
import signal
import threading
from collections.abc import Callable
from types import FrameType
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from tqdm import tqdm

import mjcov
from mjcov.config import EnvConfig
from mjcov.machine import usable_cpus
from mjcov.observation import Layout

EVAL_SEED_BASE = 10_000
"""Evaluation episode i resets with seed EVAL_SEED_BASE + i (training never uses these)."""
INFO_METRICS = ("coverage", "path_length", "overlap", "collisions")
"""Per-episode metrics read from the env's final info (nan where the env has none)."""
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
"""Signals that stop training cleanly (checkpoint first)."""


def resolve_device(name: str) -> torch.device:
    """auto: cuda when available, else cpu; cuda without a GPU is a one-line error."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise ValueError("device='cuda' but CUDA is not available here: use --device cpu or auto")
    return torch.device(name)


def resolve_threads(n: int) -> int:
    """0 means all the cores this process may use."""
    return n if n > 0 else usable_cpus()


def make_env(env_id: str, env_cfg: EnvConfig) -> gym.Env:
    """gymnasium.make(env_id), with the environment options for MjCoverage-v0 only."""
    if env_id == mjcov.ENV_ID:
        return gym.make(env_id, **env_cfg.to_kwargs())
    return gym.make(env_id)


def rank(metrics: dict[str, float]) -> tuple[float, float, float]:
    """Order of evaluations for best.pt: coverage, then shorter path, then return."""
    def finite(x: float) -> float:
        return x if math.isfinite(x) else -math.inf
    return finite(metrics["coverage"]), finite(-metrics["path_length"]), finite(metrics["return"])


def seeded_rngs(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    """Seed torch and Python's random with ``seed``; return the run's two numpy streams:
    one for exploration and replay sampling, one for the training episodes' map seeds."""
    torch.manual_seed(seed)
    random.seed(seed)
    return np.random.default_rng(seed), np.random.default_rng([seed, 1])


def rng_states(rng: np.random.Generator, seed_rng: np.random.Generator,
               device: torch.device) -> dict[str, Any]:
    """Every random state a run draws from, as checkpointable plain data."""
    states = {"numpy": rng.bit_generator.state, "seeds": seed_rng.bit_generator.state,
              "torch": torch.get_rng_state(), "python": random.getstate()}
    if device.type == "cuda":
        states["cuda"] = torch.cuda.get_rng_state(device)
    return states


def set_rng_states(states: dict[str, Any], rng: np.random.Generator,
                   seed_rng: np.random.Generator, device: torch.device) -> None:
    """Undo of rng_states: the run continues with the same random streams."""
    rng.bit_generator.state = states["numpy"]
    seed_rng.bit_generator.state = states["seeds"]
    torch.set_rng_state(states["torch"])
    random.setstate(states["python"])
    if device.type == "cuda" and "cuda" in states:
        torch.cuda.set_rng_state(states["cuda"], device)


class ThreadTuner:
    """Keeps the faster of 1 torch thread and all cores for the updates, re-checked as the
    machine's load changes. Measured on 2 cores: 2 threads ~1.5x faster than 1 when idle,
    but up to 20x slower while another process holds a core (OpenMP threads spin). It
    starts on 1 thread, the safe choice, and probes the other: a probe ends after one
    update that takes over 3x the best known time, so a bad probe costs little."""

    def __init__(self, max_threads: int, period: int = 500, window: int = 20) -> None:
        self.choices = (1, max_threads) if max_threads > 1 else (1,)
        self.period, self.window = period, window
        self.cost: dict[int, float] = {}
        """Threads -> median seconds per update in its latest window."""
        self.best = self.threads = self.choices[0]
        self.times: list[float] = []
        self.count, self.next_probe = 0, window
        torch.set_num_threads(self.threads)

    def record(self, seconds: float) -> None:
        """Account one update's time; switch threads when a window or a probe ends."""
        self.count += 1
        self.times.append(seconds)
        probing = self.threads != self.best
        if probing and self.best in self.cost and seconds > 3 * self.cost[self.best]:
            self._settle()  # clearly slower now: stop this probe at once
        elif len(self.times) >= self.window:
            if probing:
                self._settle()
            else:
                before = self.cost.get(self.threads, math.inf)
                self.cost[self.threads] = float(np.median(self.times))
                self.times = []
                slowed = self.cost[self.threads] > 2 * before  # the load changed: look again
                if len(self.choices) > 1 and (slowed or self.count >= self.next_probe):
                    self._use(next(n for n in self.choices if n != self.best))
                    self.next_probe = self.count + self.period

    def _settle(self) -> None:
        self.cost[self.threads] = float(np.median(self.times))
        self.best = min(self.cost, key=self.cost.__getitem__)
        self._use(self.best)

    def _use(self, threads: int) -> None:
        self.threads, self.times = threads, []
        torch.set_num_threads(threads)


def thread_tuner(num_threads: int, device: torch.device) -> ThreadTuner | None:
    """Set torch's thread count for the updates: ``num_threads`` (0: all usable cores)
    when given or on a GPU; otherwise a ThreadTuner that picks it as the run goes."""
    if num_threads or device.type == "cuda":
        torch.set_num_threads(resolve_threads(num_threads))
        return None
    return ThreadTuner(resolve_threads(0))


class ActionScaler:
    """Maps the actor's [-1, 1] actions to a Box action space's bounds."""

    def __init__(self, space: gym.Space) -> None:
        if not isinstance(space, gym.spaces.Box) or len(space.shape) != 1:
            raise ValueError(f"the trainer needs a 1-D Box action space, got {space}")
        if not (np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high))):
            raise ValueError(f"the action space must be bounded, got {space}")
        self.dim = int(space.shape[0])
        self.low, self.high = space.low.astype(np.float32), space.high.astype(np.float32)
        self.identity = bool(np.all(self.low == -1.0) and np.all(self.high == 1.0))

    def to_env(self, action: np.ndarray) -> np.ndarray:
        if self.identity:
            return action
        return self.low + (action + 1.0) * 0.5 * (self.high - self.low)


def layout_of(env: gym.Env, obs_dim: int) -> Layout:
    """The env's observation layout (name -> (start, stop, shape)) as plain Python data, for
    the checkpoint; one flat part for an env without one (a toy env). The layout itself is
    mjcov.observation.obs_layout's."""
    layout = getattr(env.unwrapped, "obs_layout", None) or {"obs": (0, obs_dim, (obs_dim,))}
    return {str(k): (int(v[0]), int(v[1]), tuple(int(s) for s in v[2])) for k, v in layout.items()}


class Evaluator:
    """Deterministic-policy episodes on the held-out seeds; means of the metrics."""

    def __init__(self, env: gym.Env, scaler: ActionScaler, episodes: int,
                 max_steps: int | None) -> None:
        self.env, self.scaler, self.episodes, self.max_steps = env, scaler, episodes, max_steps

    def episode(self, act: Callable[[np.ndarray], np.ndarray], seed: int) -> dict[str, float]:
        obs, info = self.env.reset(seed=seed)
        total, steps = 0.0, 0
        while True:
            obs, reward, terminated, truncated, info = self.env.step(self.scaler.to_env(act(obs)))
            total, steps = total + float(reward), steps + 1
            if terminated or truncated or (self.max_steps is not None and steps >= self.max_steps):
                break
        out = {k: float(info.get(k, math.nan)) for k in INFO_METRICS}
        return out | {"return": total, "steps": float(steps)}

    def __call__(self, act: Callable[[np.ndarray], np.ndarray]) -> dict[str, float]:
        rows = [self.episode(act, EVAL_SEED_BASE + i) for i in range(self.episodes)]
        return {k: float(np.mean([r[k] for r in rows])) for k in rows[0]}


def describe(metrics: dict[str, float]) -> str:
    """Short text of an evaluation's means: coverage, path length, return (where known)."""
    parts = []
    if math.isfinite(metrics.get("coverage", math.nan)):
        parts.append(f"cov={100 * metrics['coverage']:.1f}%")
    if math.isfinite(metrics.get("path_length", math.nan)):
        parts.append(f"path={metrics['path_length']:.1f}m")
    parts.append(f"ret={metrics.get('return', math.nan):.3g}")
    return " ".join(parts)


class StopOnSignal:
    """Turns SIGINT/SIGTERM into a flag the loop polls; a second signal acts at once."""

    def __init__(self) -> None:
        self.signal: str | None = None
        self._old: dict[int, Any] = {}

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        self.signal = signal.Signals(signum).name
        self._restore()

    def _restore(self) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)
        self._old = {}

    def __enter__(self) -> "StopOnSignal":
        if threading.current_thread() is threading.main_thread():
            self._old = {s: signal.signal(s, self._handle) for s in STOP_SIGNALS}
        return self

    def __exit__(self, *exc: object) -> None:
        self._restore()


def progress_bar(cfg: Any, initial: int) -> tqdm:
    """tqdm over env steps: rate (steps/s), time left, and the latest eval as postfix."""
    return tqdm(total=cfg.total_steps, initial=initial, unit="step", dynamic_ncols=True,
                smoothing=0.05, mininterval=1.0, disable=not cfg.progress)
