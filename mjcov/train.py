"""The TD3 training loop: exploration, updates, held-out evaluation and checkpoints.

Gymnasium 1.x semantics: ``terminated`` ends the bootstrap, ``truncated`` (a time limit)
does not; the loop calls ``env.reset`` itself. Training episodes reset with seeds drawn
from their own RNG in [2**31, 2**63); evaluation uses seeds 10_000 + i, which training
never sees (seeds below 2**31 are reserved for evaluation).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch

import mjcov
from mjcov import checkpoint, runlog
from mjcov.agent import TD3Config, make_networks, make_optimisers, td3_update, to_batch
from mjcov.atomic import make_folder
from mjcov.config import TRAINING_ONLY_ARGS, EnvConfig
from mjcov.gridmix import train_and_eval_envs
from mjcov.handover import HandoverStart
from mjcov.noise import Exploration, ExplorationNoise, StuckBursts
from mjcov.replay import NStepWriter, ReplayBuffer, available_memory, format_bytes
from mjcov.runconfig import EVAL_OPTIONS, TrainConfig, TrainResult
from mjcov.runlog import BEST, LATEST
from mjcov.resume import (PLACE, describe_changes, extend_history, first_schedule,
                          learner_changes, load_to_continue, option_changes, resumed_schedule,
                          segment, setting_changes)
from mjcov.trainutil import (ActionScaler, Evaluator, StopOnSignal, describe, layout_of,
                             progress_bar, rank, resolve_device, rng_states, seeded_rngs,
                             set_rng_states, thread_tuner)

TRAIN_SEEDS = (2**31, 2**63)
"""Training episodes reset with seeds drawn from [low, high)."""


class Trainer:
    """One training run; ``run()`` trains until total_steps or a SIGINT/SIGTERM."""

    def __init__(self, cfg: TrainConfig, td3: TD3Config, env_cfg: EnvConfig,
                 env_fn: Callable[[], gym.Env] | None = None,
                 log: Callable[[str], Any] = print) -> None:
        self.cfg, self.td3, self.env_cfg, self.log = cfg, td3, env_cfg, log
        self.run_dir = (Path(cfg.out) if cfg.out else runlog.resume_dir(cfg.resume)
                        if cfg.resume else runlog.default_run_dir(td3.algo))  # fails early
        # The env's arguments, saved in checkpoints; envs other than MjCoverage-v0 take none.
        self.env_kwargs = env_cfg.to_kwargs() if cfg.env_id == mjcov.ENV_ID else {}
        self.device = resolve_device(cfg.device)
        self.tuner = thread_tuner(cfg.num_threads, self.device)
        plain, eval_env = train_and_eval_envs(cfg.env_id, env_cfg, cfg.train_grid_sizes, env_fn)
        self.env = self._training_env(plain)
        self.scaler = ActionScaler(self.env.action_space)
        self.obs_dim, self.act_dim = int(np.prod(self.env.observation_space.shape)), self.scaler.dim
        self.evaluator = Evaluator(eval_env, self.scaler, cfg.eval_episodes, cfg.eval_max_steps)
        self.rng, self.seed_rng = seeded_rngs(cfg.seed)
        self.layout = layout_of(eval_env, self.obs_dim)  # the policy's env's
        # The networks come before the replay buffer, so a bad network setting (a map CNN on
        # an env without maps) fails before a big allocation; neither draws from self.rng.
        self.nets = make_networks(self.obs_dim, self.act_dim, td3, self.device, self.layout)
        self.opts = make_optimisers(self.nets, td3)
        self.dtype = self.nets.critic.obs_layer.dtype  # obs-matmul dtype make_networks chose
        self.replay = ReplayBuffer(cfg.buffer_size, self.obs_dim, self.act_dim)
        self.log(f"replay buffer: {cfg.buffer_size} transitions x {self.obs_dim} obs dims = "
                 f"{format_bytes(self.replay.nbytes)} preallocated float32 "
                 f"(memory available: {format_bytes(available_memory() or 0)})")
        self.explore = Exploration(
            ExplorationNoise(self.act_dim, td3.exploration_noise, td3.noise_correlation,
                             self.rng),
            StuckBursts(self.act_dim, td3.stuck_steps, td3.burst_steps, self.rng))
        if td3.stuck_steps:  # does the env report coverage? (a bad setting fails here)
            self.explore.reset(plain.reset(seed=0)[1])
        self.writer = NStepWriter(self.replay, td3.n_step, td3.gamma)
        self.step = self.updates = self.episodes = 0
        self.schedule = first_schedule(cfg.learning_starts)  # (origin, base) of the updates
        self.elapsed, self.best = 0.0, None  # elapsed: wall seconds of earlier run() calls
        self.replay_step: int | None = None  # the step and name of the replay file that
        self.replay_file: str | None = None  # latest.pt names, beside it
        self._since: float | None = None  # perf_counter() at the start of the current one
        self.losses: dict[str, torch.Tensor] = {}
        self._open_run()

    def _training_env(self, env: gym.Env) -> gym.Env:
        """``env``, with handover starts if asked; their "policy" driver is this run's
        deterministic actor, looked up each time it drives (so a resumed run's)."""
        cfg = self.cfg
        if not cfg.handover_share:
            return env
        return HandoverStart(env, cfg.handover_share, cfg.handover_planner,
                             cfg.handover_coverage, lambda obs: self.scaler.to_env(self.act(obs)))

    def _open_run(self) -> None:
        """The run folder, the state a resume restores, the metrics log and config.json."""
        cfg = self.cfg
        self.history = [self._segment({})]  # where and with what each part of it trained
        runlog.check_run_dir(self.run_dir, cfg.resume)  # before a resume reads anything
        resume_step = self._restore(cfg.resume) if cfg.resume else None
        make_folder(self.run_dir)
        self.metrics = runlog.MetricsLog(self.run_dir, resume_step)
        runlog.write_config(self.run_dir, self._configs())

    def _segment(self, changed: dict[str, list[Any]]) -> dict[str, Any]:
        """This process's part of the run's history."""
        return segment(self.step, changed, str(self.device), str(self.dtype))

    def _configs(self) -> dict[str, Any]:
        """config.json: the settings, and where this part runs (its history entry's)."""
        here = {k: self.history[-1][k] for k in PLACE}
        return {"train": dataclasses.asdict(self.cfg) | {"out": str(self.run_dir)},
                "td3": dataclasses.asdict(self.td3), "env": self.env_kwargs,
                "obs_dim": self.obs_dim, "act_dim": self.act_dim, **here,
                "torch_threads": "auto" if self.tuner else torch.get_num_threads(),
                "history": self.history}

    # ----- the loop -------------------------------------------------------------------
    def run(self) -> TrainResult:
        """Train; evaluate every eval_every steps; save latest.pt at the end or on a signal."""
        self.log(f"run directory: {self.run_dir}")
        self._since = time.perf_counter()
        try:
            with StopOnSignal() as stop, progress_bar(self.cfg, self.step) as bar:
                learn = self._loop(stop, bar)
        finally:
            self.env.close()
            self.evaluator.env.close()
        self.elapsed, self._since = self._clock(), None
        latest = self._save_latest(with_replay=self.cfg.save_replay)
        runlog.plot_curves(self.metrics.rows, self.run_dir / runlog.CURVES_FILE, self._title())
        # a signal after the last step cut nothing short: the run is complete
        cut = stop.signal if self.step < self.cfg.total_steps else None
        return TrainResult(self.run_dir, self.step, cut, latest, self.best, *learn)

    def _loop(self, stop: StopOnSignal, bar: Any) -> tuple[int, float, float]:
        """Steps until total_steps or a signal; returns (steps with updates, their wall and
        CPU seconds)."""
        learn_steps, learn_time, learn_cpu = 0, 0.0, 0.0
        obs = self._reset()
        while self.step < self.cfg.total_steps and stop.signal is None:
            t0, c0 = time.perf_counter(), time.process_time()
            obs = self._collect(obs)
            if self._learning():
                while self.updates < self._updates_due():
                    self._update()
                learn_steps += 1
                learn_time += time.perf_counter() - t0
                learn_cpu += time.process_time() - c0
            bar.update(1)
            if self.step % self.cfg.eval_every == 0:
                self._evaluate(bar)
        last_eval = self.metrics.rows[-1]["step"] if self.metrics.rows else None
        if self.step >= self.cfg.total_steps and last_eval != self.step:
            self._evaluate(bar)  # a complete run's final policy is always evaluated
        return learn_steps, learn_time, learn_cpu

    def _title(self) -> str:
        return f"{self.td3.algo.upper()} on {self.cfg.env_id} (seed {self.cfg.seed})"

    def _reset(self) -> np.ndarray:
        seed = int(self.seed_rng.integers(*TRAIN_SEEDS, dtype=np.uint64))
        obs, info = self.env.reset(seed=seed)
        self.explore.reset(info)
        return obs

    def _learning(self) -> bool:
        """Updates run once learning_starts steps are done and the buffer holds as many."""
        ls = self.cfg.learning_starts
        return self.step >= ls and len(self.replay) >= min(ls, self.replay.capacity)

    def _updates_due(self) -> int:
        """Updates owed by now: utd_ratio per env step since learning started (at least one
        at the first learning step); the schedule is saved, so a resumed run keeps it."""
        origin, base = self.schedule
        return base + int((self.step - origin) * self.cfg.utd_ratio) + 1

    def _collect(self, obs: np.ndarray) -> np.ndarray:
        """One env step: random before learning_starts, then the actor explored around."""
        if self.step < self.cfg.learning_starts:
            action = self.rng.uniform(-1.0, 1.0, self.act_dim)
        else:
            action = self.explore(lambda: self.act(obs))
        action = action.astype(np.float32)
        next_obs, reward, terminated, truncated, info = self.env.step(self.scaler.to_env(action))
        self.explore.observe(info)
        self.writer.add(obs, action, float(reward), next_obs, bool(terminated), bool(truncated))
        self.step += 1
        if terminated or truncated:
            self.episodes += 1
            return self._reset()
        return next_obs

    @torch.inference_mode()
    def act(self, obs: np.ndarray) -> np.ndarray:
        """The actor's deterministic action in [-1, 1]."""
        x = torch.as_tensor(obs, dtype=torch.float32, device=self.device).reshape(1, -1)
        return self.nets.actor(x)[0].cpu().numpy()

    def _update(self) -> None:
        t0 = time.perf_counter()
        arrays = self.replay.sample(self.td3.batch_size, self.rng)
        self.updates += 1
        out = td3_update(self.nets, self.opts, to_batch(arrays, self.device, self.dtype),
                         self.updates, self.td3)
        self.losses.update(out)  # keeps the actor's values between delayed updates
        if self.tuner is not None:
            self.tuner.record(time.perf_counter() - t0)

    def _clock(self) -> float:
        """Wall seconds of training so far, across resumes."""
        running = 0.0 if self._since is None else time.perf_counter() - self._since
        return self.elapsed + running

    def _evaluate(self, bar: Any) -> None:
        metrics = self.evaluator(self.act)
        wall = self._clock()
        learner = {k: float(v) for k, v in self.losses.items() if k in runlog.LEARNER_COLUMNS}
        self.metrics.append({"step": self.step, "wall_time": wall, **metrics, **learner})
        bar.set_postfix_str(describe(metrics), refresh=False)
        if self.best is None or rank(metrics) > rank(self.best):
            self.best = {"step": self.step, **metrics}
            self._save(self.run_dir / BEST)
        self._save_latest(with_replay=self._replay_due())
        if self.cfg.keep_checkpoints:
            kept = self.run_dir / runlog.CHECKPOINTS_DIR
            kept.mkdir(exist_ok=True)
            self._save(kept / f"step-{self.step}.pt")
        runlog.plot_curves(self.metrics.rows, self.run_dir / runlog.CURVES_FILE, self._title())

    # ----- checkpoints ----------------------------------------------------------------
    def _replay_due(self) -> bool:
        """Whether this evaluation's latest.pt saves the replay buffer too (replay_every)."""
        every = self.cfg.replay_every
        return self.cfg.save_replay and every > 0 and self.step - (self.replay_step or 0) >= every

    def _save_latest(self, with_replay: bool) -> Path:
        """latest.pt, naming the replay file last saved beside it (this buffer, saved first,
        when with_replay), so a resume goes on with that buffer; then the replay files it
        no longer names go."""
        saved = with_replay and self.replay_step != self.step  # else saved at this step
        if saved:
            state = self.replay.state_dict() | {"step": np.array(self.step, np.int64)}
            name = checkpoint.replay_name(self.step)
            self.log(f"saving the replay buffer ({len(self.replay)} transitions) as {name}")
            checkpoint.save_replay(self.run_dir / name, state)
            self.replay_step, self.replay_file = self.step, name
        latest = self._save(self.run_dir / LATEST, self.replay_step, self.replay_file)
        if saved:  # only now is the file the last latest.pt named no longer needed
            checkpoint.remove_replays_except(self.run_dir, checkpoint.replay_name(self.step))
        return latest

    def _save(self, path: Path, replay_step: int | None = None,
              replay_file: str | None = None) -> Path:
        """Write a checkpoint that --resume continues from, with the run's clock as of now,
        naming the replay file ``replay_file`` saved beside it at ``replay_step`` (None: no
        buffer)."""
        return checkpoint.save(path, {
            "mjcov_version": mjcov.__version__, "env_id": self.cfg.env_id,
            "env_kwargs": self.env_kwargs, "obs_dim": self.obs_dim, "act_dim": self.act_dim,
            "obs_layout": self.layout,
            "td3_config": dataclasses.asdict(self.td3),
            "train_config": dataclasses.asdict(self.cfg) | {"out": str(self.run_dir)},
            **checkpoint.learner_state(self.nets, self.opts),
            "counters": {"step": self.step, "updates": self.updates, "episodes": self.episodes,
                         "elapsed": self._clock(), "schedule": list(self.schedule)},
            "rng": rng_states(self.rng, self.seed_rng, self.device),
            "best": self.best, "replay_file": replay_file, "replay_step": replay_step,
            "history": self.history})

    def _restore(self, path: str) -> int:
        """Continue from a checkpoint: networks, optimisers, counters, RNGs, maybe replay."""
        ckpt = load_to_continue(path, self.cfg, self.env_kwargs, self.obs_dim, self.act_dim,
                                self.td3)
        checkpoint.load_learner(ckpt, path, self.nets, self.opts)  # at this run's rates
        seed = ckpt.get("train_config", {}).get("seed", self.cfg.seed)
        if seed != self.cfg.seed:  # the restored RNG states are seed's, whatever cfg says
            self.log(f"seed={self.cfg.seed} does nothing on resume: the run continues with "
                     f"the RNG states of its seed, {seed}")
            self.cfg = dataclasses.replace(self.cfg, seed=seed)
        c = ckpt["counters"]
        self.step, self.updates, self.episodes = c["step"], c["updates"], c["episodes"]
        self.elapsed, self.best = c["elapsed"], ckpt.get("best")
        self._note_changes(ckpt)
        set_rng_states(ckpt["rng"], self.rng, self.seed_rng, self.device)
        replay, saved_at = checkpoint.restore_replay(ckpt, path, self.replay, self.step)
        self.log(f"resumed from {path} at step {self.step}; replay buffer {replay}")
        if Path(path).parent.resolve() == self.run_dir.resolve() and saved_at is not None:
            self.replay_step, self.replay_file = saved_at, ckpt["replay_file"]  # beside ours
        ls = self.cfg.learning_starts
        missing = max(min(ls, self.replay.capacity) - len(self.replay), 0)
        self.schedule, restarted = resumed_schedule(ckpt, self.history[-1]["changed"], ls,
                                                    missing)
        if restarted:
            self.log(f"the update schedule restarts at step {self.schedule[0]}: "
                     f"{self.cfg.utd_ratio} updates per env step from there on")
        return self.step

    def _note_changes(self, ckpt: dict[str, Any]) -> None:
        """Say what this resume changed, and add it to the run's history. A new task or
        new evaluation settings get a fresh best.pt, since best.pt ranks evaluations of
        one kind only (a new TRAINING_ONLY_ARGS setting is not a new evaluation)."""
        task = setting_changes(ckpt["env_kwargs"], self.env_kwargs)
        learner = learner_changes(ckpt["td3_config"], self.td3)
        options = option_changes(ckpt.get("train_config", {}), self.cfg)
        for what, changes in (("task", task), ("learner's settings", learner),
                              ("training options", options)):
            if changes:
                self.log(f"the {what} changed on resume: {describe_changes(changes)}")
        if set(task) - set(TRAINING_ONLY_ARGS) or set(options) & set(EVAL_OPTIONS):
            self.best = None
        self.history = extend_history(ckpt.get("history"),
                                      self._segment(task | learner | options))


def train(cfg: TrainConfig, td3: TD3Config, env_cfg: EnvConfig,
          env_fn: Callable[[], gym.Env] | None = None,
          log: Callable[[str], Any] = print) -> TrainResult:
    """Build a Trainer and run it (see Trainer)."""
    return Trainer(cfg, td3, env_cfg, env_fn, log).run()
