"""Evaluation records on disk: results.json, its lock, and the keys that name an episode.

mjcov.evaluate reads and writes the file (scripts/paired.py reads it); mjcov.report names
the policies of the records from their specs. A policy spec is the ``--policy`` text
('td3:PATH', 'ddpg:PATH', or a planner's name).
"""

from __future__ import annotations

import contextlib
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from mjcov.atomic import atomic_write_text

RESULTS_JSON = "results.json"
"""File of the per-episode records in the output directory."""
LOCK_FILE = ".mjcov-eval.lock"
"""Lock file in the output directory, held while an evaluation writes there."""


def spec_of(rec: dict[str, Any]) -> str:
    """The policy spec a record was run with (records older than "spec": its label)."""
    return rec.get("spec", rec["policy"])


def network_path(spec: str) -> Path | None:
    """The checkpoint a policy spec names ('td3:PATH', 'ddpg:PATH'), else None."""
    label, _, path = spec.partition(":")
    return Path(path) if path and label in ("td3", "ddpg") else None


def episode_key(rec: dict[str, Any]) -> tuple[str, int, int]:
    """(policy spec, grid size, seed): what identifies an episode across runs."""
    return spec_of(rec), rec["grid_size"], rec["seed"]


def load_records(path: Path) -> list[dict[str, Any]]:
    """Records of an earlier (possibly interrupted) run; [] where there is none."""
    if not path.exists():
        return []
    try:
        records = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not a results file ({exc}); {NOT_RESULTS}") from None
    if not isinstance(records, list) or not all(
            isinstance(r, dict) and {"policy", "grid_size", "seed"} <= r.keys() for r in records):
        raise ValueError(f"{path}: expected a list of episode records (each with policy, "
                         f"grid_size and seed); {NOT_RESULTS}")
    return records


NOT_RESULTS = "move it away (mjcov-eval: or pass --rerun to start the file afresh)"
"""What to do about a results.json that is not one."""


@contextlib.contextmanager
def exclusive(folder: Path) -> Iterator[None]:
    """Hold the output folder's lock: two evaluations rewriting one results.json would
    drop each other's episodes. ValueError when another process holds it."""
    try:
        import fcntl
    except ImportError:  # not POSIX: no lock
        yield
        return
    with open(folder / LOCK_FILE, "w") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise ValueError(f"{folder}: another mjcov-eval is writing there; wait for it "
                             f"or choose another --out") from None
        yield


def write_json(records: list[dict[str, Any]], path: Path) -> Path:
    """Write the records atomically."""
    return atomic_write_text(path, json.dumps(records, indent=1))
