"""scripts/compass_agreement.py: the route and straight compasses side by side, per step."""

import json
from functools import partial

import pytest

from mjcov.env import CoverageEnv
from mjcov.evaluate import run_episode

from episode_scripts import (  # first: it puts scripts/ on the path
    assert_one_line_error, assert_refuses_a_policy_without_the_compass, run_script)
import compass_agreement

SCRIPT = "compass_agreement.py"
_run = partial(run_script, SCRIPT)


def test_watch_sees_the_start_and_every_step_of_mjcov_evals_episode() -> None:
    seen = []
    record = run_episode("greedy", 16, 3, env_kwargs={"compass": True},
                         watch=lambda env: seen.append(env.steps))
    assert seen == list(range(record["steps"] + 1))
    assert record["coverage"] == run_episode("greedy", 16, 3)["coverage"]


def test_the_agreement_of_a_planners_episode() -> None:
    r = _run("greedy", "--seeds", "3", "--grid-size", "16")
    assert r.returncode == 0, r.stderr
    row = json.loads(r.stdout.splitlines()[0])
    assert row["episodes"] == 1 and row["steps_compared"] > 100
    assert 0.0 < row["apart"] < 1.0 and 0.0 < row["route_m"] < 3.0
    assert row["route_m"] >= row["straight_m"] - 0.05  # a route is no shorter than a line


def test_agreement_counts_bearings_apart_by_hand() -> None:
    """Nothing sensed and one open cell: both compasses point at it (not apart); with a
    wall sensed between, the route turns away (apart) and is longer."""
    env = CoverageEnv(grid_size=16, compass=True, compass_route=True)
    env.reset(seed=0)
    env._pose = (0.45, 0.75, 0.0)  # cell (4, 7)
    env.steps = compass_agreement.LATE  # counted as late
    env.maps.sensed[:] = False
    env.maps.open[:] = False
    env.maps.open_grid()[10, 7] = True
    watch = compass_agreement.Agreement()
    watch(env)
    env.maps.sensed_grid()[7, 3:12] = True  # a wall across, between robot and target
    watch(env)
    assert watch.apart == [(True, False), (True, True)]
    (_, r0, s0), (_, r1, s1) = watch.dists
    assert r0 == pytest.approx(s0) and s1 == pytest.approx(s0) and r1 > s1 + 0.5


@pytest.mark.parametrize("args, named", [
    (("greedy", "--seeds", "5-1"), "5-1"),
    (("greedy", "--grid-size", "0"), "grid_size=0"),
    (("nosuch", "--seeds", "1"), "nosuch"),
])
def test_bad_input_is_one_line(args, named) -> None:
    r = _run(*args)
    assert_one_line_error(r, named)


def test_a_policy_without_the_compass_is_one_line(tmp_path) -> None:
    assert_refuses_a_policy_without_the_compass(SCRIPT, tmp_path)
