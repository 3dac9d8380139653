"""mjcov-train: train TD3 (or the DDPG ablation) on MjCoverage-v0. Argument parsing only."""

from __future__ import annotations

import argparse
import signal
import sys
from collections.abc import Sequence

from mjcov.cli._args import EXIT_INTERRUPTED, EXIT_USAGE, add_config_args, build_config, exit_status

PROG = "mjcov-train"
_UNSET = object()


def make_parser() -> argparse.ArgumentParser:
    """Options of TrainConfig, TD3Config and EnvConfig, with their docstrings as help."""
    from mjcov.agent import TD3Config
    from mjcov.config import EnvConfig
    from mjcov.runconfig import TrainConfig

    parser = argparse.ArgumentParser(
        prog=PROG, description="Train a TD3 (or DDPG) coverage policy. Writes config.json, "
        "metrics.csv, curves.png, latest.pt and best.pt into the run folder (--out). "
        "Ctrl-C or SIGTERM saves latest.pt and exits with 128 + the signal's number (130, 143); "
        "--resume continues from it.")
    add_config_args(parser, TrainConfig, "training")
    add_config_args(parser, TD3Config, "TD3")
    add_config_args(parser, EnvConfig, "environment")
    return parser


def parse(parser: argparse.ArgumentParser,
          argv: Sequence[str] | None) -> tuple[argparse.Namespace, set[str]]:
    """Parsed options and the names of those given explicitly (argparse leaves
    pre-set namespace attributes alone, so what is still _UNSET was not given)."""
    defaults = vars(parser.parse_args([]))
    args = parser.parse_args(argv, argparse.Namespace(**{n: _UNSET for n in defaults}))
    explicit = {n for n, v in vars(args).items() if v is not _UNSET}
    for name in defaults.keys() - explicit:
        setattr(args, name, defaults[name])
    return args, explicit


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of mjcov-train; returns the exit status."""
    parser = make_parser()
    args, explicit = parse(parser, argv)
    import gymnasium

    from mjcov.agent import TD3Config
    from mjcov.checkpoint import CheckpointError
    from mjcov.config import EnvConfig
    from mjcov.train import TrainConfig, Trainer
    from mjcov.resume import resume_configs

    try:  # bad settings and checkpoints surface here, before training starts
        cfg, td3, env_cfg = (build_config(c, args) for c in (TrainConfig, TD3Config, EnvConfig))
        if cfg.resume:
            cfg, td3, env_cfg = resume_configs(cfg, td3, env_cfg, explicit)
        trainer = Trainer(cfg, td3, env_cfg)
    except (CheckpointError, ValueError, gymnasium.error.Error) as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return EXIT_USAGE
    try:
        result = trainer.run()
    except KeyboardInterrupt:  # a second Ctrl-C while the first one's save was running
        print(f"{PROG}: interrupted again; stopped without saving", file=sys.stderr)
        return EXIT_INTERRUPTED
    if result.interrupted:  # 128 + the signal's number, as a shell reports it: not a success
        print(f"stopped by {result.interrupted} at step {result.step}: saved {result.latest}; "
              f"continue with: {PROG} --resume {result.latest}")
        return exit_status(signal.Signals[result.interrupted])
    print(f"done: {result.step} steps; run in {result.run_dir} (latest: {result.latest}, "
          f"best eval: {_describe(result.best_metrics)})")
    return 0


def _describe(best: dict[str, float] | None) -> str:
    from mjcov.trainutil import describe

    return f"step {best['step']}: {describe(best)}" if best else "none"


if __name__ == "__main__":
    raise SystemExit(main())
