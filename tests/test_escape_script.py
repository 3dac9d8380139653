"""scripts/escape.py: short episodes from a start beside an obstacle."""

import json
from functools import partial

import pytest

from mjcov.evaluate import run_episode

from episode_scripts import assert_one_line_error, run_script  # first: puts scripts/ on the path

_run = partial(run_script, "escape.py")


def test_episodes_start_beside_an_obstacle_and_stop_at_steps() -> None:
    r = _run("greedy", "random", "--seeds", "3-4", "--grid-size", "16", "--steps", "30",
             "--workers", "1")
    assert r.returncode == 0, r.stderr
    rows = [json.loads(line) for line in r.stdout.splitlines()[:2]]
    assert [row["spec"] for row in rows] == ["greedy", "random"]
    beside = [run_episode("greedy", 16, s, max_steps=30,
                          env_kwargs={"start_beside_obstacle": 1.0}) for s in (3, 4)]
    plain = [run_episode("greedy", 16, s, max_steps=30) for s in (3, 4)]
    assert rows[0]["steps"] == 30 and rows[0]["episodes"] == 2
    assert rows[0]["coverage"] == pytest.approx(sum(e["coverage"] for e in beside) / 2)
    assert rows[0]["coverage"] != pytest.approx(sum(e["coverage"] for e in plain) / 2)
    for row in rows:
        assert 0 <= row["contact_steps"] <= 30 and 0.0 <= row["away_m"] <= 30 * 0.1
    assert "touching" in r.stdout.splitlines()[2]


@pytest.mark.parametrize("args, named", [
    (("greedy", "--steps", "0"), "steps=0"),
    (("greedy", "--seeds", "5-1"), "5-1"),
])
def test_bad_input_is_one_line(args, named) -> None:
    assert_one_line_error(_run(*args, "--grid-size", "16"), named)
