"""Evaluate policies on held-out maps: episodes -> records -> results.json.

Each episode runs one policy on one seeded world through MjCoverage-v0 and returns a
flat record of the paper's Table 1 metrics and more (see EPISODE_FIELDS). Episodes run
in parallel on local processes, or on a Ray cluster (``backend="ray"``, optional extra).
Tables and plots are made from the records by mjcov.report.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from mjcov.config import check_range
from mjcov.machine import describe_libraries, describe_machine
from mjcov.metrics import first_step, stopped_steps
from mjcov.records import episode_key, exclusive, load_records, network_path, write_json

EPISODE_FIELDS = ("policy", "spec", "seed", "grid_size", "known_map", "coverage", "path_length_m",
                  "planning_time_s", "steps", "overlap", "collisions", "t90_steps",
                  "t99_steps", "lower_bound_m", "length_ratio", "stopped_steps", "terminated",
                  "max_steps", "machine", "libraries")
"""Keys of every episode record."""
MAX_SEEDS = 100_000
"""The most maps one evaluation takes (a range is checked before it is built)."""
CURVE_POINTS = 60
"""Points kept of each episode's coverage-against-path-length curve."""


@dataclass(frozen=True)
class EvalConfig:
    """What mjcov-eval runs."""

    policy: tuple[str, ...] = ("random",)
    """Policies: random, spiral, boustrophedon, greedy, aco, ga, oracle, td3:PATH, ddpg:PATH."""
    seeds: str = "1000-1009"
    """World seeds, as a range 'A-B' (inclusive) or a comma list; below 2**31 (held out)."""
    grid_size: tuple[int, ...] = (40,)
    """Grid sizes to evaluate at."""
    out: str = field(default="runs/eval", metadata={"metavar": "DIR"})
    """Output directory for results.json, results.md and the plots. Episodes already in
    its results.json (an interrupted run, or other policies) are kept and reported too."""
    workers: int = 2
    """Local worker processes."""
    backend: Literal["local", "ray"] = "local"
    """Where episodes run: local processes, or a Ray cluster."""
    address: str | None = None
    """Ray cluster address (None starts or joins a local Ray instance)."""
    max_steps: int | None = None
    """Cap on env steps per episode (None: the env's own time limit)."""
    rerun: bool = False
    """Rerun episodes already recorded in OUT/results.json (default: keep them, run the rest)."""
    progress: bool = True
    """Show a progress bar over the episodes (episodes/s, time left)."""

    def __post_init__(self) -> None:
        check_range("workers", self.workers, 1, 256, integer=True)
        if self.max_steps is not None:
            check_range("max_steps", self.max_steps, 1, 10_000_000, integer=True)
        for g in self.grid_size:
            check_range("grid_size", g, 8, 500, integer=True)
        parse_seeds(self.seeds)
        if self.address is not None and self.backend != "ray":
            raise ValueError(f"address={self.address!r} is a Ray cluster's: it needs "
                             f"backend='ray' (got backend={self.backend!r})")

    def episodes(self) -> list[tuple[str, int, int]]:
        """Every (policy, grid_size, seed) to run."""
        seeds = parse_seeds(self.seeds)
        return [(p, g, s) for p in self.policy for g in self.grid_size for s in seeds]


def parse_seeds(text: str) -> list[int]:
    """'1000-1099' or '1,5,9' -> seeds; ValueError naming the bad text."""
    is_range = "-" in text.strip("-")
    try:
        numbers = [int(x) for x in text.split("-" if is_range else ",")]
        a, b = numbers if is_range else (0, 0)
    except ValueError:
        raise ValueError(f"seeds={text!r}: expected a range 'A-B' or a list '1,2,3'") from None
    if is_range and not 0 <= a <= b < 2**31:
        raise ValueError(f"seeds={text!r}: a range 'A-B' needs 0 <= A <= B < 2**31 (held out)")
    if is_range and b - a >= MAX_SEEDS:
        raise ValueError(f"seeds={text!r}: {b - a + 1} seeds; at most {MAX_SEEDS}")
    seeds = list(range(a, b + 1)) if is_range else numbers
    if not seeds or min(seeds) < 0 or max(seeds) >= 2**31:
        raise ValueError(f"seeds={text!r}: need at least one seed in [0, 2**31) (held out)")
    return seeds


def make_policy(spec: str, seed: int):
    """(label, policy) for a spec: a planner or 'random' by name, or 'td3:PATH'/'ddpg:PATH'."""
    from mjcov.rollout import PolicyError, load_policy

    path = network_path(spec)
    if path is None:
        return spec, load_policy(spec, seed=seed)
    label, policy = spec.partition(":")[0], load_policy(str(path), seed=seed)
    algo = getattr(policy, "algo", None)  # None: a planner's name, not a checkpoint
    if algo is None:
        raise PolicyError(f"policy {spec!r}: {path} is not a checkpoint; accepted: td3:PATH, "
                          "ddpg:PATH or a planner's name")
    if algo != label:  # the label names the algorithm in every table
        raise PolicyError(f"policy {spec!r}: that checkpoint was trained by {algo}; give it "
                          f"as {algo}:{path}")
    return label, policy


def run_episode(spec: str, grid_size: int, seed: int, max_steps: int | None = None,
                env_kwargs: dict[str, Any] | None = None, keep_path: bool = False,
                measure: Callable[[Any], dict[str, Any]] | None = None,
                watch: Callable[[Any], None] | None = None,
                perturb: Callable[[Any], Any] | None = None) -> dict[str, Any]:
    """One episode of one policy on one world: the record, a coverage curve and, with
    ``keep_path``, the robot's positions (for the path figure). ``measure(env)``, called
    on the env at the end, adds fields to the record (scripts/border_at_end.py);
    ``watch(env)`` is called after the reset and after every step
    (scripts/compass_agreement.py, scripts/where_it_stops.py);
    ``perturb(action)`` replaces each action before the env gets it
    (scripts/noisy_actions.py)."""
    from mjcov.env import CoverageEnv

    label, policy = make_policy(spec, seed)
    kwargs = dict(getattr(policy, "env_kwargs", {}) or {}) | (env_kwargs or {})
    kwargs["grid_size"] = grid_size
    env = CoverageEnv(**kwargs)
    ep = _drive(env, policy, seed, max_steps, watch, perturb)
    env.close()
    lower = env.layout.reachable_area / (2.0 * env.robot.radius)
    info, curve, path = ep.info, ep.curve, ep.path
    steps_cov = [(s, c) for s, c, _ in curve]
    keep = curve[:: max(1, len(curve) // CURVE_POINTS)] + [curve[-1]]
    extra = {"path": [[round(x, 3), round(y, 3)] for x, y in path]} if keep_path else {}
    if measure is not None:
        extra |= measure(env)
    return extra | {"policy": label, "spec": spec, "seed": seed, "grid_size": grid_size,
            "known_map": bool(getattr(getattr(policy, "planner", None), "known_map", False)),
            "coverage": info["coverage"], "path_length_m": info["path_length"],
            "planning_time_s": ep.thinking, "steps": info["steps"], "overlap": info["overlap"],
            "collisions": info["collisions"], "t90_steps": first_step(steps_cov, 0.90),
            "t99_steps": first_step(steps_cov, 0.99), "lower_bound_m": lower,
            "length_ratio": info["path_length"] / lower if lower > 0 else math.nan,
            "stopped_steps": stopped_steps(path),
            "terminated": ep.terminated, "max_steps": max_steps, "machine": describe_machine(),
            "libraries": describe_libraries(),
            "curve": [[s, round(c, 5), round(p, 4)] for s, c, p in keep]}


@dataclass
class _Episode:
    """What one driven episode leaves: its last info, (step, coverage, path length) after
    each step, the robot's positions, the policy's thinking time, and how it ended."""

    info: dict[str, Any]
    curve: list[tuple[int, float, float]]
    path: list[tuple[float, float]]
    thinking: float = 0.0
    terminated: bool = False


def _drive(env, policy, seed: int, max_steps: int | None, watch: Callable[[Any], None] | None,
           perturb: Callable[[Any], Any] | None) -> _Episode:
    """Reset the env on ``seed`` and let the policy drive it to the end or ``max_steps``."""
    obs, info = env.reset(seed=seed)
    if hasattr(policy, "reset"):
        policy.reset(env)
    limit = min(max_steps or info["max_episode_steps"], info["max_episode_steps"])
    ep = _Episode(info, [(0, info["coverage"], 0.0)], [env.pose[:2]])
    if watch is not None:
        watch(env)
    for _ in range(limit):
        t = time.perf_counter()
        action = policy.act(obs, ep.info)
        ep.thinking += time.perf_counter() - t
        if perturb is not None:
            action = perturb(action)
        obs, _, terminated, truncated, ep.info = env.step(action)
        ep.curve.append((ep.info["steps"], ep.info["coverage"], ep.info["path_length"]))
        if watch is not None:
            watch(env)
        ep.path.append(env.pose[:2])  # the env's own, not the physics' again
        if terminated or truncated:
            ep.terminated = bool(terminated)
            break
    return ep


def _run(job: tuple[str, int, int, int | None, bool]) -> dict[str, Any]:
    """One episode in a worker (or in this process with one worker)."""
    spec, grid, seed, max_steps, keep_path = job
    return run_episode(spec, grid, seed, max_steps, keep_path=keep_path)


def run_all(cfg: EvalConfig, progress=None, save: Path | None = None) -> list[dict[str, Any]]:
    """Run every episode of ``cfg``; ``progress`` (tqdm-like) is advanced per episode.

    With ``save``, the records already there are kept (unless ``cfg.rerun``), only the
    missing episodes run, and the file is rewritten after each one, so that an interrupted
    evaluation loses at most the episodes in flight. The first seed's episodes keep their
    path, for the shared-map figure."""
    for spec in cfg.policy:  # fail fast, in this process, on a bad policy
        make_policy(spec, 0)
    if save is not None:
        with exclusive(save.parent):
            return _run_missing(cfg, progress, save)
    return _run_missing(cfg, progress, None)


def _run_missing(cfg: EvalConfig, progress, save: Path | None) -> list[dict[str, Any]]:
    first = parse_seeds(cfg.seeds)[0]
    records = [] if (save is None or cfg.rerun) else load_records(save)
    _check_caps(records, cfg.max_steps, save)
    done = {episode_key(r) for r in records}
    jobs = [(p, g, s, cfg.max_steps, s == first) for p, g, s in cfg.episodes()
            if (p, g, s) not in done]
    if progress is not None and len(jobs) < len(cfg.episodes()):
        progress.update(len(cfg.episodes()) - len(jobs))
    for rec in _results(cfg, jobs):
        records.append(rec)
        if save is not None:
            write_json(records, save)
        progress and progress.update(1)
    return sorted(records, key=lambda r: (r["policy"], r["grid_size"], r["seed"]))


def _check_caps(records: list[dict[str, Any]], max_steps: int | None,
                save: Path | None) -> None:
    """Refuse to add episodes to a file whose episodes ran under another step cap: a table
    would mix the two, and an episode kept from it would stand for this run's. Records
    from before the cap was recorded say nothing about it and are not checked."""
    other = {r["max_steps"] for r in records if "max_steps" in r} - {max_steps}
    if other:
        caps = ", ".join(sorted(map(str, other)))
        raise ValueError(f"{save}: holds episodes run with max_steps={caps} (this run: "
                         f"max_steps={max_steps}); pass --rerun or choose another --out")


def _results(cfg: EvalConfig, jobs: list):
    """Records of ``jobs`` as they finish, on the configured backend."""
    if not jobs:
        return
    if cfg.backend == "ray":
        yield from _run_ray(jobs, cfg.address)
    else:
        yield from map_local(_run, jobs, cfg.workers)


def map_local(fn: Callable[[Any], Any], jobs: list, workers: int,
              ordered: bool = False) -> Iterator[Any]:
    """``fn`` over ``jobs``: in this process with one worker, else on ``workers`` spawned
    processes (results as they finish, or in the jobs' order with ``ordered``). ``fn``
    must be importable by name (a module-level function) for the workers."""
    if workers == 1:
        yield from map(fn, jobs)
        return
    import multiprocessing as mp

    with mp.get_context("spawn").Pool(min(workers, len(jobs))) as pool:
        yield from (pool.imap if ordered else pool.imap_unordered)(fn, jobs)


def _run_ray(jobs: list, address: str | None):
    try:
        import ray
    except ImportError:
        raise ValueError("backend='ray' needs Ray: pip install 'mjcov[ray]'") from None
    try:
        ray.init(address=address, ignore_reinit_error=True, log_to_driver=False)
    except Exception as e:  # Ray raises many kinds; its message may not name the address
        first = (str(e).strip().splitlines() or [type(e).__name__])[0]
        raise ValueError(f"cannot start or join a Ray cluster at address={address!r} "
                         f"({first})") from None
    remote = ray.remote(_run)
    pending = [remote.remote(job) for job in jobs]
    while pending:
        done, pending = ray.wait(pending)
        yield from ray.get(done)
