#!/usr/bin/env python
"""Training throughput of mjcov-train against Stable-Baselines3 TD3, on the same env.

Counts env steps per second after learning starts, each with one update (batch and widths
matched, evaluation excluded), in wall time and per CPU-second of the process (with one
thread the latter hardly depends on other processes: use --threads 1 on a busy machine).
Every measurement runs in a fresh subprocess, and the variants alternate within each
repetition, so drift on a shared machine hits all alike.
Prints a table and one JSON line; medians over --reps repetitions.

    python scripts/bench_train.py                        # MjCoverage-v0 defaults
    python scripts/bench_train.py --env-id Pendulum-v1 --steps 2000
    python scripts/bench_train.py --updates-only         # updates/s: threads x dtype
    python scripts/bench_train.py --updates-only --obs-dims 2070 662 --threads 1
    python scripts/bench_train.py --updates-only --obs-dims 387 --threads 1 --layer-norm off on
    python scripts/bench_train.py --updates-only --threads 1 --map-size 6 \
        --map-scales 1 2 4 8 16 --map-conv 0 32     # the map crops' CNN against none

Needs the ``bench`` extra (stable-baselines3) for the sb3 variant.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

from mjcov.cli._args import int_in
from mjcov.machine import describe_machine

VARIANTS = ("mjcov", "mjcov-fp32", "sb3")
"""mjcov: the defaults (obs_matmul auto); mjcov-fp32: all float32; sb3: SB3's TD3."""


def run_mjcov(args: argparse.Namespace, obs_matmul: str) -> dict[str, float]:
    import mjcov  # noqa: F401  (registers the env)
    from mjcov.agent import TD3Config
    from mjcov.config import EnvConfig
    from mjcov.train import TrainConfig, train

    with tempfile.TemporaryDirectory() as out:
        cfg = TrainConfig(total_steps=args.learning_starts + args.steps, seed=args.seed, out=out,
                          env_id=args.env_id, learning_starts=args.learning_starts,
                          eval_every=10**12, eval_episodes=1, eval_max_steps=1,
                          buffer_size=args.learning_starts + args.steps, save_replay=False,
                          device=args.device, num_threads=args.threads, progress=False)
        td3 = TD3Config(hidden_sizes=(args.width, args.width), batch_size=args.batch_size,
                        obs_matmul=obs_matmul)
        result = train(cfg, td3, EnvConfig(), log=lambda s: None)
    import torch

    threads = f"auto:{torch.get_num_threads()}" if not args.threads else args.threads
    return {"steps_per_s": result.learn_steps / result.learn_seconds,
            "steps_per_cpu_s": result.learn_steps / result.learn_cpu_seconds, "threads": threads}


def run_sb3(args: argparse.Namespace) -> dict[str, float]:
    import gymnasium as gym
    import numpy as np
    import torch
    from stable_baselines3 import TD3
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.noise import NormalActionNoise

    import mjcov  # noqa: F401

    if args.threads:
        torch.set_num_threads(args.threads)

    class Clock(BaseCallback):
        start = cpu_start = 0.0

        def _on_step(self) -> bool:
            if self.num_timesteps == args.learning_starts:
                self.start, self.cpu_start = time.perf_counter(), time.process_time()
            return True

    env = gym.make(args.env_id)
    act_dim = env.action_space.shape[0]
    model = TD3("MlpPolicy", env, learning_rate=3e-4, buffer_size=args.learning_starts + args.steps,
                learning_starts=args.learning_starts, batch_size=args.batch_size, train_freq=1,
                gradient_steps=1,
                action_noise=NormalActionNoise(np.zeros(act_dim), 0.1 * np.ones(act_dim)),
                policy_kwargs={"net_arch": [args.width, args.width]}, seed=args.seed,
                device="cpu" if args.device == "auto" and not torch.cuda.is_available() else
                ("cuda" if args.device == "auto" else args.device))
    clock = Clock()
    model.learn(args.learning_starts + args.steps, callback=clock)
    return {"steps_per_s": args.steps / (time.perf_counter() - clock.start),
            "steps_per_cpu_s": args.steps / (time.process_time() - clock.cpu_start),
            "threads": torch.get_num_threads()}


def _update_env(args: argparse.Namespace) -> tuple[list[int], int, dict | None]:
    """The observation sizes to time, the action size and the env's layout (for a map CNN)."""
    import gymnasium as gym

    import mjcov  # noqa: F401  (registers the env)

    maps = {k: v for k, v in (("map_size", args.map_size), ("map_scales", args.map_scales))
            if v is not None}
    env = gym.make(args.env_id, **maps)
    layout = getattr(env.unwrapped, "obs_layout", None)
    if any(args.map_conv) and (args.obs_dims or not layout or "maps" not in layout):
        sys.exit("bench_train.py: --map-conv needs the env's own observation (no --obs-dims) "
                 "with map crops")
    return args.obs_dims or [env.observation_space.shape[0]], env.action_space.shape[0], layout


def _updates_per_s(cfg, obs_dim: int, act_dim: int, layout: dict | None, g) -> float:
    """TD3 updates per second of fresh networks of ``cfg`` on one random batch (5 warm-up
    updates, 40 timed)."""
    import torch

    from mjcov.agent import Batch, make_networks, make_optimisers, td3_update

    nets = make_networks(obs_dim, act_dim, cfg, layout=layout)
    opts = make_optimisers(nets, cfg)
    b = cfg.batch_size
    obs = torch.rand(b, obs_dim, generator=g).to(nets.critic.obs_layer.dtype)  # as Trainer
    batch = Batch(obs, torch.rand(b, act_dim, generator=g) * 2 - 1,
                  torch.randn(b, generator=g), obs.roll(1, 0), torch.zeros(b))
    for step in range(1, 6):
        td3_update(nets, opts, batch, step, cfg)
    t0 = time.perf_counter()
    for step in range(1, 41):
        td3_update(nets, opts, batch, step, cfg)
    return 40 / (time.perf_counter() - t0)


def run_updates(args: argparse.Namespace) -> None:
    """Raw TD3 updates per second for each obs size x thread count x obs-matmul dtype x
    critic layer norm x map CNN (one process; the combinations alternate within each
    repetition)."""
    import torch

    from mjcov.agent import TD3Config
    from mjcov.machine import usable_cpus

    dims, act_dim, layout = _update_env(args)
    threads_list = [args.threads] if args.threads else [1, usable_cpus()]
    g = torch.Generator().manual_seed(0)
    rows = {}
    for rep in range(args.reps):
        for obs_dim, threads, dtype, norm, conv in itertools.product(
                dims, threads_list, ("float32", "bfloat16"), args.layer_norm, args.map_conv):
            torch.set_num_threads(threads)
            cfg = TD3Config(hidden_sizes=(args.width, args.width), batch_size=args.batch_size,
                            obs_matmul=dtype, critic_layer_norm=norm == "on",
                            map_conv_channels=conv)
            key = (f"obs {obs_dim}, {threads} thread(s), {dtype}"
                   + (", critic LN" * (norm == "on")) + (f", map CNN {conv}" if conv else ""))
            rows.setdefault(key, []).append(_updates_per_s(cfg, obs_dim, act_dim, layout, g))
    print(f"TD3 updates/s, batch {args.batch_size}, {args.width}x{args.width}, "
          f"median of {args.reps}")
    for key, values in rows.items():
        print(f"  {key:63s} {statistics.median(values):7.1f}")
    print(json.dumps({"machine": describe_machine()}
                     | {k: statistics.median(v) for k, v in rows.items()}))


def worker(args: argparse.Namespace) -> None:
    if args.worker == "sb3":
        out = run_sb3(args)
    else:
        out = run_mjcov(args, "float32" if args.worker == "mjcov-fp32" else "auto")
    print(json.dumps(out))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    p.add_argument("--env-id", default="MjCoverage-v0",
                   help="Gymnasium id of the env both trainers step")
    p.add_argument("--learning-starts", type=int_in(0, 10**7), default=500,
                   help="random steps, not timed")
    p.add_argument("--steps", type=int_in(1, 10**7), default=600,
                   help="timed steps, one update each")
    p.add_argument("--reps", type=int_in(1, 1000), default=3,
                   help="repetitions of each variant (medians are reported)")
    p.add_argument("--width", type=int_in(1, 65536), default=256,
                   help="width of both hidden layers of the actor and critics")
    p.add_argument("--batch-size", type=int_in(1, 65536), default=256,
                   help="minibatch size of each update")
    p.add_argument("--threads", type=int_in(0, 1024), default=0,
                   help="torch threads for both; 0: each's default (mjcov: auto-tuned)")
    p.add_argument("--device", default="cpu", choices=("auto", "cpu", "cuda"),
                   help="where the networks train (auto: cuda when available)")
    p.add_argument("--seed", type=int_in(0, 2**31 - 1), default=0,
                   help="seed of the env and the networks")
    p.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=VARIANTS,
                   help="trainers to time side by side (default: all)")
    p.add_argument("--updates-only", action="store_true",
                   help="measure raw updates/s per thread count and dtype instead")
    p.add_argument("--obs-dims", type=int, nargs="+", default=None,
                   help="with --updates-only: observation sizes to time side by side "
                        "(default: the env's)")
    p.add_argument("--layer-norm", nargs="+", choices=("off", "on"), default=["off"],
                   help="with --updates-only: critic layer norm settings to time side by side "
                        "(--critic-layer-norm of mjcov-train)")
    p.add_argument("--map-conv", type=int, nargs="+", default=[0],
                   help="with --updates-only: map CNN channels to time side by side "
                        "(--map-conv-channels of mjcov-train; 0: none)")
    p.add_argument("--map-size", type=int, default=None,
                   help="with --updates-only: the env's map crop size (default: the env's)")
    p.add_argument("--map-scales", type=int, nargs="+", default=None,
                   help="with --updates-only: the env's map scales (default: the env's)")
    p.add_argument("--worker", choices=VARIANTS, help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.updates_only:
        return run_updates(args)
    if args.worker:
        return worker(args)
    load_before = os.getloadavg()[0]
    print(f"load average before: {load_before:.2f}", file=sys.stderr)
    summary = measure(args)
    report(args, summary, {"load_before": load_before, "load_after": os.getloadavg()[0]})


def measure(args: argparse.Namespace) -> dict[str, dict]:
    """Alternate the variants, each run in a fresh subprocess; medians per variant."""
    passthrough = [a for a in sys.argv[1:] if a not in ("--variants", *VARIANTS)]
    results: dict[str, list[dict[str, float]]] = {v: [] for v in args.variants}
    for rep in range(args.reps):
        for v in args.variants:
            cmd = [sys.executable, __file__, *passthrough, "--worker", v]
            out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
            results[v].append(json.loads(out.strip().splitlines()[-1]))
            rate = results[v][-1]["steps_per_s"]
            print(f"rep {rep + 1}/{args.reps} {v:11s} {rate:8.1f} steps/s", file=sys.stderr)
    return {v: {"median_steps_per_s": statistics.median(r["steps_per_s"] for r in rs),
                "median_steps_per_cpu_s": statistics.median(r["steps_per_cpu_s"] for r in rs),
                "all": [round(r["steps_per_s"], 2) for r in rs], "threads": rs[0]["threads"]}
            for v, rs in results.items()}


def report(args: argparse.Namespace, summary: dict[str, dict], extra: dict) -> None:
    """A table, then everything as one JSON line."""
    base = summary.get("sb3", {}).get("median_steps_per_s")
    print(f"\n{args.env_id}: {args.steps} steps with updates after {args.learning_starts} random, "
          f"batch {args.batch_size}, {args.width}x{args.width}, {args.reps} reps (median)")
    cpu_base = summary.get("sb3", {}).get("median_steps_per_cpu_s")
    print(f"{'variant':12s} {'steps/s':>9s} {'vs sb3':>7s} {'steps/cpu-s':>12s} {'vs sb3':>7s} "
          f"{'threads':>7s}")
    for v, s in summary.items():
        ratio = f"{s['median_steps_per_s'] / base:.2f}x" if base else "-"
        cpu_ratio = f"{s['median_steps_per_cpu_s'] / cpu_base:.2f}x" if cpu_base else "-"
        print(f"{v:12s} {s['median_steps_per_s']:9.1f} {ratio:>7s} "
              f"{s['median_steps_per_cpu_s']:12.1f} {cpu_ratio:>7s} {s['threads']!s:>7s}")
    print(json.dumps({"machine": describe_machine(), "env_id": args.env_id, "steps": args.steps,
                      "learning_starts": args.learning_starts, "batch_size": args.batch_size,
                      "width": args.width, "reps": args.reps, "device": args.device,
                      **extra, "results": summary}))

if __name__ == "__main__":
    main()
