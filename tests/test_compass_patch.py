"""compass_patch: the compasses pass over slivers of open floor for patches worth driving
to (mjcov.observation.compass_targets, route.plan's targets, the env)."""

import math

import numpy as np
import pytest

from mjcov import route
from mjcov.config import POLICY_ARGS
from mjcov.env import CoverageEnv
from mjcov.observation import compass_targets, neighbourhood_counts

MAPS = {"map_size": 6, "map_scales": (1, 2, 4, 8, 16)}


def test_neighbourhood_counts_by_hand():
    cells = np.zeros((4, 5), bool)
    cells[1, 1:4] = True  # a sliver three cells long
    cells[3, 0] = True  # a lone cell in the corner
    assert neighbourhood_counts(cells).tolist() == [[1, 2, 3, 2, 1],
                                                    [1, 2, 3, 2, 1],
                                                    [2, 3, 3, 2, 1],
                                                    [1, 1, 0, 0, 0]]


def test_targets_keep_the_patches_while_there_are_any():
    cells = np.zeros((6, 6), bool)
    cells[0, :] = True  # a sliver along the edge: at most 3 open in any 3 x 3
    cells[3:5, 2:5] = True  # a 2 x 3 patch: 4 to 6 open around its cells
    patch = np.zeros((6, 6), bool)
    patch[3:5, 3] = True  # its middle column has 6; the others 4
    assert (compass_targets(cells, 5) == patch).all()
    assert (compass_targets(cells, 4) == (cells & (np.arange(6)[:, None] >= 3))).all()
    assert (compass_targets(cells, 7) == cells).all()  # no patch that big: any open cell
    assert compass_targets(cells, 0) is cells and compass_targets(cells, 1) is cells


def test_plan_routes_to_the_targets_past_a_nearer_open_cell():
    sensed = np.zeros((9, 9), bool)
    open_cells = np.zeros((9, 9), bool)
    open_cells[1, 4] = True  # one cell from the start
    open_cells[7, 4] = True  # five cells from it
    start = (2, 4)
    assert route.plan(sensed, open_cells, start, route.RouteCells(1, 2)).target == (1, 4)
    far = np.zeros((9, 9), bool)
    far[7, 4] = True
    r = route.plan(sensed, open_cells, start, route.RouteCells(1, 2), targets=far)
    assert (r.target, r.length, r.waypoint) == ((7, 4), 5, (4, 4))


def test_plan_falls_back_to_any_open_cell_when_the_targets_are_cut_off():
    sensed = np.zeros((9, 9), bool)
    sensed[5, :] = True  # a wall across the grid
    open_cells = np.zeros((9, 9), bool)
    open_cells[1, 4] = True  # reachable
    open_cells[7, 3:6] = open_cells[8, 3:6] = True  # a patch behind the wall
    targets = compass_targets(open_cells, 5)
    assert targets[7:, 3:6].any() and not targets[1, 4]
    cells = route.RouteCells(1, 2)
    assert route.plan(sensed, open_cells, (2, 4), cells, targets).target == (1, 4)
    open_cells[1, 4] = False  # now nothing open is reachable
    assert route.plan(sensed, open_cells, (2, 4), cells, compass_targets(open_cells, 5)) is None


def test_compass_patch_is_checked_and_travels_with_a_policy():
    with pytest.raises(ValueError, match=r"compass_patch=5 needs compass=True"):
        CoverageEnv(compass_patch=5, **MAPS)
    with pytest.raises(ValueError, match=r"compass_patch=10 is out of range: accepted \[0, 9\]"):
        CoverageEnv(compass=True, compass_patch=10, **MAPS)
    with pytest.raises(ValueError, match=r"compass_patch=2.5 must be an integer"):
        CoverageEnv(compass=True, compass_patch=2.5, **MAPS)
    assert "compass_patch" in POLICY_ARGS


@pytest.mark.parametrize("by_route", [False, True])
def test_the_env_compass_points_at_a_patch_while_one_is_open(by_route):
    """Along a random drive, whenever a patch of 5 is open the compass's target has 5 open
    around it; without compass_patch it often points at a sliver instead."""
    readings = {}
    for patch in (0, 5):
        env = CoverageEnv(compass=True, compass_route=by_route, compass_patch=patch, **MAPS)
        env.reset(seed=4)
        rng, c = np.random.default_rng(2), env.config.world.cell_size
        readings[patch] = []
        for _ in range(30):
            for action in [rng.uniform(-1, 1, 2)] * 8:
                env.step(action)
            open_cells = env.maps.open_grid()
            counts = neighbourhood_counts(open_cells)
            target, (x, y, _) = env.compass_target(by_route), env.pose
            if target is None or not (open_cells & (counts >= 5)).any():
                continue
            targets = compass_targets(open_cells, patch)
            if by_route:  # the reading is the route's; the waypoint lies on the way to its end
                sensed = env.maps.sensed_grid()
                assert target == route.offset(sensed, open_cells, c, x, y, env._route_cells,
                                              targets)
                goal = route.plan(sensed, open_cells, (int(x / c), int(y / c)),
                                  env._route_cells, targets).target
            else:
                goal = (int((x + target[0]) / c), int((y + target[1]) / c))
                assert math.hypot(*target[:2]) == pytest.approx(target[2])
            assert open_cells[goal]
            readings[patch].append(counts[goal])
    assert readings[5] and min(readings[5]) >= 5
    assert readings[0] and min(readings[0]) < 5  # the test can tell the two apart
