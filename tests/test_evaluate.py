"""mjcov-eval: seeds, intervals, records, tables, the CLI, and the Ray backend."""

import json
import warnings
import subprocess
import sys
from types import SimpleNamespace

import pytest

from mjcov import evaluate
from mjcov.evaluate import EPISODE_FIELDS, EvalConfig, parse_seeds, run_all, run_episode
from mjcov.metrics import STOP_WINDOW, stopped_mask, stopped_steps
from mjcov.report import (mean_ci, mean_coverage_curve, plot_coverage, results_markdown,
                          runs_markdown, steps_markdown)


def test_parse_seeds():
    assert parse_seeds("1000-1003") == [1000, 1001, 1002, 1003]
    assert parse_seeds("5,7") == [5, 7]
    with pytest.raises(ValueError, match="address='h:1' is a Ray cluster's: it needs backend"):
        EvalConfig(address="h:1")  # the local backend would ignore it
    for bad in ("x-3", "", "3-1", str(2**31), f"0-{2**31}"):
        with pytest.raises(ValueError, match="seeds"):
            parse_seeds(bad)
    with pytest.raises(ValueError, match=r"seeds='0-2147483647': 2147483648 seeds; at most"):
        parse_seeds("0-2147483647")  # refused before a list of 2**31 seeds is built
    with pytest.raises(ValueError, match=r"needs 0 <= A <= B < 2\*\*31"):
        parse_seeds("5-1")


def test_mean_ci_hand_computed():
    m, h = mean_ci([1.0, 2.0, 3.0])
    assert m == 2.0 and h == pytest.approx(4.303 * 1.0 / 3**0.5)
    assert mean_ci([5.0]) == (5.0, 0.0)


def test_mean_coverage_curve_hand_computed():
    short = {"curve": [[0, 0.0, 0.0], [10, 0.5, 1.0]]}  # ends at step 10 with 50%
    long = {"curve": [[0, 0.0, 0.0], [20, 1.0, 4.0]]}
    xs, ys = mean_coverage_curve([short, long], 0, points=5)  # steps 0, 5, 10, 15, 20
    assert xs.tolist() == [0, 5, 10, 15, 20]
    assert ys == pytest.approx([0.0, 0.25, 0.5, 0.625, 0.75])  # short keeps its 50%
    xs, ys = mean_coverage_curve([short, long], 2, points=3)  # path 0, 2, 4 m
    assert xs.tolist() == [0, 2, 4] and ys == pytest.approx([0.0, 0.5, 0.75])


def test_steps_table_hand_computed():
    a = {"policy": "a", "spec": "a", "grid_size": 40, "steps": 60,
         "curve": [[0, 0.0, 0.0], [60, 0.6, 3.0]]}
    b = {"policy": "b", "spec": "b", "grid_size": 40, "steps": 30,  # done at step 30
         "curve": [[0, 0.0, 0.0], [30, 0.9, 2.0]]}
    lines = steps_markdown([a, b]).splitlines()
    assert "| Approach | 10 | 20 | 30 | 40 | 50 | 60 |" in lines  # sixths of the longest
    assert "| a | 10.0 | 20.0 | 30.0 | 40.0 | 50.0 | 60.0 |" in lines
    assert "| b | 30.0 | 60.0 | 90.0 | 90.0 | 90.0 | 90.0 |" in lines


def test_episode_record_fields_and_values():
    rec = run_episode("random", 40, 1000, max_steps=30)
    assert set(EPISODE_FIELDS) <= set(rec)
    assert rec["steps"] == 30 and rec["policy"] == "random" and not rec["known_map"]
    assert rec["length_ratio"] == pytest.approx(rec["path_length_m"] / rec["lower_bound_m"])
    assert rec["lower_bound_m"] > 20 and rec["t99_steps"] is None
    assert 0.0 < rec["coverage"] < 0.2


def test_stopped_steps_hand_computed():
    """A step counts when the robot is within the radius of where it was a window before."""
    drive = [(0.1 * i, 0.0) for i in range(6)]  # 10 cm a step: never stopped
    assert stopped_steps(drive, window=2, radius=0.05) == 0
    stand = drive + [(0.5, 0.0)] * 4  # then 4 steps on the spot
    assert stopped_steps(stand, window=2, radius=0.05) == 3  # steps 7, 8, 9 (not 6: 10 cm)
    assert stopped_mask(stand, window=2, radius=0.05).tolist() == [False] * 5 + [True] * 3
    rock = [(0.0, 0.0), (0.03, 0.0)] * 4  # 3 cm to and fro: on the spot too
    assert stopped_steps(rock, window=3, radius=0.05) == 5
    assert stopped_steps(rock, window=3, radius=0.02) == 0
    assert stopped_steps(drive[:2], window=2) == 0  # shorter than the window
    assert stopped_mask(drive[:2], window=2).shape == (0,)


def test_a_robot_that_stands_still_is_stopped_every_step_past_the_window(monkeypatch):
    """The record's count comes from the episode's path: a policy of zero torques never
    leaves its start (the robot settles by less than the radius)."""
    still = SimpleNamespace(act=lambda obs, info: (0.0, 0.0))
    monkeypatch.setattr(evaluate, "make_policy", lambda spec, seed: ("still", still))
    rec = run_episode("still", 16, 3, max_steps=STOP_WINDOW + 20)
    assert rec["stopped_steps"] == 21  # steps 50 to 70
    monkeypatch.undo()
    assert run_episode("random", 16, 3, max_steps=STOP_WINDOW + 20)["stopped_steps"] < 21


def test_known_map_planner_is_labelled():
    rec = run_episode("oracle", 40, 1000, max_steps=20)
    assert rec["known_map"] and rec["planning_time_s"] > 0


def test_results_table_layout():
    recs = [run_episode("random", 40, s, max_steps=10) for s in (1, 2)]
    md = results_markdown(recs, 0.1)
    assert "| random | sensed |" in md and "Total length (m)" in md and "2 maps" in md
    assert "Lower bound" in md
    assert f"Measured on: {recs[0]['machine']}." in md and "CPUs" in recs[0]["machine"]
    assert f"With: {recs[0]['libraries']}." in md and "mujoco " in recs[0]["libraries"]
    assert "Stopped (steps) |" in md


def test_records_from_before_a_field_say_not_recorded():
    recs = [run_episode("random", 40, s, max_steps=10) for s in (1, 2)]
    old = [{k: v for k, v in r.items() if k != "stopped_steps"} for r in recs]
    assert results_markdown(old, 0.1).splitlines()[-1].endswith("| not recorded |")
    mixed = results_markdown([recs[0], old[1]], 0.1).splitlines()[-1]
    assert mixed.endswith(f"| {recs[0]['stopped_steps']} ± 0 (1 not recorded) |")


def test_cli_writes_results_and_plots(tmp_path):
    out = tmp_path / "ev"
    r = subprocess.run([sys.executable, "-m", "mjcov.cli.eval", "--policy", "random",
                        "--policy", "greedy", "--seeds", "1000-1001", "--max-steps", "40",
                        "--workers", "2", "--out", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    records = json.loads((out / "results.json").read_text())
    assert len(records) == 4 and {x["policy"] for x in records} == {"random", "greedy"}
    for name in ("results.md", "coverage_vs_length.png", "coverage_vs_steps.png", "paths.png"):
        assert (out / name).stat().st_size > 0


@pytest.mark.parametrize("flag", [[], ["--no-progress"]])
def test_cli_progress_bar_is_shown_unless_asked_not_to(tmp_path, flag):
    r = subprocess.run([sys.executable, "-m", "mjcov.cli.eval", "--policy", "random",
                        "--seeds", "1000", "--max-steps", "5", "--workers", "1",
                        "--out", str(tmp_path), *flag], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert ("episodes:" in r.stderr) == (not flag)


def test_cli_bad_policy_is_one_line(tmp_path):
    r = subprocess.run([sys.executable, "-m", "mjcov.cli.eval", "--policy", "nonsense",
                        "--out", str(tmp_path)], capture_output=True, text=True)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.strip().splitlines()[-1].startswith("mjcov-eval: error: unknown policy")


def test_ray_backend_matches_local():
    import ray  # the optional 'ray' extra, part of the 'test' extra so this always runs

    cfg = EvalConfig(policy=("random",), seeds="1000-1001", max_steps=15, workers=1)
    local = run_all(cfg)
    ray.init(num_cpus=2, include_dashboard=False, ignore_reinit_error=True)
    try:
        remote = run_all(EvalConfig(policy=("random",), seeds="1000-1001", max_steps=15,
                                    backend="ray"))
    finally:
        ray.shutdown()
    for a, b in zip(local, remote):
        assert a["coverage"] == b["coverage"] and a["path_length_m"] == b["path_length_m"]


def test_resume_keeps_recorded_episodes_and_runs_the_rest(tmp_path):
    save = tmp_path / "results.json"
    first = run_all(EvalConfig(policy=("random",), seeds="1000", max_steps=10, workers=1),
                    save=save)
    assert len(json.loads(save.read_text())) == 1
    marked = dict(first[0], path_length_m=-1.0)  # a marker: a rerun would overwrite it
    save.write_text(json.dumps([marked]))
    both = run_all(EvalConfig(policy=("random",), seeds="1000-1001", max_steps=10, workers=1),
                   save=save)
    assert [r["seed"] for r in both] == [1000, 1001] and both[0]["path_length_m"] == -1.0
    assert len(json.loads(save.read_text())) == 2
    fresh = run_all(EvalConfig(policy=("random",), seeds="1000-1001", max_steps=10, workers=1,
                               rerun=True), save=save)
    assert fresh[0]["path_length_m"] >= 0.0


def test_resume_refuses_a_file_that_is_not_results(tmp_path):
    save = tmp_path / "results.json"
    save.write_text("{not json")
    with pytest.raises(ValueError, match="not a results file"):
        run_all(EvalConfig(policy=("random",), seeds="1000", max_steps=5, workers=1), save=save)
    for wrong in ("[1, 2, 3]", '[{"coverage": 0.5}]'):
        save.write_text(wrong)
        with pytest.raises(ValueError, match="expected a list of episode records"):
            run_all(EvalConfig(policy=("random",), seeds="1000", max_steps=5, workers=1),
                    save=save)


def test_resume_refuses_episodes_of_another_step_cap(tmp_path):
    save = tmp_path / "results.json"
    run_all(EvalConfig(policy=("random",), seeds="1000", max_steps=5, workers=1), save=save)
    assert json.loads(save.read_text())[0]["max_steps"] == 5
    with pytest.raises(ValueError, match=r"max_steps=5 \(this run: max_steps=8\); pass --rerun"):
        run_all(EvalConfig(policy=("random",), seeds="1000-1001", max_steps=8, workers=1),
                save=save)
    again = run_all(EvalConfig(policy=("random",), seeds="1000-1001", max_steps=8, workers=1,
                               rerun=True), save=save)
    assert [r["steps"] for r in again] == [8, 8]
    older = [{k: v for k, v in r.items() if k != "max_steps"} for r in again]
    save.write_text(json.dumps(older))  # from before the cap was recorded: not checked
    assert len(run_all(EvalConfig(policy=("random",), seeds="1000-1002", max_steps=5,
                                  workers=1), save=save)) == 3


def test_two_evaluations_cannot_write_one_folder(tmp_path):
    from mjcov.records import exclusive

    cfg = EvalConfig(policy=("random",), seeds="1000", max_steps=5, workers=1)
    with exclusive(tmp_path):  # as another mjcov-eval writing there would
        with pytest.raises(ValueError, match="another mjcov-eval is writing there"):
            run_all(cfg, save=tmp_path / "results.json")
    assert len(run_all(cfg, save=tmp_path / "results.json")) == 1  # free again


@pytest.mark.parametrize("n", [3, 40])
def test_coverage_plot_fits_every_legend(tmp_path, n):
    """Forty checkpoints in one folder (a sweep): the legend goes beside the panel, and
    matplotlib does not give up on the layout (its warning is an error here)."""
    base = {"grid_size": 40, "policy": "td3", "curve": [[0, 0.0, 0.0], [10, 0.5, 1.0]]}
    records = [dict(base, spec=f"td3:runs/a/checkpoints/step-{i}.pt") for i in range(n)]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        plot_coverage(records, tmp_path / "c.png")
    assert (tmp_path / "c.png").stat().st_size > 0


def test_two_checkpoints_with_one_label_get_two_rows():
    base = run_episode("random", 40, 1, max_steps=5)
    a = dict(base, policy="td3", spec="td3:runs/a/best.pt")
    b = dict(base, policy="td3", spec="td3:runs/b/best.pt", coverage=0.5)
    md = results_markdown([a, b, dict(base)], 0.1)
    assert "| td3 (a/best.pt) |" in md and "| td3 (b/best.pt) |" in md
    assert "| random |" in md  # a unique label keeps its plain name
    kept = [dict(a, spec=f"td3:runs/{run}/checkpoints/step-5.pt") for run in ("a", "b")]
    md = results_markdown(kept, 0.1)  # kept checkpoints of two runs: two rows, not one
    assert "| td3 (a/checkpoints/step-5.pt) |" in md and "| td3 (b/checkpoints/step-5.pt) |" in md


def test_runs_of_one_label_get_an_interval_over_runs_not_maps():
    base = run_episode("random", 40, 1, max_steps=5)
    recs = [dict(base, policy="td3", spec=f"td3:runs/{run}/best.pt", seed=m, coverage=c,
                 path_length_m=10.0, collisions=1)
            for run, covs in (("x-s0", (0.1, 0.3)), ("x-s1", (0.3, 0.3)), ("x-s2", (0.4, 0.6)))
            for m, c in enumerate(covs)]
    md = runs_markdown(recs + [dict(base)])
    # per run: 20, 30, 50 (%); over runs: mean 33.3, sd 15.28, t(2) = 4.303 -> 37.9
    assert "| td3 | 3 (2/2/2) | 20.0, 30.0, 50.0 / 33.3 ± 37.9 |" in md
    assert "random" not in md  # one checkpoint: no across-runs row
    assert runs_markdown([dict(base)]) == ""


def test_best_and_latest_of_the_same_runs_are_two_rows_not_four_runs():
    base = run_episode("random", 40, 1, max_steps=5)
    recs = [dict(base, policy="td3", spec=f"td3:runs/{run}/{file}", coverage=c)
            for run in ("x-s0", "x-s1") for file, c in (("best.pt", 0.2), ("latest.pt", 0.4))]
    md = runs_markdown(recs)
    assert "| td3 (best.pt) | 2 (1/1) | 20.0, 20.0 / 20.0 ± 0.0 |" in md
    assert "| td3 (latest.pt) | 2 (1/1) | 40.0, 40.0 / 40.0 ± 0.0 |" in md
    assert runs_markdown(recs[:2]) == ""  # one run's two checkpoints: no across-runs row


def test_variants_of_one_label_are_rows_of_their_own_seeds():
    base = run_episode("random", 40, 1, max_steps=5)
    recs = [dict(base, policy="td3", spec=f"td3:runs/{run}/checkpoints/step-200000.pt",
                 coverage=c)
            for run, c in (("map8-s0", 0.4), ("map8-s1", 0.6), ("utd-s0", 0.1), ("utd-s1", 0.3),
                           ("other", 0.9))]
    md = runs_markdown(recs)
    assert "| td3 map8 | 2 (1/1) | 40.0, 60.0 / 50.0 ±" in md
    assert "| td3 utd | 2 (1/1) | 10.0, 30.0 / 20.0 ±" in md
    assert "other" not in md  # a folder without a -s<seed> sibling is one run: no row
    assert runs_markdown([recs[0], recs[2]]) == ""  # one run of each variant


@pytest.mark.parametrize("module", ["mjcov.cli.train", "mjcov.cli.eval", "mjcov.cli.render"])
def test_cli_help_states_each_default_once(module, capsys):
    import importlib

    with pytest.raises(SystemExit):
        importlib.import_module(module).main(["--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "--seed" in text or "--policy" in text or "--checkpoint" in text
    assert ") (default:" not in text  # a formatter adding its own default to ours


def test_a_policy_spec_must_name_the_algorithm_that_trained_it(tmp_path):
    from mjcov.rollout import PolicyError
    from policy_files import write_policy

    td3, ddpg = (write_policy(tmp_path / f"{a}.pt", {"grid_size": 16}, algo=a)
                 for a in ("td3", "ddpg"))
    assert evaluate.make_policy(f"td3:{td3}", 0)[0] == "td3"
    assert evaluate.make_policy(f"ddpg:{ddpg}", 0)[0] == "ddpg"
    with pytest.raises(PolicyError, match=f"trained by td3; give it as td3:{td3}"):
        evaluate.make_policy(f"ddpg:{td3}", 0)  # its table would say ddpg
    with pytest.raises(PolicyError, match="empty policy name; accepted: "):
        evaluate.make_policy("", 0)
    with pytest.raises(PolicyError, match="random is not a checkpoint; accepted: td3:PATH"):
        evaluate.make_policy("td3:random", 0)  # a planner's name, not a file


def test_cli_out_that_is_a_file_or_cannot_be_made_is_a_one_line_error(tmp_path):
    text = tmp_path / "notes.txt"
    text.write_text("not a folder")
    for out, reason in ((text, "this is a file, not a folder; give a folder"),
                        (text / "sub", "cannot create the folder (Not a directory)")):
        r = subprocess.run([sys.executable, "-m", "mjcov.cli.eval", "--seeds", "1",
                            "--max-steps", "2", "--out", str(out), "--no-progress"],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
        assert r.stderr.strip() == f"mjcov-eval: error: --out {out}: {reason}", r.stderr
    assert text.read_text() == "not a folder"
