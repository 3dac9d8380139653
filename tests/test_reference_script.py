"""scripts/train_reference.sh: its stops and resumes, and its one-line errors."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from mjcov import checkpoint

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "train_reference.sh"
TINY = ["--learning-starts", "50", "--eval-every", "100", "--eval-episodes", "1",
        "--eval-max-steps", "20", "--buffer-size", "500", "--hidden-sizes", "32", "32",
        "--no-progress"]  # later flags win over the script's
SETTINGS = ("ALGO", "SEED", "STALL", "STEPS", "OUT", "EXPORT", "RESUME_AT", "PICK", "MAPS")


def run(out: Path, *args: str, **env: str) -> subprocess.CompletedProcess:
    """The script with only ``env`` set of its settings, and this Python's mjcov-train."""
    base = {k: v for k, v in os.environ.items() if k not in SETTINGS}
    base["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{base.get('PATH', '')}"
    return subprocess.run(["bash", str(SCRIPT), *args], capture_output=True, text=True,
                          env=base | {"OUT": str(out)} | env, timeout=300)


def stand_in(tmp_path: Path, status: int) -> str:
    """A PATH whose mjcov-train only exits with ``status``, ahead of this Python's."""
    fake = tmp_path / "bin"
    fake.mkdir()
    (fake / "mjcov-train").write_text(f"#!/bin/sh\nexit {status}\n")
    (fake / "mjcov-train").chmod(0o755)
    return f"{fake}{os.pathsep}{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"


def test_resume_at_stops_and_resumes_the_run(tmp_path: Path) -> None:
    r = run(tmp_path / "run", *TINY, STEPS="300", RESUME_AT="100 200", MAPS="4", SEED="2")
    assert r.returncode == 0, r.stderr
    assert r.stdout.count("resumed from") == 2 and "at step 200" in r.stdout
    kept = sorted((tmp_path / "run" / "checkpoints").iterdir())
    assert [p.name for p in kept] == ["step-100.pt", "step-200.pt", "step-300.pt"]
    ck = checkpoint.load(tmp_path / "run" / "latest.pt")
    assert ck["counters"]["step"] == 300 and ck["train_config"]["seed"] == 2
    assert ck["env_kwargs"]["map_size"] == 4 and ck["env_kwargs"]["map_scales"][-1] == 32


def test_a_given_resume_starts_only_the_first_segment(tmp_path: Path) -> None:
    assert run(tmp_path / "a", *TINY, STEPS="100", MAPS="4").returncode == 0
    r = run(tmp_path / "b", *TINY, "--resume", str(tmp_path / "a" / "latest.pt"),
            STEPS="300", RESUME_AT="200", MAPS="4")
    assert r.returncode == 0, r.stderr
    assert f"resumed from {tmp_path / 'a' / 'latest.pt'} at step 100" in r.stdout
    assert f"resumed from {tmp_path / 'b' / 'latest.pt'} at step 200" in r.stdout


@pytest.mark.parametrize("env, message", [
    ({"RESUME_AT": "200 100"}, "RESUME_AT='200 100' must be increasing"),
    ({"RESUME_AT": "300"}, "RESUME_AT='300' must be increasing step counts below STEPS=300"),
    ({"RESUME_AT": "1e5"}, "RESUME_AT='1e5' must be increasing"),
    ({"STEPS": "0"}, "STEPS=0 must be a positive step count"),
    ({"MAPS": "5"}, "MAPS=5 must be 4, 6, 8 or 16"),
    ({"EXPORT": "1"}, "EXPORT=1 needs PICK=<step>")])
def test_bad_settings_are_one_line_errors(tmp_path: Path, env: dict[str, str],
                                          message: str) -> None:
    r = run(tmp_path / "run", *TINY, **({"STEPS": "300"} | env))
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1, r.stderr
    assert lines[0].startswith("train_reference.sh: ") and message in lines[0], lines[0]
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("status", [143, 130, 2])
def test_a_stopped_segment_ends_the_script_with_its_status(tmp_path: Path, status: int) -> None:
    """A signal (128 + N) stops the script with a hint to resume; another failure passes through."""
    assert run(tmp_path / "run", *TINY, STEPS="100", MAPS="4").returncode == 0
    path = stand_in(tmp_path, status)
    r = run(tmp_path / "run", *TINY, STEPS="300", RESUME_AT="200", MAPS="4", PATH=path)
    assert r.returncode == status, r.stderr
    hint = "the run stopped at step 100 before 200; continue it with --resume"
    assert (hint in r.stderr) == (status >= 128), r.stderr


def test_a_segment_killed_before_its_first_save_ends_the_script_with_its_status(
        tmp_path: Path) -> None:
    path = stand_in(tmp_path, 137)  # SIGKILL: nothing saved
    r = run(tmp_path / "run", *TINY, STEPS="300", MAPS="4", PATH=path)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 137 and len(lines) == 1, r.stderr
    assert "stopped (status 137) before it saved" in lines[0] and "Traceback" not in r.stderr


def test_an_edit_to_the_script_while_it_runs_does_not_change_the_run(tmp_path: Path) -> None:
    """bash reads a plain script as it goes; this one's body is read whole before it runs,
    so rewriting the file in place (as an editor does) mid-run changes nothing."""
    assert run(tmp_path / "run", *TINY, STEPS="100", MAPS="4").returncode == 0
    copy = tmp_path / "repo" / "scripts" / "train_reference.sh"
    copy.parent.mkdir(parents=True)
    copy.write_text(SCRIPT.read_text())
    fake = tmp_path / "bin"
    fake.mkdir()
    (fake / "mjcov-train").write_text(  # the run is done already; lengthen the comments
        f"#!/bin/sh\nsed 's/^#/# a longer comment line here:/' '{copy}' > '{tmp_path}/edited'\n"
        f"cat '{tmp_path}/edited' > '{copy}'\n")  # in place: the same file, as bash has it
    (fake / "mjcov-train").chmod(0o755)
    base = {k: v for k, v in os.environ.items() if k not in SETTINGS}
    path = os.pathsep.join([str(fake), str(Path(sys.executable).parent), os.environ["PATH"]])
    r = subprocess.run(["bash", str(copy), *TINY], capture_output=True, text=True, timeout=60,
                       env=base | {"OUT": str(tmp_path / "run"), "STEPS": "100", "MAPS": "4",
                                   "PATH": path})
    assert "# a longer comment line here:" in copy.read_text()  # the edit happened
    assert r.returncode == 0 and r.stderr == "", r.stderr
