"""What a training run is told (TrainConfig) and what it reports back (TrainResult).

Kept apart from the loop (mjcov.train): the settings and their checks, not the
machinery. ``mjcov.train`` re-exports both.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import mjcov
from mjcov.config import check_range
from mjcov.policies import HANDOVER_DRIVERS


INVOCATION_ONLY = ("resume", "change_task")
"""TrainConfig fields that describe one invocation: a resume takes every other option it
is not given from the checkpoint's saved config, never these."""

LEARNING_OPTIONS = ("learning_starts", "utd_ratio", "buffer_size", "train_grid_sizes",
                    "handover_share", "handover_planner", "handover_coverage",
                    "eval_every", "eval_episodes", "eval_max_steps")
"""TrainConfig fields that shape what a run learns or how it is evaluated: a resume that
changes one records it in the run's history. The others name files, count steps or
describe one invocation; the seed does nothing on resume (the RNG states are restored)."""
EVAL_OPTIONS = ("eval_episodes", "eval_max_steps")
"""LEARNING_OPTIONS that change what an evaluation measures: a resume that changes one
starts best.pt afresh, as a new task does."""


@dataclass(frozen=True)
class TrainConfig:
    """How long and how to train, evaluate and checkpoint."""

    total_steps: int = 200_000
    """Env steps to train for (counted across resumes)."""
    seed: int = 0
    """Seed of the networks' init, exploration, replay sampling and training-map seeds (a
    resume restores the run's RNG states and keeps its seed; mjcov-train refuses a
    different one there)."""
    out: str | None = field(default=None, metadata={"metavar": "DIR"})
    """Run folder; None: runs/<algo>-<timestamp> (on resume: the checkpoint's folder, from
    its latest.pt only). A folder that holds another run is refused, not written over."""
    env_id: str = mjcov.ENV_ID
    """Gymnasium id of the env; the environment options apply to MjCoverage-v0 only."""
    learning_starts: int = 25_000
    """Env steps of uniformly random actions before the first update (Fujimoto's 25k)."""
    utd_ratio: float = 1.0
    """Gradient updates per env step after learning_starts (the update-to-data ratio; 1 is
    Fujimoto's; 0.25: one update every 4 env steps, ~4x the env steps per second on CPU).
    Changed on resume (as learning_starts), it applies from the resume on."""
    train_grid_sizes: tuple[int, ...] = ()
    """Grid sizes of the training maps, one per episode chosen by its seed (repeat a size to
    weight it: 40 40 100), for a curriculum over map size; empty, the default: the env's
    --grid-size only (given with no sizes on resume: back to --grid-size only). Evaluation
    and the saved policy keep --grid-size. MjCoverage-v0 only."""
    handover_share: float = 0.0
    """Share of training episodes (0 to 1) that a driver (handover_planner) begins: it
    drives from the start to a coverage drawn from handover_coverage, then hands the robot
    and the maps it built to the policy, whose time limit counts from there
    (mjcov.handover). Its steps are neither stored nor counted. So training sees the late
    phase (a training episode of 1000 steps ends near 65%); evaluation always starts
    plainly. 0: off. MjCoverage-v0 only."""
    handover_planner: Literal["spiral", "boustrophedon", "greedy", "policy"] = "boustrophedon"
    """What drives a handed-over episode's first part: an online planner (it sees only the
    robot's own maps), or "policy", the actor being trained, deterministic as in an
    evaluation, for at most two of the training env's time limits (so it hands over the
    floor it leaves itself; with the recipe's factor 1 and the benchmark's 3, within the
    first two thirds of an evaluation episode)."""
    handover_coverage: tuple[float, float] = (0.5, 0.95)
    """Low and high end of the coverage at which the driver hands over, drawn uniformly
    per episode; high below the env's coverage_goal."""
    eval_every: int = 10_000
    """Evaluate (and write latest.pt, metrics.csv, curves.png) every this many env steps."""
    eval_episodes: int = 5
    """Episodes per evaluation, on the held-out seeds 10_000 + i."""
    eval_max_steps: int | None = None
    """Cap on the steps of one evaluation episode; None: the env's own time limit."""
    buffer_size: int = 200_000
    """Replay capacity in transitions (float32 obs and next_obs: ~16.6 KB each at 2070 dims)."""
    keep_checkpoints: bool = False
    """Also keep each evaluation's checkpoint as checkpoints/step-<N>.pt (29 MB each at the
    default sizes), e.g. to pick one on validation maps with mjcov-eval afterwards."""
    save_replay: bool = True
    """Save the replay buffer beside latest.pt at exit (replay-<step>.npz, the one latest.pt
    names; the older ones go once latest.pt names the new one), so --resume continues with
    it."""
    replay_every: int = 100_000
    """With save_replay, also save the replay buffer with latest.pt at the first evaluation
    this many env steps after its last save (about a second at 300k transitions of 387
    dims), so a run killed outright, with no chance to save at exit (its machine taken
    away), resumes with a buffer at most this much older than latest.pt, not an empty one.
    0: at exit only."""
    resume: str | None = field(default=None, metadata={"metavar": "CHECKPOINT"})
    """Checkpoint to continue from: step count, networks, optimisers, RNG states (and replay).
    In mjcov-train, options not given take the checkpoint's values; TD3 options given (e.g.
    --gamma, not the network's shape) apply from here on (replayed n-step returns keep the
    old gamma). config.json's history lists each part of the run: its first step, machine,
    device and changed settings (env, TD3 and runconfig.LEARNING_OPTIONS). Any checkpoint
    but a run folder's latest.pt (best.pt, a kept step-<N>.pt) needs --out."""
    change_task: bool = False
    """On resume, let the task's env arguments (obstacles, time limit, stall limit, reward
    weights) differ from the checkpoint's, e.g. for a curriculum; what the policy senses
    must still match. The replay buffer keeps the old task's transitions; best.pt is then
    picked among the new task's evaluations."""
    device: Literal["auto", "cpu", "cuda"] = "auto"
    """Where the networks run; auto: cuda when available."""
    num_threads: int = 0
    """Torch CPU threads; 0: auto, the faster of 1 and all cores, re-measured as the run goes
    (2 threads: ~1.5x faster on an idle 2-core machine, up to 20x slower on a busy one)."""
    progress: bool = True
    """Show a progress bar (steps/s, latest eval coverage and path length, time left)."""

    def __post_init__(self) -> None:
        check_range("total_steps", self.total_steps, 1, 10**12, integer=True)
        check_range("seed", self.seed, 0, 2**63 - 1, integer=True)
        check_range("learning_starts", self.learning_starts, 0, 10**12, integer=True)
        check_range("utd_ratio", self.utd_ratio, 0.01, 64.0)
        check_range("eval_every", self.eval_every, 1, 10**12, integer=True)
        check_range("eval_episodes", self.eval_episodes, 1, 10_000, integer=True)
        if self.eval_max_steps is not None:
            check_range("eval_max_steps", self.eval_max_steps, 1, 10**9, integer=True)
        check_range("buffer_size", self.buffer_size, 1, 10**12, integer=True)
        check_range("replay_every", self.replay_every, 0, 10**12, integer=True)
        object.__setattr__(self, "train_grid_sizes", tuple(self.train_grid_sizes))
        for g in self.train_grid_sizes:
            check_range("train_grid_sizes", g, 8, 500, integer=True)
        if self.train_grid_sizes and self.env_id != mjcov.ENV_ID:
            raise ValueError(f"train_grid_sizes needs env_id={mjcov.ENV_ID!r} "
                             f"(got {self.env_id!r})")
        check_range("handover_share", self.handover_share, 0.0, 1.0)
        if self.handover_planner not in HANDOVER_DRIVERS:
            raise ValueError(f"handover_planner={self.handover_planner!r} must be one of: "
                             f"{', '.join(HANDOVER_DRIVERS)}")
        object.__setattr__(self, "handover_coverage", tuple(self.handover_coverage))
        if len(self.handover_coverage) != 2 or not (
                0.0 <= self.handover_coverage[0] <= self.handover_coverage[1] < 1.0):
            raise ValueError(f"handover_coverage={self.handover_coverage} must be two numbers "
                             "0 <= low <= high < 1")
        if self.handover_share and self.env_id != mjcov.ENV_ID:
            raise ValueError(f"handover_share needs env_id={mjcov.ENV_ID!r} (got {self.env_id!r})")
        check_range("num_threads", self.num_threads, 0, 1024, integer=True)
        if self.change_task and not self.resume:
            raise ValueError("change_task=True needs resume=CHECKPOINT (a run to continue)")
        if self.device not in ("auto", "cpu", "cuda"):
            raise ValueError(f"device={self.device!r} must be one of: auto, cpu, cuda")


@dataclass
class TrainResult:
    """What a finished (or interrupted) run did."""

    run_dir: Path
    step: int
    interrupted: str | None
    """The signal's name (SIGINT, SIGTERM) when stopped early, else None."""
    latest: Path
    best_metrics: dict[str, float] | None
    learn_steps: int = 0
    """Env steps taken with updates in this process (after learning starts)."""
    learn_seconds: float = 0.0
    """Wall time of those steps, evaluations excluded."""
    learn_cpu_seconds: float = 0.0
    """CPU time of this process over those steps (all its threads)."""

