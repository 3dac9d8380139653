"""scripts/border_at_end.py replays mjcov-eval's episodes and measures the border left."""

import json
from functools import partial

import pytest

from mjcov.evaluate import run_episode

from episode_scripts import assert_one_line_error, run_script

_run = partial(run_script, "border_at_end.py")


def test_same_episode_as_mjcov_eval_and_a_border_left() -> None:
    r = _run("boustrophedon", "--seeds", "3", "--grid-size", "16", "--workers", "1")
    assert r.returncode == 0, r.stderr
    row = json.loads(r.stdout.splitlines()[0])
    assert row["episodes"] == 1
    assert row["coverage"] == run_episode("boustrophedon", 16, 3)["coverage"]
    assert row["coverage"] < 1.0 and row["border_m"] > 0.0 and row["uncovered_m2"] > 0.0


@pytest.mark.parametrize("args, named", [
    (("boustrophedon", "--seeds", "5-1"), "5-1"),
    (("boustrophedon", "--grid-size", "0"), "grid_size=0"),
    (("nosuch", "--seeds", "1"), "nosuch"),
    (("td3:/nonexistent.pt", "--seeds", "1", "--workers", "2"), "/nonexistent.pt"),
])
def test_bad_input_is_one_line(args, named) -> None:
    r = _run(*args)
    assert_one_line_error(r, named)
