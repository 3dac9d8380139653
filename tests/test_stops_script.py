"""scripts/where_it_stops.py: what floor was left where a policy stops."""

import json
from functools import partial
from types import SimpleNamespace

import pytest

from mjcov import evaluate
from mjcov.metrics import STOP_WINDOW

from episode_scripts import (  # first: it puts scripts/ on the path
    assert_one_line_error, assert_refuses_a_policy_without_the_compass, run_script)
import where_it_stops
from _episodes import json_line

SCRIPT = "where_it_stops.py"
_run = partial(run_script, SCRIPT)


def test_a_robot_that_stands_still_is_read_at_every_stopped_step(monkeypatch) -> None:
    """Zero torques: stopped from step 50 on, as mjcov-eval counts; the compass knows the
    floor the ring saw, nothing is touched, and uncovered floor lies beyond the footprint."""
    still = SimpleNamespace(act=lambda obs, info: (0.0, 0.0))
    monkeypatch.setattr(evaluate, "make_policy", lambda spec, seed: ("still", still))
    ep = where_it_stops.episode(("still", 16, 3, {"compass": True, "time_limit_factor": 0.4}))
    assert len(ep["stops"]) == ep["stopped_steps"] == ep["steps"] - STOP_WINDOW + 1
    assert len(ep["floor_m_steps"]) == ep["steps"]
    row = where_it_stops.summary("still", [ep])
    assert row["known"] == 1.0 and row["touching"] == 0.0
    assert 0.15 <= row["floor_m"] <= 0.3  # the first cells past the 0.15 m footprint
    assert 0.0 <= row["sliver"] <= 1.0 and 0.0 < row["left_in_patches"] <= 1.0


def test_a_planners_stops_and_their_summary() -> None:
    r = _run("random", "--seeds", "3", "--grid-size", "16", "--workers", "1")
    assert r.returncode == 0, r.stderr
    row = json.loads(r.stdout.splitlines()[0])
    assert row["episodes"] == 1 and row["stopped_steps"] > 0
    assert 0.0 <= row["known"] <= 1.0 and 0.0 <= row["touching"] <= 1.0
    assert row["floor_m"] > 0.0 and row["floor_m_all_steps"] > 0.0


def test_the_stops_are_the_ones_mjcov_eval_counts() -> None:
    """A random policy's stops, on exact positions: the same count as the record's."""
    for seed in range(4):
        ep = where_it_stops.episode(("random", 16, seed, {"compass": True}))
        assert len(ep["stops"]) == ep["stopped_steps"] > 0


def test_no_stops_summarise_as_null() -> None:
    ep = {"coverage": 0.5, "stops": [], "floor_m_steps": [0.2, 0.3], "left_in_patches": 0.4}
    row = json.loads(json_line(where_it_stops.summary("x", [ep])))
    assert row["stopped_steps"] == 0 and row["known"] is None and row["floor_m"] is None
    assert row["sliver"] is None and row["left_in_patches"] == pytest.approx(0.4)
    assert row["floor_m_all_steps"] == pytest.approx(0.25)


def test_slivers_are_counted_over_the_stops_with_a_route() -> None:
    nan = float("nan")
    stops = [(0.3, False, 0.2, True, True), (0.3, True, 0.2, True, False),
             (0.5, False, 0.3, False, True), (nan, False, 0.4, False, False)]
    ep = {"coverage": 0.5, "stops": stops, "floor_m_steps": [0.2], "left_in_patches": 0.25}
    row = where_it_stops.summary("x", [ep])
    assert row["known"] == 0.75 and row["touching"] == 0.25
    assert row["sliver"] == pytest.approx(2 / 3)
    assert row["sliver_patch_open"] == pytest.approx(1 / 3)


@pytest.mark.parametrize("args, named", [
    (("greedy", "--seeds", "5-1"), "5-1"),
    (("greedy", "--workers", "0"), "workers=0"),
])
def test_bad_input_is_one_line(args, named) -> None:
    r = _run(*args)
    assert_one_line_error(r, named)


def test_a_policy_without_the_compass_is_one_line(tmp_path) -> None:
    assert_refuses_a_policy_without_the_compass(SCRIPT, tmp_path)
