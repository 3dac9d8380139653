"""mjcov.route: routes around the sensed obstacles, and the route compass that reads them."""

import collections
import math

import numpy as np
import pytest

from mjcov import route
from mjcov.env import CoverageEnv

MAPS = {"map_size": 6, "map_scales": (1, 2, 4, 8, 16)}


def _bfs(free: np.ndarray, source: tuple[int, int]) -> np.ndarray:
    """Steps from ``source`` to every cell through ``free`` (4-connected; -1: unreached)."""
    dist = np.full(free.shape, -1)
    dist[source] = 0
    queue = collections.deque([source])
    while queue:
        i, j = queue.popleft()
        for a, b in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)):
            if 0 <= a < free.shape[0] and 0 <= b < free.shape[1] and free[a, b] \
                    and dist[a, b] < 0:
                dist[a, b] = dist[i, j] + 1
                queue.append((a, b))
    return dist


def test_inflate_grows_a_cell_into_its_3x3_block_and_stops_at_the_edge():
    grid = np.zeros((5, 5), bool)
    grid[0, 0] = grid[3, 3] = True
    want = np.zeros((5, 5), bool)
    want[:2, :2] = True
    want[2:, 2:] = True
    np.testing.assert_array_equal(route.inflate(grid), want)


def test_the_route_goes_around_a_wall_by_hand():
    """A wall in column 3, rows 1-5, of a 9 x 7 grid; its clearance band covers rows 0-6,
    columns 2-4. From (3, 0) to the open cell (3, 6): down to row 7, across, back up:
    4 + 6 + 4 = 14 steps. Walking back, the route keeps nearest the start, so the
    waypoint 5 steps along is (7, 1)."""
    sensed = np.zeros((9, 7), bool)
    sensed[1:6, 3] = True
    open_cells = np.zeros((9, 7), bool)
    open_cells[3, 6] = True
    assert route.plan(sensed, open_cells, (3, 0)) == route.Route(
        waypoint=(7, 1), target=(3, 6), length=14, beyond=9)


def test_no_route_through_a_closed_wall_and_none_needed_on_the_target():
    sensed = np.zeros((7, 7), bool)
    sensed[:, 3] = True
    open_cells = np.zeros((7, 7), bool)
    open_cells[3, 6] = True
    assert route.plan(sensed, open_cells, (3, 0)) is None
    assert route.plan(sensed, open_cells, (3, 6)) == route.Route((3, 6), (3, 6), 0, 0)


def test_the_robot_pressed_against_a_box_can_still_leave():
    """The robot's cell lies in the clearance band of the box beside it: the band does not
    hold it there (START_SLACK)."""
    sensed = np.zeros((12, 12), bool)
    sensed[5, 5:8] = True
    open_cells = np.zeros((12, 12), bool)
    open_cells[11, 11] = True
    got = route.plan(sensed, open_cells, (4, 6))
    assert got is not None and got.target == (11, 11)


def test_routes_are_shortest_on_random_grids():
    """Against a plain breadth-first search: the route length is the distance to the
    nearest reachable open cell, the target is one at that distance, and the waypoint lies
    on a shortest route, AHEAD_CELLS from the start (or at the target)."""
    rng = np.random.default_rng(0)
    checked = 0
    for _ in range(300):
        n0, n1 = rng.integers(4, 30, 2)
        sensed = rng.random((n0, n1)) < 0.06
        open_cells = (rng.random((n0, n1)) < 0.02) & ~sensed
        start = (int(rng.integers(n0)), int(rng.integers(n1)))
        free = route.passable(sensed, open_cells, start)
        free[start] = True
        from_start = _bfs(free, start)
        reachable = open_cells & (from_start >= 0)
        got = route.plan(sensed, open_cells, start)
        if not reachable.any():
            assert got is None
            continue
        checked += 1
        length = from_start[reachable].min()
        assert got.length == length and open_cells[got.target]
        assert from_start[got.target] == length
        ahead = min(route.AHEAD_CELLS, length)
        assert from_start[got.waypoint] == ahead
        assert _bfs(free, got.target)[got.waypoint] == length - ahead == got.beyond
    assert checked > 150


def test_offset_reads_straight_at_a_near_target_in_the_open():
    """No obstacle and a target within AHEAD_CELLS: the route compass reads what the
    straight compass reads, the offset to the target's centre and its distance."""
    sensed = np.zeros((20, 20), bool)
    open_cells = np.zeros((20, 20), bool)
    open_cells[7, 9] = True
    dx, dy, d = route.offset(sensed, open_cells, 0.1, 0.52, 0.71)
    assert (dx, dy) == pytest.approx((0.75 - 0.52, 0.95 - 0.71))
    assert d == pytest.approx(math.hypot(dx, dy))
    assert route.offset(sensed, np.zeros((20, 20), bool), 0.1, 0.5, 0.5) is None


def test_offset_adds_the_route_beyond_the_waypoint():
    sensed = np.zeros((9, 7), bool)
    sensed[1:6, 3] = True
    open_cells = np.zeros((9, 7), bool)
    open_cells[3, 6] = True
    dx, dy, d = route.offset(sensed, open_cells, 0.1, 0.35, 0.05)  # in cell (3, 0)
    assert (dx, dy) == pytest.approx((0.75 - 0.35, 0.15 - 0.05))  # waypoint (7, 1)
    assert d == pytest.approx(math.hypot(dx, dy) + 9 * 0.1)


def test_compass_route_needs_the_compass():
    with pytest.raises(ValueError, match="compass_route=True needs compass=True"):
        CoverageEnv(compass_route=True, **MAPS)
    with pytest.raises(ValueError, match="compass_route=1 must be True or False"):
        CoverageEnv(compass=True, compass_route=1, **MAPS)


def test_the_env_compass_reads_the_route():
    """Same layout as the straight compass; each reading is the waypoint's bearing from
    the heading and the route length squashed as the straight compass's distance."""
    env = CoverageEnv(compass=True, compass_route=True, **MAPS)
    assert env.obs_layout == CoverageEnv(compass=True, **MAPS).obs_layout
    env.reset(seed=3)
    a, b, _ = env.obs_layout["compass"]
    rng = np.random.default_rng(1)
    for _ in range(40):
        for action in [rng.uniform(-1, 1, 2)] * 10:
            obs = env.step(action)[0]
        x, y, yaw = env._pose
        want = route.offset(env.maps.sensed_grid(), env.maps.open_grid(), 0.1, x, y)
        if want is None:
            assert obs[a:b].tolist() == [0.0, 0.0, 0.0, 0.0]
            continue
        sin_b, cos_b, dist, flag = obs[a:b].tolist()
        bearing = math.atan2(want[1], want[0]) - yaw
        assert (sin_b, cos_b, flag) == pytest.approx((math.sin(bearing), math.cos(bearing), 1))
        assert dist == pytest.approx(want[2] / (want[2] + env.config.max_range), abs=1e-6)
