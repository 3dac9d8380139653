"""A training run's folder: config.json, metrics.csv and curves.png (the paper's Fig. 3)."""

from __future__ import annotations

import csv
import datetime
import json
import math
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from mjcov.atomic import atomic_write_text, refuse_file

CONFIG_FILE = "config.json"
"""The run's configurations, as JSON."""
METRICS_FILE = "metrics.csv"
"""One row per evaluation."""
CURVES_FILE = "curves.png"
"""Coverage rate and path length against training steps."""
RUNS_DIR = "runs"
"""Where runs go when no output folder is given."""
LATEST = "latest.pt"
"""The newest checkpoint of a run (written at each evaluation and at exit)."""
BEST = "best.pt"
"""The checkpoint with the best evaluation: highest mean coverage, then shortest path."""
CHECKPOINTS_DIR = "checkpoints"
"""The run's sub-folder of kept checkpoints (``--keep-checkpoints``): step-<N>.pt."""
LEARNER_COLUMNS = ("q", "critic_loss", "preact_abs")
"""The learner's state at the last update: mean Q, critic loss, mean |pre-tanh action|
(a saturating actor shows as preact_abs growing past about 3)."""
COLUMNS = ("step", "wall_time", "coverage", "path_length", "return", "overlap", "collisions",
           *LEARNER_COLUMNS)
"""metrics.csv columns: training step, seconds of training, per-eval means, learner state."""


def default_run_dir(algo: str, root: str | Path = RUNS_DIR) -> Path:
    """runs/<algo>-<timestamp>, with a numeric suffix if that folder already exists."""
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    path = Path(root) / f"{algo}-{stamp}"
    n = 1
    while path.exists():
        n += 1
        path = Path(root) / f"{algo}-{stamp}-{n}"
    return path


def run_dir_of(checkpoint: Path) -> Path:
    """The run folder a checkpoint file belongs to (its own, or above CHECKPOINTS_DIR)."""
    parent = checkpoint.parent
    return parent.parent if parent.name == CHECKPOINTS_DIR else parent


def resume_dir(checkpoint: str | Path) -> Path:
    """The folder a resume without --out continues in: the checkpoint's own, and only
    from that folder's latest.pt. Continuing best.pt, a kept checkpoints/step-<N>.pt or
    an exported policy in place would write over the run's newer latest.pt, replay and
    metrics, so those need --out."""
    path = Path(checkpoint)
    if path.name != LATEST:
        raise ValueError(f"--resume {path}: without --out a run continues only from its "
                         f"folder's {LATEST}; give --out DIR, a new folder for the "
                         f"continued run, so that the original is not written over")
    return path.parent


RUN_FILES = (LATEST, BEST, CHECKPOINTS_DIR)
"""What a run leaves from its first evaluation on (check_run_dir will not write over it).
A run stopped before then has only config.json and a metrics.csv without rows: the same
command may start it afresh."""


def check_run_dir(run_dir: Path, resume: str | None) -> None:
    """Refuse a run folder that would lose files: a file in its place, or a folder that
    holds a run, unless this run continues that folder's own latest.pt."""
    refuse_file(run_dir)
    continues = resume is not None and Path(resume).resolve() == (run_dir / LATEST).resolve()
    held = [name for name in RUN_FILES if (run_dir / name).exists()]
    if held and not continues:
        how = (f"continue it with --resume {run_dir / LATEST}, or give another --out"
               if (run_dir / LATEST).exists() else "give another --out")
        raise ValueError(f"--out {run_dir} already holds a run ({', '.join(held)}) that this "
                         f"run would write over; {how} (or remove the folder)")


def variant_of(run_dir: Path) -> str:
    """The run folder's name without a trailing seed ("td3-map8-s1" -> "td3-map8"): runs
    whose names differ only there are seeds of one variant."""
    return re.sub(r"-s\d+$", "", run_dir.name)


def write_config(run_dir: Path, configs: Mapping[str, Any]) -> Path:
    """config.json: one JSON object per configuration (plain data)."""
    return atomic_write_text(run_dir / CONFIG_FILE,
                             json.dumps(configs, indent=2, sort_keys=True, default=str) + "\n")


class MetricsLog:
    """metrics.csv of a run; on resume, rows after the resumed step are dropped."""

    def __init__(self, run_dir: Path, resume_step: int | None = None) -> None:
        self.path = run_dir / METRICS_FILE
        self.rows: list[dict[str, float]] = []
        if resume_step is not None and self.path.exists():
            self.rows = [r for r in read_metrics(self.path) if r["step"] <= resume_step]
        self._rewrite()

    def _rewrite(self) -> None:
        with self.path.open("w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=COLUMNS, restval="nan")
            writer.writeheader()
            writer.writerows(self.rows)

    def append(self, row: Mapping[str, float]) -> None:
        """Add one evaluation's row (missing columns are written as nan)."""
        full = {c: float(row.get(c, math.nan)) for c in COLUMNS}
        full["step"] = int(full["step"])
        self.rows.append(full)
        with self.path.open("a", newline="") as f:
            csv.DictWriter(f, fieldnames=COLUMNS).writerow(full)


def read_metrics(path: str | Path) -> list[dict[str, float]]:
    """The rows of a metrics.csv, as floats (step as int)."""
    with Path(path).open(newline="") as f:
        rows = [{c: _number(r.get(c)) for c in COLUMNS} for r in csv.DictReader(f)]
    for r in rows:
        r["step"] = int(r["step"])
    return rows


def _number(text: str | None) -> float:
    """A CSV cell as a float; empty or absent (a column added later) is nan."""
    return float(text) if text not in (None, "") else math.nan


def plot_curves(rows: list[Mapping[str, float]], path: str | Path, title: str = "") -> Path:
    """Coverage rate (%) and path length (m) against training steps; return if no coverage."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = [r["step"] for r in rows]
    has_coverage = any(math.isfinite(r["coverage"]) for r in rows)
    panels = [("coverage", "coverage rate (%)", 100.0), ("path_length", "path length (m)", 1.0)]
    if not has_coverage:
        panels = [("return", "episode return", 1.0)]
    fig, axes = plt.subplots(1, len(panels), figsize=(5.5 * len(panels), 3.8), squeeze=False)
    for ax, (key, label, scale) in zip(axes[0], panels):
        ax.plot(steps, [r[key] * scale for r in rows], marker="o", markersize=3)
        ax.set_xlabel("training steps")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)
