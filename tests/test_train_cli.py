"""mjcov-train, the command line: the run folder, --help, one-line errors, signals, resume."""

from __future__ import annotations

import csv
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import pytest

from mjcov import checkpoint, runlog
from mjcov.config import EnvConfig
from mjcov.machine import describe_machine
from mjcov.train import BEST, LATEST

PENDULUM = ["--env-id", "Pendulum-v1", "--learning-starts", "100", "--eval-episodes", "1",
            "--eval-max-steps", "20", "--buffer-size", "5000", "--hidden-sizes", "32", "32",
            "--no-progress", "--num-threads", "1"]


def cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mjcov.cli.train", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def assert_one_line_error(r: subprocess.CompletedProcess, *fragments: str) -> None:
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("mjcov-train: error: "), r.stderr
    assert "Traceback" not in r.stderr + r.stdout
    for fragment in fragments:
        assert fragment in lines[0], lines[0]


def test_cli_run_writes_the_run_folder(tmp_path: Path) -> None:
    r = cli(*PENDULUM, "--total-steps", "300", "--eval-every", "150", "--algo", "ddpg",
            cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    runs = list((tmp_path / "runs").glob("ddpg-*"))
    assert len(runs) == 1 and str(Path("runs") / runs[0].name) in r.stdout
    run = runs[0]
    for name in ("config.json", "metrics.csv", "curves.png", LATEST, BEST):
        assert (run / name).stat().st_size > 0, name
    rows = list(csv.DictReader((run / "metrics.csv").open()))
    assert [int(row["step"]) for row in rows] == [150, 300]
    assert list(rows[0])[:7] == ["step", "wall_time", "coverage", "path_length", "return",
                                 "overlap", "collisions"]
    assert float(rows[-1]["critic_loss"]) >= 0.0
    config = json.loads((run / "config.json").read_text())
    assert config["td3"]["algo"] == "ddpg" and config["train"]["total_steps"] == 300
    assert config["machine"] == describe_machine()  # where the run was made
    ck = checkpoint.load(run / LATEST)
    assert ck["counters"]["step"] == 300 and ck["obs_dim"] == 3 and ck["act_dim"] == 1
    assert "replay buffer: 5000 transitions" in r.stdout


def test_cli_help_lists_the_options() -> None:
    r = cli("--help")
    assert r.returncode == 0
    for option in ("--total-steps", "--seed", "--out", "--algo", "--learning-starts",
                   "--eval-every", "--eval-episodes", "--resume", "--device", "--grid-size",
                   "--utd-ratio", "--area-weight", "--time-penalty"):
        assert option in r.stdout
    assert "--out DIR" in r.stdout and "--resume CHECKPOINT" in r.stdout  # named metavars


@pytest.mark.parametrize("kind", ["missing", "empty", "corrupt", "foreign"])
def test_cli_bad_checkpoints_are_one_line_errors(tmp_path: Path, kind: str) -> None:
    path = tmp_path / f"{kind}.pt"
    if kind == "empty":
        path.write_bytes(b"")
    elif kind == "corrupt":
        path.write_bytes(b"PK\x03\x04 definitely not a checkpoint" * 10)
    elif kind == "foreign":
        import torch

        torch.save({"model": {"w": torch.zeros(3)}}, path)
    assert_one_line_error(cli("--resume", path), str(path))


@pytest.mark.parametrize("args, fragment", [
    (["--buffer-size", str(10**12)], "replay buffer capacity 1000000000000"),
    (["--gamma", "1.5"], "gamma=1.5"), (["--eval-episodes", "0"], "eval_episodes=0"),
    (["--change-task"], "change_task=True needs resume"),
    (["--compass-route"], "compass_route=True needs compass=True")])
def test_cli_bad_settings_are_one_line_errors(tmp_path: Path, args: list[str],
                                              fragment: str) -> None:
    assert_one_line_error(cli(*PENDULUM, "--total-steps", "10", "--out", tmp_path, *args), fragment)


def test_cli_refuses_an_out_folder_that_holds_another_run_and_touches_nothing(
        tmp_path: Path) -> None:
    run = tmp_path / "run"
    run.mkdir()
    files = {LATEST: b"the run's checkpoint", BEST: b"its best", "metrics.csv": b"step\n100\n",
             "replay-100.npz": b"its buffer"}
    for name, data in files.items():
        (run / name).write_bytes(data)
    r = cli(*PENDULUM, "--total-steps", "10", "--out", run)
    assert_one_line_error(r, f"--out {run} already holds a run (latest.pt, best.pt)",
                          f"--resume {run / LATEST}")
    assert {f.name: f.read_bytes() for f in run.iterdir()} == files
    runlog.check_run_dir(run, str(run / LATEST))  # continuing its own latest.pt: allowed
    for other in (run / "checkpoints" / "step-100.pt", tmp_path / "elsewhere" / LATEST):
        with pytest.raises(ValueError, match="already holds a run"):
            runlog.check_run_dir(run, str(other))  # would write over its newer files
    (run / LATEST).unlink()  # best.pt alone: nothing to resume, so no --resume advice
    with pytest.raises(ValueError, match=r"\(best.pt\) that this run would write over; give "
                                         r"another --out \(or remove the folder\)"):
        runlog.check_run_dir(run, None)
    stopped = tmp_path / "stopped"  # killed before its first evaluation: run it again
    stopped.mkdir()
    (stopped / "config.json").write_text("{}")
    (stopped / "metrics.csv").write_text("step\n")
    runlog.check_run_dir(stopped, None)
    text = tmp_path / "notes.txt"
    text.write_text("not a folder")
    assert_one_line_error(cli(*PENDULUM, "--total-steps", "10", "--out", text),
                          f"--out {text}: this is a file, not a folder")
    assert text.read_text() == "not a folder"
    assert_one_line_error(cli(*PENDULUM, "--total-steps", "10", "--out", text / "run"),
                          f"--out {text / 'run'}: cannot create the folder")


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_cli_signal_saves_latest_and_resume_continues(tmp_path: Path, sig: signal.Signals) -> None:
    cmd = [sys.executable, "-m", "mjcov.cli.train", *PENDULUM, "--total-steps", "1000000",
           "--eval-every", "1000000", "--out", str(tmp_path)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    while "run directory" not in (line := proc.stdout.readline()):  # type: ignore[union-attr]
        assert line, proc.stderr.read()  # type: ignore[union-attr]
    time.sleep(2.0)
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + sig.value, err  # a stopped run is not a success
    assert f"stopped by {sig.name}" in out and str(tmp_path / LATEST) in out
    step = checkpoint.load(tmp_path / LATEST)["counters"]["step"]
    assert 0 < step < 1_000_000
    if sig != signal.SIGTERM:
        return
    r = cli("--resume", tmp_path / LATEST, "--total-steps", step + 100)
    assert r.returncode == 0, r.stderr
    assert f"at step {step}" in r.stdout and "replay buffer restored" in r.stdout
    assert checkpoint.load(tmp_path / LATEST)["counters"]["step"] == step + 100
    assert_one_line_error(cli("--resume", tmp_path / LATEST, "--total-steps", step),
                          f"--total-steps {step} is not past the checkpoint's step {step + 100}")
    kept = tmp_path / "checkpoints" / "step-1.pt"  # continuing it here would overwrite
    kept.parent.mkdir()
    kept.write_bytes((tmp_path / LATEST).read_bytes())
    assert_one_line_error(cli("--resume", kept), f"--resume {kept}: without --out")
    slim = checkpoint.load(kept)  # an exported policy: refused first, --out or not
    slim["networks"], slim["optimisers"] = {"actor": slim["networks"]["actor"]}, {}
    checkpoint.save(kept.parent / "policy.pt", slim)
    assert_one_line_error(cli("--resume", kept.parent / "policy.pt"), "policy-only")
    r = cli("--resume", kept, "--out", tmp_path / "again", "--total-steps", step + 200)
    assert r.returncode == 0 and (tmp_path / "again" / LATEST).exists(), r.stderr


MJCOV = ["--grid-size", "40", "--total-steps", "300", "--learning-starts", "100",
         "--eval-every", "150", "--eval-episodes", "1", "--eval-max-steps", "50",
         "--buffer-size", "1000", "--hidden-sizes", "64", "64", "--no-progress"]


def test_cli_trains_on_mjcoverage_and_refuses_other_env_args(tmp_path: Path) -> None:
    r = cli(*MJCOV, "--out", tmp_path)
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader((tmp_path / "metrics.csv").open()))
    assert len(rows) == 2 and all(0.0 <= float(row["coverage"]) <= 1.0 for row in rows)
    assert all(float(row["path_length"]) >= 0.0 for row in rows)
    ck = checkpoint.load(tmp_path / LATEST)
    env = gym.make("MjCoverage-v0", **EnvConfig.from_kwargs(grid_size=40).to_kwargs())
    assert ck["obs_layout"] == env.unwrapped.obs_layout
    assert ck["obs_dim"] == env.observation_space.shape[0]
    assert ck["env_kwargs"] == EnvConfig.from_kwargs(grid_size=40).to_kwargs()
    assert_one_line_error(cli("--resume", tmp_path / LATEST, "--grid-size", "60"),
                          "incompatible", "grid_size=40 in the checkpoint, 60 here")
    assert_one_line_error(cli("--resume", tmp_path / LATEST, "--stall-limit", "50"),
                          "incompatible", "stall_limit=None in the checkpoint, 50 here")
    assert_one_line_error(cli("--resume", tmp_path / LATEST, "--grid-size", "60",
                              "--change-task"), "grid_size=40 in the checkpoint, 60 here")
    assert_one_line_error(cli("--resume", tmp_path / LATEST, "--seed", "3"),
                          "--seed 3 would do nothing on resume", "seed 0")
    r = cli("--resume", tmp_path / LATEST, "--stall-limit", "50", "--time-limit-factor", "2",
            "--change-task", "--total-steps", "350")
    assert r.returncode == 0, r.stderr
    assert ("the task changed on resume: stall_limit None -> 50, time_limit_factor 3.0 -> 2.0"
            in r.stdout)
    ck = checkpoint.load(tmp_path / LATEST)
    assert ck["counters"]["step"] == 350 and ck["env_kwargs"]["stall_limit"] == 50
    assert_one_line_error(cli("--resume", tmp_path / LATEST, "--time-limit-factor", "3",
                              "--total-steps", "400"),  # the last --change-task is not kept
                          "incompatible", "time_limit_factor=2.0 in the checkpoint, 3.0 here")


def test_a_bad_value_of_an_optional_number_says_what_is_accepted() -> None:
    r = cli("--stall-limit", "nan")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.strip().splitlines()[-1] == ("mjcov-train: error: argument --stall-limit: "
                                                 "invalid value 'nan': expected an integer or "
                                                 "'none'")


def test_an_empty_tuple_option_can_be_given_empty_and_counts_as_given() -> None:
    """--train-grid-sizes with no sizes: back to --grid-size only, and given explicitly, so
    a resume of a mixed-size run does not take the checkpoint's sizes; options that need
    values still refuse none."""
    from mjcov.cli._args import build_config
    from mjcov.cli.train import make_parser, parse
    from mjcov.runconfig import TrainConfig

    parser = make_parser()
    args, explicit = parse(parser, ["--train-grid-sizes"])
    assert "train_grid_sizes" in explicit
    assert build_config(TrainConfig, args).train_grid_sizes == ()
    args, explicit = parse(parser, ["--train-grid-sizes", "40", "100"])
    assert build_config(TrainConfig, args).train_grid_sizes == (40, 100)
    assert "train_grid_sizes" not in parse(parser, [])[1]
    with pytest.raises(SystemExit):
        parse(parser, ["--hidden-sizes"])


def test_a_percent_sign_in_a_field_docstring_is_help_text() -> None:
    """argparse %-formats help strings: a field documented with "90%" must not break
    --help (it raised TypeError before the generator escaped it)."""
    import argparse
    from dataclasses import dataclass

    from mjcov.cli._args import add_config_args

    @dataclass(frozen=True)
    class Shares:
        """Shares."""

        goal: float = 0.9
        """Stop at 90% coverage (a 100%% literal too)."""

    parser = argparse.ArgumentParser()
    add_config_args(parser, Shares, "shares")
    text = parser.format_help()
    assert "90% coverage" in text and "100%% literal" in text
