"""Overlay the evaluation curves of several mjcov-train runs (e.g. TD3 against DDPG).

    python scripts/plot_runs.py runs/td3-s0 runs/ddpg-s0 --out docs/img/td3_vs_ddpg.png

Each run folder's metrics.csv gives one line per panel: evaluation coverage, path
length, return and collisions against env steps. The label is the folder's name.
``--by-algo`` gives the runs of one algorithm (from each run's config.json) one colour,
for several training seeds per algorithm:

    python scripts/plot_runs.py runs/td3-stall100-s* runs/ddpg-stall100-s* --by-algo

``--by-name`` gives one colour to the runs whose folder names differ only in a trailing
seed (``td3-map8-s0``, ``td3-map8-s1``), for several variants of one algorithm.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from mjcov.runlog import CONFIG_FILE, METRICS_FILE, read_metrics, variant_of

PANELS = (("coverage", "coverage (%)", 100.0), ("path_length", "path (m)", 1.0),
          ("return", "return", 1.0), ("collisions", "collisions", 1.0))
"""(column, axis label, scale) of each panel."""
STYLES = ("-", "--", ":", "-.")
"""Line styles of the runs that share a colour."""


def algo_of(run: Path) -> str:
    """The run's algorithm from its config.json ("?" where that is missing)."""
    try:
        return json.loads((run / CONFIG_FILE).read_text())["td3"]["algo"]
    except (OSError, ValueError, KeyError, TypeError):
        return "?"


def line_styles(runs: list[Path], by_algo: bool, by_name: bool = False) -> list[dict]:
    """matplotlib keyword arguments (colour, style, label) for each run."""
    if not (by_algo or by_name):
        return [{"color": f"C{i % 10}", "label": r.name} for i, r in enumerate(runs)]
    groups = [algo_of(r) if by_algo else variant_of(r) for r in runs]
    colours = {g: f"C{i % 10}" for i, g in enumerate(dict.fromkeys(groups))}
    out = []
    for i, (run, g) in enumerate(zip(runs, groups)):
        k = groups[:i].count(g)
        out.append({"color": colours[g], "linestyle": STYLES[k % len(STYLES)],
                    "label": f"{g}: {run.name}" if by_algo else run.name})
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", type=Path, help="run folders written by mjcov-train")
    p.add_argument("--out", type=Path, default=Path("runs.png"), metavar="FILE",
                   help="the PNG to write (default: runs.png)")
    p.add_argument("--by-algo", action="store_true",
                   help="one colour per algorithm (TD3, DDPG), a line style per run")
    p.add_argument("--by-name", action="store_true",
                   help="one colour per run name without its trailing -s<seed>, a line "
                        "style per seed")
    a = p.parse_args(argv)
    missing = [str(r) for r in a.runs if not (r / METRICS_FILE).is_file()]
    if missing:
        print(f"plot_runs: error: no {METRICS_FILE} in {', '.join(missing)}", file=sys.stderr)
        return 2
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(PANELS), figsize=(4.2 * len(PANELS), 3.6))
    for run, style in zip(a.runs, line_styles(a.runs, a.by_algo, a.by_name)):
        rows = read_metrics(run / METRICS_FILE)
        steps = [r["step"] for r in rows]
        for ax, (key, label, scale) in zip(axes, PANELS):
            ax.plot(steps, [scale * r[key] for r in rows], marker=".", **style)
            ax.set(xlabel="env steps", ylabel=label)
            ax.xaxis.set_major_formatter(lambda x, _: f"{x / 1000:g}k")
            ax.grid(alpha=0.3)
    axes[0].legend()
    fig.tight_layout()
    a.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(a.out, dpi=110)
    print(f"plot_runs: {len(a.runs)} runs -> {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
