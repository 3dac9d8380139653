"""mjcov-eval: run policies on held-out maps and write results.json, results.md and plots."""

from __future__ import annotations

import argparse
import sys

from mjcov.cli._args import EXIT_USAGE, add_config_args, build_config

PROG = "mjcov-eval"


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=PROG, description="Evaluate coverage policies on held-out maps (the paper's "
        "Table 1 and more). Repeat --policy and --grid-size to compare several.")
    from mjcov.evaluate import EvalConfig

    add_config_args(p, EvalConfig, "evaluation")
    for action in p._actions:  # --policy and --grid-size accumulate, one value per flag
        if action.dest in ("policy", "grid_size"):
            action.nargs, action.default = None, None
            action.__class__ = argparse._AppendAction
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    from tqdm import tqdm

    from mjcov.atomic import make_folder
    from mjcov.evaluate import EvalConfig, run_all
    from mjcov.records import RESULTS_JSON
    from mjcov.report import write_report
    from mjcov.rollout import PolicyError

    args.policy = args.policy or list(EvalConfig.policy)
    args.grid_size = args.grid_size or list(EvalConfig.grid_size)
    try:
        cfg = build_config(EvalConfig, args)
        out = make_folder(cfg.out)
        with tqdm(total=len(cfg.episodes()), desc="episodes", unit="ep",
                  disable=not cfg.progress) as bar:
            records = run_all(cfg, bar, save=out / RESULTS_JSON)
    except (ValueError, PolicyError, OSError) as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    from mjcov.config import WorldConfig

    paths = write_report(records, out, WorldConfig().cell_size)
    print(f"{PROG}: {len(records)} episodes -> {out / RESULTS_JSON}, " + ", ".join(map(str, paths)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
