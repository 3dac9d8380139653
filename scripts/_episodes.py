"""What the per-episode scripts (border_at_end.py, compass_agreement.py, escape.py,
leftovers.py, noisy_actions.py, where_it_stops.py) share: their command line of policies, map
seeds, grid size and workers, the episodes it asks for, the averages over them, and how they
print them."""

from __future__ import annotations

import argparse
import json
import math
import re
import statistics
from collections.abc import Callable, Iterable
from typing import Any

from mjcov.config import check_range
from mjcov.evaluate import make_policy, map_local, parse_seeds


def parser(doc: str, policies_help: str, seeds: str, workers: int) -> argparse.ArgumentParser:
    """The arguments, described by the first paragraph of the script's docstring."""
    ap = argparse.ArgumentParser(description=" ".join(doc.split("\n\n")[0].split()))
    ap.add_argument("policies", nargs="+", help=policies_help)
    ap.add_argument("--seeds", default=seeds, help="map seeds, as mjcov-eval takes them")
    ap.add_argument("--grid-size", type=int, default=40, help="grid cells per side (8-500)")
    ap.add_argument("--workers", type=int, default=workers, help="processes (1: in this one)")
    return ap


def run(ap: argparse.ArgumentParser, episode: Callable[[tuple], dict[str, Any]],
        per_policy: Callable[[str], tuple] = lambda spec: (),
        shared: Callable[[argparse.Namespace], tuple] = lambda args: (),
        ) -> tuple[list[str], list[dict]]:
    """The policies (each once) and ``episode((spec, grid, seed, *shared(args),
    *per_policy(spec)))`` for each policy and seed, in order: ``shared`` reads (and
    checks) the script's own arguments once. A bad value, spec or checkpoint (ValueError,
    OSError, from ``shared`` or ``per_policy`` before any episode too) exits with one line
    and status 2."""
    args = ap.parse_args()
    try:
        seeds = parse_seeds(args.seeds)
        check_range("grid_size", args.grid_size, 8, 500, integer=True)
        check_range("workers", args.workers, 1, 256, integer=True)
        common = shared(args)
        policies = list(dict.fromkeys(args.policies))
        extra = {p: per_policy(p) for p in policies}
        jobs = [(p, args.grid_size, s, *common, *extra[p]) for p in policies for s in seeds]
        return policies, list(map_local(episode, jobs, args.workers, ordered=True))
    except (ValueError, OSError) as e:  # PolicyError is a ValueError
        ap.exit(2, f"{ap.prog}: {e}\n")


def compass_kwargs(spec: str) -> dict[str, Any]:
    """The env arguments a policy's episode needs for the compass's open cells: a planner
    runs with them tracked; a learned policy must have been trained with them (ValueError
    otherwise)."""
    _, policy = make_policy(spec, 0)
    if not hasattr(policy, "env_kwargs"):
        return {"compass": True}
    if policy.env_kwargs.get("compass"):
        return {}
    raise ValueError(f"{spec}: trained without --compass (the compasses need its open cells)")


def mean(values: Iterable[float]) -> float:
    """The mean, NaN when there is nothing to average."""
    values = list(values)
    return statistics.fmean(values) if values else math.nan


def means(eps: list[dict[str, Any]], keys: Iterable[str]) -> dict[str, float]:
    """Each of ``keys`` averaged over the episode records ``eps`` (NaN over none)."""
    return {k: mean(e[k] for e in eps) for k in keys}


def median(values: Iterable[float]) -> float:
    """The median, NaN when there is nothing to take it of."""
    values = list(values)
    return statistics.median(values) if values else math.nan


Column = tuple[str, str, Callable[[dict[str, Any]], float]]
"""A table column: its title, its number format ("6.1f", "6d": 6 wide) and how a row
gives it."""


def json_line(row: dict[str, Any]) -> str:
    """The row as strict JSON: a NaN (nothing to average) is written as null."""
    return json.dumps({k: None if isinstance(v, float) and math.isnan(v) else v
                       for k, v in row.items()}, allow_nan=False)


def print_rows(rows: list[dict[str, Any]], columns: list[Column]) -> None:
    """One JSON line per row, then a table of them: the policy spec, then the columns."""
    for r in rows:
        print(json_line(r))
    widths = [int(re.match(r"\d+", fmt).group()) for _, fmt, _ in columns]
    print(f"{'policy':60s} " + " ".join(f"{t:>{w}s}" for (t, _, _), w in zip(columns, widths)))
    for r in rows:
        print(f"{r['spec']:60s} " + " ".join(format(get(r), fmt) for _, fmt, get in columns))
