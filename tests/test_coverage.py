"""Coverage math on hand-computed cases."""

import numpy as np
import pytest

from mjcov.coverage import COVERAGE, OBSTACLES, CoverageGrid, MultiScaleMaps, footprint_cells


def test_footprint_cells_disc_at_a_cell_centre():
    # disc r = 0.15 at the centre of cell (5, 5), cells 0.1: the 3x3 block (corners at 0.141)
    cells = footprint_cells(0.55, 0.55, 0.15, 0.1, 20)
    assert sorted(cells) == sorted(i * 20 + j for i in (4, 5, 6) for j in (4, 5, 6))


def test_footprint_cells_disc_at_a_cell_corner():
    # at (0.5, 0.5): centres at distance 0.0707 (4 cells) and 0.158 (8 cells, > 0.15)
    cells = footprint_cells(0.5, 0.5, 0.15, 0.1, 20)
    assert sorted(cells) == sorted(i * 20 + j for i in (4, 5) for j in (4, 5))


def test_footprint_cells_clipped_at_the_grid_edge():
    cells = footprint_cells(0.05, 0.05, 0.15, 0.1, 20)
    assert sorted(cells) == [0, 1, 20, 21]


def test_coverage_overlap_and_visits_hand_computed():
    reachable = np.ones((4, 4), dtype=bool)
    reachable[3, 3] = False
    g = CoverageGrid(reachable)
    assert g.mark([0, 1]) == [0, 1] or sorted(g.mark([])) == []
    assert g.coverage == pytest.approx(2 / 15)
    g.mark([0, 1])               # standing still: no new visits
    assert g.swept == 2 and g.overlap == 0.0
    g.mark([1, 2])               # 2 enters (new); 1 stays under the footprint
    g.mark([0])                  # 0 re-enters: a revisit
    assert g.swept == 4 and g.unique == 3
    assert g.overlap == pytest.approx((4 - 3) / 3)
    assert g.visits[0] == 2 and g.visits[1] == 1 and g.visits[2] == 1
    g.mark([15])                 # not reachable: covered, but not in the rate
    assert g.coverage == pytest.approx(3 / 15)


def test_coverage_never_exceeds_one():
    g = CoverageGrid(np.ones((3, 3), dtype=bool))
    g.mark(list(range(9)))
    assert g.coverage == 1.0


def test_multiscale_levels_average_blocks():
    maps = MultiScaleMaps(grid_size=4, scales=(1, 2), crop=4, cell_size=0.1)
    maps.add(COVERAGE, [0, 1, 4])        # cells (0,0), (0,1), (1,0)
    pad = maps.pad
    assert maps.levels[0][COVERAGE, pad, pad] == 1.0
    assert maps.levels[1][COVERAGE, pad, pad] == pytest.approx(0.75)
    # outside the arena reads as obstacle, inside as 0
    assert maps.levels[0][OBSTACLES, pad - 1, pad] == 1.0
    assert maps.levels[0][OBSTACLES, pad, pad] == 0.0


def test_multiscale_partial_block_outside_counts_as_obstacle():
    maps = MultiScaleMaps(grid_size=3, scales=(2,), crop=4, cell_size=0.1)
    pad = maps.pad
    # block (1, 1) holds fine cell (2, 2) only: 3 of its 4 cells lie outside the arena
    assert maps.levels[0][OBSTACLES, pad + 1, pad + 1] == pytest.approx(0.75)
    assert maps.levels[0][OBSTACLES, pad, pad] == 0.0


def test_obstacle_hits_marked_once():
    maps = MultiScaleMaps(grid_size=4, scales=(2,), crop=4, cell_size=0.1)
    maps.add_obstacle_hits([5, 5])
    maps.add_obstacle_hits([5])
    assert maps.levels[0][OBSTACLES, maps.pad, maps.pad] == pytest.approx(0.25)
    assert maps.sensed_grid()[1, 1]


def test_crop_is_centred_on_the_robot():
    maps = MultiScaleMaps(grid_size=8, scales=(1,), crop=4, cell_size=0.1)
    maps.add(COVERAGE, [3 * 8 + 5])      # cell (3, 5)
    out = np.zeros((1, 2, 4, 4), np.float32)
    maps.crops(0.35, 0.55, out)     # robot in cell (3, 5): crop rows 1..4, cols 3..6
    assert out[0, COVERAGE].sum() == 1.0 and out[0, COVERAGE, 2, 2] == 1.0



def test_crops_are_the_level_slices_around_the_robot_anywhere():
    rng = np.random.default_rng(0)
    out = np.zeros((4, 2, 6, 6), np.float32)
    for cell in (0.1, 0.25):  # the geometry is the cell size's: each maps object its own
        maps = MultiScaleMaps(grid_size=20, scales=(1, 2, 4, 8), crop=6, cell_size=cell)
        for level in maps.levels:
            level[...] = rng.random(level.shape)
        for x, y in rng.uniform(-1.0, 20 * cell + 1.0, (300, 2)):  # past both clamps
            maps.crops(x, y, out)
            for k, (s, level) in enumerate(zip(maps.scales, maps.levels)):
                limit = level.shape[1] - 6
                i = min(max(int(x / (cell * s)) + maps.pad - 3, 0), limit)
                j = min(max(int(y / (cell * s)) + maps.pad - 3, 0), limit)
                np.testing.assert_array_equal(out[k], level[:, i:i + 6, j:j + 6])


def test_nearest_uncovered_hand_computed():
    reachable = np.ones((3, 3), dtype=bool)
    grid = CoverageGrid(reachable)
    assert grid.nearest_uncovered(0.5, 0.5, 1.0) == pytest.approx(0.0)  # its own cell is open
    grid.mark([0, 1, 3])  # cells (0,0), (0,1), (1,0)
    assert grid.nearest_uncovered(0.5, 0.5, 1.0) == pytest.approx(2**0.5)  # cell (1,1)
    assert grid.nearest_uncovered(0.05, 0.05, 0.1) == pytest.approx(0.1 * 2**0.5)  # units
    reachable[1, 1] = False
    grid = CoverageGrid(reachable)
    grid.mark([0, 1, 3])
    assert grid.nearest_uncovered(0.5, 0.5, 1.0) == pytest.approx(2.0)  # (0,2) or (2,0)
    grid.mark([k for k in range(9) if k != 4])  # all reachable cells covered
    assert grid.nearest_uncovered(0.5, 0.5, 1.0) == 0.0
