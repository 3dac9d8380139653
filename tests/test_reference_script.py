"""scripts/train_reference.sh: its stops and resumes, and its one-line errors."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

from mjcov import checkpoint

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "train_reference.sh"
TINY = ["--learning-starts", "50", "--eval-every", "100", "--eval-episodes", "1",
        "--eval-max-steps", "20", "--buffer-size", "500", "--hidden-sizes", "32", "32",
        "--no-progress"]  # later flags win over the script's


def run(tmp_path: Path, *args: str, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run(["bash", str(SCRIPT), *args], capture_output=True, text=True,
                          env=os.environ | {"OUT": str(tmp_path / "run")} | env, timeout=300)


def test_resume_at_stops_and_resumes_the_run(tmp_path: Path) -> None:
    r = run(tmp_path, *TINY, STEPS="300", RESUME_AT="100 200", MAPS="4")
    assert r.returncode == 0, r.stderr
    assert r.stdout.count("resumed from") == 2 and "at step 200" in r.stdout
    kept = sorted((tmp_path / "run" / "checkpoints").iterdir())
    assert [p.name for p in kept] == ["step-100.pt", "step-200.pt", "step-300.pt"]
    ck = checkpoint.load(tmp_path / "run" / "latest.pt")
    assert ck["counters"]["step"] == 300
    assert ck["env_kwargs"]["map_size"] == 4 and ck["env_kwargs"]["map_scales"][-1] == 32


@pytest.mark.parametrize("env", [{"RESUME_AT": "200 100"}, {"RESUME_AT": "300"},
                                 {"RESUME_AT": "1e5"}, {"MAPS": "5"}, {"EXPORT": "1"}])
def test_bad_settings_are_one_line_errors(tmp_path: Path, env: dict[str, str]) -> None:
    r = run(tmp_path, *TINY, STEPS="300", **env)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and lines[0].startswith("train_reference.sh:")
    assert next(iter(env.values())) in lines[0] or "PICK" in lines[0]
    assert not (tmp_path / "run").exists()
