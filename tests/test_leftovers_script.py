"""scripts/leftovers.py: the floor a policy has left when it reaches a coverage level."""

import json
from functools import partial

import numpy as np
import pytest

from mjcov.evaluate import run_episode

from episode_scripts import assert_one_line_error, run_script  # first: puts scripts/ on the path
from leftovers import AtLevel, leftover_stats

_run = partial(run_script, "leftovers.py")


def test_leftover_stats_by_hand() -> None:
    # a 6 x 6 grid with one box cell at (2, 2); uncovered: a 1-cell piece at (0, 5) and
    # a 6-cell piece, rows 3-4 by columns 1-3
    occupancy = np.zeros((6, 6), bool)
    occupancy[2, 2] = True
    uncovered = np.zeros((6, 6), bool)
    uncovered[0, 5] = True  # 1 cell, at the grid's edge
    uncovered[3:5, 1:4] = True
    stats = leftover_stats(uncovered, occupancy, near_cells=1.0)
    # within 1 cell of the box (2, 2): (3, 2) only (4-neighbours and itself); of the edge:
    # (0, 5) and, in the piece, none (rows 3-4 and columns 1-3 are 1 away from no edge)
    assert stats["near_share"] == pytest.approx(2 / 7)
    assert stats["pieces"] == 2.0
    assert stats["small_share"] == pytest.approx(1.0)  # both under 10 cells
    assert stats["largest_share"] == pytest.approx(6 / 7)
    diag = leftover_stats(uncovered, occupancy, near_cells=1.5)  # diagonals count too
    assert diag["near_share"] == pytest.approx(4 / 7)  # + (3, 1) and (3, 3)
    assert leftover_stats(np.zeros((4, 4), bool), occupancy[:4, :4], 1.0) == {
        "near_share": 0.0, "pieces": 0.0, "small_share": 0.0, "largest_share": 0.0}


def test_rows_are_the_leftovers_at_the_level() -> None:
    r = _run("greedy", "--seeds", "3-4", "--grid-size", "16", "--level", "0.3",
             "--workers", "1")
    assert r.returncode == 0, r.stderr
    row = json.loads(r.stdout.splitlines()[0])
    assert row["spec"] == "greedy" and row["episodes"] == 2 and row["reached"] == 2
    expected = []
    for s in (3, 4):
        seen = AtLevel(0.3, 0.3)
        run_episode("greedy", 16, s, watch=seen)
        expected.append(seen.stats)
    for key in ("near_share", "pieces", "small_share", "largest_share", "at_step"):
        assert row[key] == pytest.approx(np.mean([e[key] for e in expected]))
    assert 0 < row["at_step"] < 1000 and 0.0 <= row["near_share"] <= 1.0
    assert "near %" in r.stdout.splitlines()[1]


@pytest.mark.parametrize("args, named", [
    (("greedy", "--level", "1.5"), "level=1.5"),
    (("greedy", "--near", "-1"), "near=-1"),
])
def test_bad_input_is_one_line(args, named) -> None:
    assert_one_line_error(_run(*args, "--grid-size", "16"), named)
