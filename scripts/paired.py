"""Paired differences between policies evaluated on the same maps: by how much does one
policy cover more than another, map by map, and is the difference more than noise?
(docs/learning-log.md: the "paired" rows.)

    mjcov-eval --policy td3:runs/a/best.pt --policy td3:runs/b/best.pt --seeds 1000-1049 \\
        --out runs/ab
    python scripts/paired.py runs/ab/results.json --pair td3:runs/a/best.pt td3:runs/b/best.pt

Each --pair BASE OTHER takes the episodes of the two policy specs (as given to mjcov-eval)
on the maps (grid size and seed) that both ran, and gives OTHER - BASE per map: its mean
and the half-width of its 95% interval (Student's t, mjcov.report.mean_ci), for coverage
(points), stopped steps, path length and contact onsets. Prints one JSON line per pair,
then a table.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from mjcov.records import load_records
from mjcov.report import mean_ci

from _episodes import json_line  # beside this script

FIELDS = {"coverage": ("coverage", 100.0), "stopped": ("stopped_steps", 1.0),
          "path_m": ("path_length_m", 1.0), "collisions": ("collisions", 1.0)}
"""The compared quantities: record key and the scale they are reported in (coverage in
percentage points)."""


def by_map(records: list[dict[str, Any]], spec: str) -> dict[tuple[int, int], dict[str, Any]]:
    """The episodes of one policy spec, keyed by (grid size, seed)."""
    return {(r["grid_size"], r["seed"]): r for r in records if r.get("spec", r["policy"]) == spec}


def paired(records: list[dict[str, Any]], base: str, other: str) -> dict[str, Any]:
    """OTHER - BASE on the maps both ran: for each field the two means and the paired
    difference with its 95% half-width. ValueError when they share no map."""
    a, b = by_map(records, base), by_map(records, other)
    maps = sorted(a.keys() & b.keys())
    if not maps:
        known = sorted({r.get("spec", r["policy"]) for r in records})
        raise ValueError(f"{base} and {other} share no map (the specs here: {', '.join(known)})")
    row: dict[str, Any] = {"base": base, "other": other, "maps": len(maps)}
    for name, (key, scale) in FIELDS.items():
        x = [scale * a[m][key] for m in maps]
        y = [scale * b[m][key] for m in maps]
        diff, half = mean_ci([q - p for p, q in zip(x, y)])
        row |= {f"{name}_base": mean_ci(x)[0], f"{name}_other": mean_ci(y)[0],
                f"{name}_diff": diff, f"{name}_ci": half}
    return row


def table(rows: list[dict[str, Any]]) -> str:
    """The rows as a text table: coverage and stopped steps, base | other | difference."""
    lines = [f"{'other vs base':60s} {'maps':>4s} {'cov base':>8s} {'other':>6s} "
             f"{'diff ± 95%':>13s} {'stop base':>9s} {'other':>6s}"]
    for r in rows:
        name = f"{r['other']} vs {r['base']}"
        lines.append(f"{name[-60:]:60s} {r['maps']:4d} {r['coverage_base']:8.1f} "
                     f"{r['coverage_other']:6.1f} {r['coverage_diff']:+6.1f} ± "
                     f"{r['coverage_ci']:4.1f} {r['stopped_base']:9.0f} {r['stopped_other']:6.0f}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("results", type=Path, help="an mjcov-eval results.json")
    ap.add_argument("--pair", nargs=2, action="append", required=True,
                    metavar=("BASE", "OTHER"), help="two policy specs; repeat for more pairs")
    args = ap.parse_args(argv)
    try:
        if not args.results.is_file():
            raise ValueError(f"{args.results}: no such results file (mjcov-eval writes one)")
        records = load_records(args.results)
        rows = [paired(records, base, other) for base, other in args.pair]
    except (ValueError, OSError) as e:
        ap.exit(2, f"{ap.prog}: {e}\n")
    for r in rows:
        print(json_line(r))
    print(table(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
