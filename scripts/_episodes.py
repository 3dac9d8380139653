"""What the per-episode scripts (border_at_end.py, compass_agreement.py) share: their
command line of policies, map seeds, grid size and workers."""

from __future__ import annotations

import argparse

from mjcov.config import check_range
from mjcov.evaluate import parse_seeds


def parser(doc: str, policies_help: str, seeds: str, workers: int) -> argparse.ArgumentParser:
    """The arguments, described by the first paragraph of the script's docstring."""
    ap = argparse.ArgumentParser(description=" ".join(doc.split("\n\n")[0].split()))
    ap.add_argument("policies", nargs="+", help=policies_help)
    ap.add_argument("--seeds", default=seeds, help="map seeds, as mjcov-eval takes them")
    ap.add_argument("--grid-size", type=int, default=40, help="grid cells per side (8-500)")
    ap.add_argument("--workers", type=int, default=workers, help="processes (1: in this one)")
    return ap


def settings(args: argparse.Namespace) -> tuple[list[str], list[int]]:
    """The policies (each once) and the seeds; ValueError names a bad value."""
    seeds = parse_seeds(args.seeds)
    check_range("grid_size", args.grid_size, 8, 500, integer=True)
    check_range("workers", args.workers, 1, 256, integer=True)
    return list(dict.fromkeys(args.policies)), seeds
