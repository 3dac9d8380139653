"""Episode records -> the paper's Table 1 (and more) as markdown, and figures.

Means with a 95% interval (Student's t over the episodes). Known-map planners are
labelled as such in every table: they see the true map, the others do not.
"""

from __future__ import annotations

import math
import statistics
import textwrap
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any, Literal

import numpy as np

from mjcov.records import network_path, spec_of
from mjcov.runlog import run_dir_of, variant_of

RESULTS_MD = "results.md"
COVERAGE_PLOT = "coverage_vs_length.png"
STEPS_PLOT = "coverage_vs_steps.png"
PATHS_PLOT = "paths.png"
T975 = [12.71, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179,
        2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
        2.060, 2.056, 2.052, 2.048, 2.045, 2.042]
"""Student's t 0.975 quantiles for 1..30 degrees of freedom (1.96 beyond)."""
COLUMNS = [("path_length_m", "Total length (m)", 1), ("planning_time_s", "Running time (s)", 3),
           ("coverage", "Coverage rate (%)", 1), ("overlap", "Overlap", 2),
           ("t90_steps", "T90 (steps)", 0), ("t99_steps", "T99 (steps)", 0),
           ("collisions", "Collisions", 2), ("length_ratio", "Length / bound", 2),
           ("stopped_steps", "Stopped (steps)", 0)]
"""(record key, column title, decimals) of the results table."""
PATHS_PER_ROW = 5
"""Panels per row of the shared-map path figure."""
TITLE_WIDTH = 40
"""Characters per line of a path panel's title, so that two titles do not overlap."""


def mean_ci(values: list[float]) -> tuple[float, float]:
    """Mean and half-width of its 95% interval (0 for a single value)."""
    n = len(values)
    if n == 0:
        return math.nan, math.nan
    m = statistics.fmean(values)
    if n == 1:
        return m, 0.0
    t = T975[n - 2] if n - 1 <= len(T975) else 1.96
    return m, t * statistics.stdev(values) / math.sqrt(n)


def row_name(rec: dict[str, Any], records: list[dict[str, Any]]) -> str:
    """The policy's name in tables and figures: its label ("td3"), or, where two
    checkpoints share a label, the label and the checkpoint in its run folder
    ("td3 (run-a/best.pt)", "td3 (run-a/checkpoints/step-1000.pt)")."""
    spec = spec_of(rec)
    shared = {spec_of(r) for r in records if r["policy"] == rec["policy"]}
    path = network_path(spec)
    if len(shared) < 2 or path is None:
        return rec["policy"]
    run = run_dir_of(path)
    return f"{rec['policy']} ({run.name}/{path.relative_to(run).as_posix()})"


def group(records: list[dict[str, Any]]) -> dict[tuple[int, str], list[dict[str, Any]]]:
    """Records by (grid_size, row name), in first-seen policy order."""
    out: dict[tuple[int, str], list[dict[str, Any]]] = defaultdict(list)
    names = {}
    for r in records:
        spec = spec_of(r)
        if spec not in names:
            names[spec] = row_name(r, records)
        out[(r["grid_size"], names[spec])].append(r)
    return dict(sorted(out.items(), key=lambda kv: kv[0][0]))


def _cell(rows: list[dict[str, Any]], key: str, decimals: int) -> str:
    recorded = [r for r in rows if key in r]  # records from before a field lack it
    if not recorded:
        return "not recorded"
    vals = [r[key] for r in recorded if r[key] is not None]
    if not vals:
        return "not reached"
    scale = 100.0 if key == "coverage" else 1.0
    m, h = mean_ci([v * scale for v in vals])
    missing, unrecorded = len(recorded) - len(vals), len(rows) - len(recorded)
    text = f"{m:.{decimals}f} ± {h:.{decimals}f}"
    notes = [f"{n} {what}" for n, what in ((missing, "not reached"), (unrecorded, "not recorded"))
             if n]
    return text + (f" ({', '.join(notes)})" if notes else "")


def machines(records: list[dict[str, Any]], key: str = "machine") -> str:
    """The machines the episodes ran on (key="libraries": the library versions they ran
    with), most episodes first ("unrecorded" before the field)."""
    counts = Counter(r.get(key, "unrecorded") for r in records)
    if len(counts) == 1:
        return next(iter(counts))
    return "; ".join(f"{name} ({n} episode{'s' * (n != 1)})" for name, n in counts.most_common())


def results_markdown(records: list[dict[str, Any]], cell_size: float) -> str:
    """One table per grid size: the paper's three columns, then ours."""
    lines = ["# Evaluation results", "",
             f"Measured on: {machines(records)}. With: {machines(records, 'libraries')}.", ""]
    for grid in sorted({r["grid_size"] for r in records}):
        rows = {p: rs for (g, p), rs in group(records).items() if g == grid}
        n = max(len(rs) for rs in rows.values())
        bound = statistics.fmean(r["lower_bound_m"] for rs in rows.values() for r in rs)
        lines += [f"## Grid {grid} x {grid} ({grid * cell_size:g} m), {n} maps", "",
                  f"Lower bound on the path: reachable free area / footprint width "
                  f"(0.30 m), mean {bound:.1f} m; cell size {cell_size} m. Mean ± 95% interval.",
                  "", "| Approach | Map | " + " | ".join(t for _, t, _ in COLUMNS) + " |",
                  "|---|---|" + "---|" * len(COLUMNS)]
        for policy, rs in rows.items():
            known = "known" if rs[0]["known_map"] else "sensed"
            cells = [_cell(rs, k, d) for k, _, d in COLUMNS]
            lines.append(f"| {policy} | {known} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


RUN_COLUMNS = [("coverage", "Coverage rate (%)", 1), ("path_length_m", "Total length (m)", 1),
               ("collisions", "Collisions", 1)]
"""(record key, column title, decimals) of the across-runs table."""


def _run_groups(records: list[dict[str, Any]]) -> dict[str, dict[str, list[dict[str, Any]]]]:
    """Row name -> spec -> records: one row per label, variant (the run folder's name
    without its -s<seed>) and checkpoint file name, so that best.pt and latest.pt of the
    same runs are two rows, and two variants two rows, never more runs of one row."""
    rows: dict[tuple[str, str, str], dict[str, list[dict[str, Any]]]] = defaultdict(
        lambda: defaultdict(list))
    for r in records:
        spec = spec_of(r)
        path = network_path(spec)
        variant, file = (variant_of(run_dir_of(path)), path.name) if path else ("", "")
        rows[(r["policy"], variant, file)][spec].append(r)
    variants: dict[str, set[str]] = defaultdict(set)
    files: dict[str, set[str]] = defaultdict(set)
    for label, variant, file in rows:
        variants[label].add(variant)
        files[label].add(file)
    out = {}
    for (label, variant, file), runs in rows.items():
        name = label + (f" {variant}" if len(variants[label]) > 1 else "")
        out[name + (f" ({file})" if len(files[label]) > 1 else "")] = runs
    return out


def runs_markdown(records: list[dict[str, Any]]) -> str:
    """For each label with several runs (training seeds: checkpoints of one file name in
    run folders named alike but for their -s<seed>): each run's mean over the maps, and
    the mean over runs with a 95% interval over runs (not over maps). Empty when no label
    has two runs."""
    lines: list[str] = []
    for grid in sorted({r["grid_size"] for r in records}):
        groups = _run_groups([r for r in records if r["grid_size"] == grid])
        multi = {name: runs for name, runs in groups.items() if len(runs) > 1}
        if not multi:
            continue
        lines += [f"## Across training runs, grid {grid}", "",
                  "| Approach | Runs (maps each) | " +
                  " | ".join(f"{t}: per run / mean ± 95% over runs" for _, t, _ in RUN_COLUMNS)
                  + " |", "|---|---|" + "---|" * len(RUN_COLUMNS)]
        for name, runs in multi.items():
            cells = []
            for key, _, d in RUN_COLUMNS:
                scale = 100.0 if key == "coverage" else 1.0
                per = [statistics.fmean(r[key] * scale for r in rs) for rs in runs.values()]
                m, h = mean_ci(per)
                cells.append(", ".join(f"{v:.{d}f}" for v in per) + f" / {m:.{d}f} ± {h:.{d}f}")
            maps = "/".join(str(len(rs)) for rs in runs.values())
            lines.append(f"| {name} | {len(runs)} ({maps}) | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


LINE_STYLES = ("-", "--", ":", "-.")
"""The coverage plot's line styles, one per ten policies (matplotlib has ten colours)."""
LEGEND_INSIDE = 10
"""Most policies per panel whose legend goes inside the coverage plot's panel."""
LEGEND_ROW_INCHES = 0.17
"""Height of one x-small legend row: a longer legend, beside the panel, sets the height."""
CURVE_AXES = {"length": (2, "path length (m)"), "steps": (0, "env steps")}
"""x axis of a coverage plot: (column of an episode's curve points, axis label)."""


def mean_coverage_at(records: list[dict[str, Any]], col: int, xs: np.ndarray) -> np.ndarray:
    """The episodes' mean coverage at ``xs`` of their curves' column ``col`` (see
    CURVE_AXES); an episode keeps its final coverage past its end. ``records``: at least
    one."""
    ys = [np.interp(xs, [p[col] for p in r["curve"]], [p[1] for p in r["curve"]])
          for r in records]
    return np.mean(ys, axis=0)


def mean_coverage_curve(records: list[dict[str, Any]], col: int,
                        points: int = 100) -> tuple[np.ndarray, np.ndarray]:
    """``mean_coverage_at`` ``points`` values from 0 to the largest in the episodes
    (at least one)."""
    xs = np.linspace(0, max(r["curve"][-1][col] for r in records) or 1.0, points)
    return xs, mean_coverage_at(records, col, xs)


STEPS_FRACTIONS = (1 / 6, 1 / 3, 1 / 2, 2 / 3, 5 / 6, 1)
"""Where the coverage-over-time table looks: fractions of the longest episode."""


def steps_markdown(records: list[dict[str, Any]]) -> str:
    """Mean coverage at fixed env steps, one table per grid size: how fast each policy
    covers, not only how much by the end."""
    lines = []
    for grid in sorted({r["grid_size"] for r in records}):
        longest = max(r["steps"] for r in records if r["grid_size"] == grid)
        steps = np.unique([round(f * longest) for f in STEPS_FRACTIONS])
        lines += [f"## Grid {grid}: mean coverage (%) at env steps", "",
                  "| Approach | " + " | ".join(str(s) for s in steps) + " |",
                  "|---|" + "---|" * len(steps)]
        for (g, name), rs in group(records).items():
            if g == grid:
                cov = 100 * mean_coverage_at(rs, CURVE_AXES["steps"][0], steps)
                lines.append(f"| {name} | " + " | ".join(f"{c:.1f}" for c in cov) + " |")
        lines.append("")
    return "\n".join(lines)


def plot_coverage(records: list[dict[str, Any]], path: Path,
                  x: Literal["length", "steps"] = "length") -> None:
    """Mean coverage against path length or env steps (``x``), one line per policy, one
    panel per grid size; an episode that ended early keeps its final coverage."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    col, xlabel = CURVE_AXES[x]
    grids = sorted({r["grid_size"] for r in records})
    most = max(Counter(g for g, _ in group(records)).values())
    outside = most > LEGEND_INSIDE  # a long legend goes beside the panel, the figure grows
    fig, axes = plt.subplots(1, len(grids), squeeze=False, figsize=(
        (6 + 4 * outside) * len(grids), max(4.5, LEGEND_ROW_INCHES * most * outside)))
    for ax, grid in zip(axes[0], grids):
        rows = [(policy, rs) for (g, policy), rs in group(records).items() if g == grid]
        for i, (policy, rs) in enumerate(rows):
            xs, ys = mean_coverage_curve(rs, col)  # past ten colours, the next line style
            ax.plot(xs, 100 * ys, label=policy, linestyle=LINE_STYLES[i // 10 % len(LINE_STYLES)])
        ax.set(title=f"grid {grid}", xlabel=xlabel, ylabel="coverage (%)", ylim=(0, 101))
        ax.grid(alpha=0.3)
        if outside:
            ax.legend(fontsize="x-small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
        else:
            ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_paths(records: list[dict[str, Any]], path: Path) -> None:
    """Each policy's path on the same (first) map, with the start and end circles."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from mjcov.env import CoverageEnv

    with_path = [r for r in records if "path" in r]
    if not with_path:
        return
    grid, seed = with_path[0]["grid_size"], with_path[0]["seed"]
    shown = [r for r in with_path if r["grid_size"] == grid and r["seed"] == seed]
    env = CoverageEnv(grid_size=grid)
    env.reset(seed=seed)
    side = env.config.world.arena_side
    cols = min(len(shown), PATHS_PER_ROW)
    rows = math.ceil(len(shown) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 4.5 * rows), squeeze=False)
    for ax in axes.flat[len(shown):]:
        ax.axis("off")
    for ax, r in zip(axes.flat, shown):
        ax.imshow(env.layout.occupancy.T, origin="lower", extent=(0, side, 0, side), cmap="Greys")
        xy = np.array(r["path"])
        ax.plot(xy[:, 0], xy[:, 1], lw=0.8, color="tab:blue")
        ax.plot(*xy[0], "o", color="black", ms=8)
        ax.plot(*xy[-1], "o", color="red", ms=8)
        title = textwrap.wrap(row_name(r, records), TITLE_WIDTH, break_on_hyphens=False)
        name = "\n".join(title)  # long specs wrap instead of running into the next panel
        ax.set_title(f"{name}\n{100 * r['coverage']:.0f}%, {r['path_length_m']:.0f} m",
                     fontsize=9)
        ax.set(xlim=(0, side), ylim=(0, side), xticks=[], yticks=[])
    fig.suptitle(f"grid {grid}, seed {seed}: start black, end red")
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.08 / rows))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_report(records: list[dict[str, Any]], out: Path, cell_size: float) -> list[Path]:
    """results.md and the three figures in ``out``."""
    md = out / RESULTS_MD
    across = runs_markdown(records)
    md.write_text(results_markdown(records, cell_size) + "\n" + steps_markdown(records)
                  + ("\n" + across if across else ""))
    plot_coverage(records, out / COVERAGE_PLOT, "length")
    plot_coverage(records, out / STEPS_PLOT, "steps")
    plot_paths(records, out / PATHS_PLOT)
    return [md, out / COVERAGE_PLOT, out / STEPS_PLOT, out / PATHS_PLOT]
