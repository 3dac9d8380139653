"""scripts/paired.py: paired differences between two policies on the same maps."""

import json

import pytest

from episode_scripts import assert_one_line_error, run_script  # first: puts scripts/ on the path
import paired


def record(spec: str, seed: int, coverage: float, stopped: int = 0) -> dict:
    return {"policy": spec.split(":")[0], "spec": spec, "seed": seed, "grid_size": 40,
            "coverage": coverage, "stopped_steps": stopped, "path_length_m": 10.0 * seed,
            "collisions": 1}


RECORDS = ([record("a", s, c, 100) for s, c in ((1, 0.5), (2, 0.6), (3, 0.7), (4, 0.9))]
           + [record("b", s, c, 40) for s, c in ((1, 0.6), (2, 0.8), (3, 1.0))])


def test_differences_are_paired_on_the_shared_maps_hand_computed() -> None:
    row = paired.paired(RECORDS, "a", "b")
    assert row["maps"] == 3  # seed 4 ran for a only
    assert row["coverage_base"] == pytest.approx(60.0)
    assert row["coverage_other"] == pytest.approx(80.0)
    # differences 10, 20, 30 points: mean 20, sd 10, t(2 df) 4.303
    assert row["coverage_diff"] == pytest.approx(20.0)
    assert row["coverage_ci"] == pytest.approx(4.303 * 10 / 3 ** 0.5, rel=1e-3)
    assert row["stopped_diff"] == pytest.approx(-60.0) and row["stopped_ci"] == 0.0
    assert row["path_m_diff"] == 0.0
    assert paired.paired(RECORDS, "b", "a")["coverage_diff"] == pytest.approx(-20.0)


def test_policies_without_a_shared_map_are_refused() -> None:
    with pytest.raises(ValueError, match="share no map"):
        paired.paired(RECORDS, "a", "c")


def test_cli_prints_json_and_a_table(tmp_path) -> None:
    path = tmp_path / "results.json"
    path.write_text(json.dumps(RECORDS))
    r = run_script("paired.py", str(path), "--pair", "a", "b", "--pair", "b", "a")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert [json.loads(x)["other"] for x in lines[:2]] == ["b", "a"]
    assert "+20.0 ±" in lines[3] and "-20.0 ±" in lines[4]


def test_cli_bad_input_is_one_line(tmp_path) -> None:
    assert_one_line_error(run_script("paired.py", str(tmp_path / "none.json"), "--pair", "a",
                                     "b"), "no such results file")
    path = tmp_path / "results.json"
    path.write_text(json.dumps(RECORDS))
    assert_one_line_error(run_script("paired.py", str(path), "--pair", "a", "zz"),
                          "share no map")
