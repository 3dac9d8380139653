"""scripts/noisy_actions.py: mjcov-eval's episodes with seeded noise on the actions."""

import json
from functools import partial

import numpy as np
import pytest

from mjcov.evaluate import run_episode

from episode_scripts import assert_one_line_error, run_script  # first: puts scripts/ on the path
import noisy_actions
from _episodes import json_line

_run = partial(run_script, "noisy_actions.py")


def test_noise_is_seeded_and_clipped_to_the_action_box() -> None:
    a, b = noisy_actions.Noise(0.3, 7), noisy_actions.Noise(0.3, 7)
    first = [a(np.array([0.5, -0.5])) for _ in range(50)]
    assert all(np.array_equal(x, b(np.array([0.5, -0.5]))) for x in first)
    assert np.std([x[0] for x in first]) == pytest.approx(0.3, rel=0.4)
    assert np.all(noisy_actions.Noise(2.0, 1)(np.ones((200, 2))) <= 1.0)
    assert np.all(noisy_actions.Noise(2.0, 1)(-np.ones((200, 2))) >= -1.0)


def test_json_lines_write_nothing_to_average_as_null() -> None:
    """A NaN (a mean over no steps) is not JSON; the scripts write it as null."""
    line = json_line({"spec": "greedy", "apart_late": float("nan"), "episodes": 2})
    assert json.loads(line) == {"spec": "greedy", "apart_late": None, "episodes": 2}
    assert "NaN" not in line


def test_sigma_zero_is_mjcov_evals_episode_and_noise_changes_it() -> None:
    r = _run("greedy", "--seeds", "3", "--grid-size", "16", "--sigmas", "0", "0.3",
             "--workers", "1")
    assert r.returncode == 0, r.stderr
    rows = [json.loads(line) for line in r.stdout.splitlines()[:2]]
    plain = run_episode("greedy", 16, 3)
    assert rows[0]["sigma"] == 0.0 and rows[0]["coverage"] == plain["coverage"]
    assert rows[0]["stopped_steps"] == plain["stopped_steps"]
    assert rows[1]["sigma"] == 0.3 and rows[1]["path_length_m"] != plain["path_length_m"]


@pytest.mark.parametrize("args, named", [
    (("greedy", "--sigmas", "3"), "sigma=3.0"),
    (("greedy", "--sigmas", "-0.1"), "sigma=-0.1"),
    (("greedy", "--seeds", "5-1"), "5-1"),
    (("nosuch", "--seeds", "1"), "nosuch"),
])
def test_bad_input_is_one_line(args, named) -> None:
    r = _run(*args)
    assert_one_line_error(r, named)
