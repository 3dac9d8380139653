"""mjcov.route: routes around the sensed obstacles, and the route compass that reads them."""

import collections
import json
import math
import subprocess
import sys
from pathlib import Path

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


CELLS = route.RouteCells(clearance=1, ahead=5)
"""The default robot (radius 0.15 m) on the default 0.1 m cells."""


def _usable(sensed: np.ndarray, open_cells: np.ndarray, start: tuple[int, int],
            c: int) -> np.ndarray:
    """route.passable's rules written out cell by cell (RouteCells.clearance)."""
    n0, n1 = sensed.shape
    out = np.zeros(sensed.shape, bool)
    for i in range(n0):
        for j in range(n1):
            if abs(i - start[0]) <= c and abs(j - start[1]) <= c:
                out[i, j] = not sensed[i, j]
            elif open_cells[i, j]:
                out[i, j] = True
            else:
                edge = min(i, j, n0 - 1 - i, n1 - 1 - j) < c
                out[i, j] = not (edge or sensed[max(i - c, 0):i + c + 1,
                                                max(j - c, 0):j + c + 1].any())
    return out


def test_cells_for_the_default_robot_and_other_cell_sizes():
    assert route.cells_for(0.15, 0.1) == CELLS
    assert route.cells_for(0.15, 0.05) == (3, 10)
    assert route.cells_for(0.15, 0.3) == (0, 2)
    assert route.cells_for(0.18, 0.1).clearance == 1  # whole cells: the band may not overreach


def test_inflate_grows_a_cell_into_its_3x3_block_and_stops_at_the_edge():
    grid = np.zeros((5, 5), bool)
    grid[0, 0] = grid[3, 3] = True
    want = np.zeros((5, 5), bool)
    want[:2, :2] = True
    want[2:, 2:] = True
    np.testing.assert_array_equal(route.inflate(grid, 1), want)
    np.testing.assert_array_equal(route.inflate(grid, 0), grid)


def test_the_route_goes_around_a_wall_by_hand():
    """A wall in column 3, rows 2-6, of an 11 x 7 grid; its clearance band covers rows
    1-7, columns 2-4, and the edge band rows 0 and 10, columns 0 and 6. From (4, 1) to the
    open cell (4, 5): down to row 8, across, back up: 4 + 4 + 4 = 12 steps. Walking back,
    the route keeps nearest the start, so the waypoint 5 steps along is (8, 2)."""
    sensed = np.zeros((11, 7), bool)
    sensed[2:7, 3] = True
    open_cells = np.zeros((11, 7), bool)
    open_cells[4, 5] = True
    assert route.plan(sensed, open_cells, (4, 1), CELLS) == route.Route(
        waypoint=(8, 2), target=(4, 5), length=12, beyond=7)


def test_no_route_along_the_arena_edge():
    """The chassis centre cannot be in the edge band: a wall that leaves only row 0 free
    leaves no route; one row shorter, the route runs along row 1."""
    sensed = np.zeros((8, 8), bool)
    sensed[2:, 4] = True
    open_cells = np.zeros((8, 8), bool)
    open_cells[5, 6] = True
    assert route.plan(sensed, open_cells, (5, 1), CELLS) is None
    sensed[2, 4] = False
    got = route.plan(sensed, open_cells, (5, 1), CELLS)
    assert got is not None and got.length == 4 + 5 + 4


def test_no_route_through_a_closed_wall_and_none_needed_on_the_target():
    sensed = np.zeros((7, 7), bool)
    sensed[:, 3] = True
    open_cells = np.zeros((7, 7), bool)
    open_cells[3, 5] = True
    assert route.plan(sensed, open_cells, (3, 1), CELLS) is None
    assert route.plan(sensed, open_cells, (3, 5), CELLS) == route.Route((3, 5), (3, 5), 0, 0)


def test_a_robot_in_a_corner_can_leave_but_not_through_a_gap_in_a_face():
    """In the corner of an L of sensed cells the robot starts inside both bands: it can
    still leave. Beside a face with one cell the ring has not hit, the route goes round
    the box, not through the gap."""
    sensed = np.zeros((12, 12), bool)
    sensed[5, 3:10] = True
    sensed[0:6, 7] = True
    open_cells = np.zeros((12, 12), bool)
    open_cells[1, 1] = True
    assert route.plan(sensed, open_cells, (4, 6), CELLS) is not None
    face = np.zeros((16, 16), bool)
    face[5, 2:12] = True
    face[5, 7] = False
    beyond = np.zeros((16, 16), bool)
    beyond[12, 7] = True
    got = route.plan(face, beyond, (4, 7), CELLS)
    assert got is not None and got.length > 8 + 4  # round an end of the face, not through


def test_ties_go_to_the_straight_nearest_then_the_lowest_cell():
    sensed = np.zeros((11, 11), bool)
    open_cells = np.zeros((11, 11), bool)
    open_cells[5, 8] = open_cells[6, 7] = True  # both 3 steps; (6, 7) is nearer
    assert route.plan(sensed, open_cells, (5, 5), CELLS).target == (6, 7)
    open_cells[4, 7] = True  # as near as (6, 7): the lower cell wins
    assert route.plan(sensed, open_cells, (5, 5), CELLS).target == (4, 7)


def test_the_waypoint_keeps_near_the_straight_line():
    """In the open, 4 + 4 steps to (9, 9) from (5, 5): of the many shortest routes, the
    one walked back nearest the start reaches the waypoint 5 steps along at (8, 7) or
    (7, 8), the two cells on a shortest route nearest the diagonal."""
    open_cells = np.zeros((12, 12), bool)
    open_cells[9, 9] = True
    got = route.plan(np.zeros((12, 12), bool), open_cells, (5, 5), CELLS)
    assert got.waypoint in ((8, 7), (7, 8)) and got.beyond == 3


def test_routes_are_shortest_on_random_grids():
    """Against a plain breadth-first search through the usable cells written out by hand:
    the route length is the distance to the nearest reachable open cell, the target is one
    at that distance, and the waypoint lies on a shortest route, ``ahead`` steps from the
    start (or at the target). Thin grids and corner starts included."""
    rng = np.random.default_rng(0)
    checked = 0
    for trial in range(400):
        n0, n1 = (int(v) for v in rng.integers(1, 30, 2))
        sensed = rng.random((n0, n1)) < 0.06
        open_cells = (rng.random((n0, n1)) < 0.03) & ~sensed
        corner = trial % 4 == 0
        start = ((0 if rng.random() < 0.5 else n0 - 1, 0 if rng.random() < 0.5 else n1 - 1)
                 if corner else (int(rng.integers(n0)), int(rng.integers(n1))))
        cells = route.RouteCells(int(rng.integers(0, 3)), int(rng.integers(1, 8)))
        free = _usable(sensed, open_cells, start, cells.clearance)
        free[start] = True
        from_start = _bfs(free, start)
        reachable = open_cells & (from_start >= 0)
        got = route.plan(sensed, open_cells, start, cells)
        if not reachable.any():
            assert got is None
            continue
        checked += 1
        length = from_start[reachable].min()
        assert got.length == length and open_cells[got.target]
        assert from_start[got.target] == length
        ahead = min(cells.ahead, length)
        assert from_start[got.waypoint] == ahead
        assert _bfs(free, got.target)[got.waypoint] == length - ahead == got.beyond
    assert checked > 150


def test_plan_refuses_a_start_outside_the_grid():
    with pytest.raises(ValueError, match=r"start=\(3, 5\) lies outside the 4 x 5 grid"):
        route.plan(np.zeros((4, 5), bool), np.ones((4, 5), bool), (3, 5), CELLS)


def test_offset_reads_straight_at_a_near_target_in_the_open():
    """No obstacle and a single target within ``ahead`` steps: the route compass reads
    what the straight compass reads, the offset to the target's centre and its distance."""
    sensed = np.zeros((20, 20), bool)
    open_cells = np.zeros((20, 20), bool)
    open_cells[7, 9] = True
    dx, dy, d = route.offset(sensed, open_cells, 0.1, 0.52, 0.71, CELLS)
    assert (dx, dy) == pytest.approx((0.75 - 0.52, 0.95 - 0.71))
    assert d == pytest.approx(math.hypot(dx, dy))
    assert route.offset(sensed, np.zeros((20, 20), bool), 0.1, 0.5, 0.5, CELLS) is None
    open_cells[0, 2] = True  # from outside the arena: planned from the nearest cell
    dx, dy, d = route.offset(sensed, open_cells, 0.1, -0.3, 0.05, CELLS)
    assert (dx, dy) == pytest.approx((0.05 + 0.3, 0.25 - 0.05))


def test_offset_adds_the_route_beyond_the_waypoint():
    sensed = np.zeros((11, 7), bool)
    sensed[2:7, 3] = True
    open_cells = np.zeros((11, 7), bool)
    open_cells[4, 5] = True
    dx, dy, d = route.offset(sensed, open_cells, 0.1, 0.45, 0.15, CELLS)  # in cell (4, 1)
    assert (dx, dy) == pytest.approx((0.85 - 0.45, 0.25 - 0.15))  # waypoint (8, 2)
    assert d == pytest.approx(math.hypot(dx, dy) + 7 * 0.1)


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
        want = route.offset(env.maps.sensed_grid(), env.maps.open_grid(),
                            env.config.world.cell_size, x, y, CELLS)
        if want is None:
            assert obs[a:b].tolist() == [0.0, 0.0, 0.0, 0.0]
            continue
        sin_b, cos_b, dist, flag = obs[a:b].tolist()
        bearing = math.atan2(want[1], want[0]) - yaw
        assert (sin_b, cos_b, flag) == pytest.approx((math.sin(bearing), math.cos(bearing), 1))
        assert dist == pytest.approx(want[2] / (want[2] + env.config.max_range), abs=1e-6)


def test_bench_route_prints_a_row_per_case_and_refuses_a_bad_grid():
    script = Path(__file__).resolve().parents[1] / "scripts" / "bench_route.py"
    r = subprocess.run([sys.executable, str(script), "--grids", "16", "--reps", "1",
                        "--calls", "1"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    rows = json.loads(r.stdout.splitlines()[-1])["rows"]
    assert [(row["grid"], row["case"]) for row in rows] == [(16, "random"), (16, "far")]
    assert rows[1]["route_steps"] > 2 * (16 - 4) - 2 and all(row["route_us"] > 0 for row in rows)
    r = subprocess.run([sys.executable, str(script), "--grids", "5"], capture_output=True,
                       text=True)
    assert r.returncode == 2 and "grid_size=5" in r.stderr and "Traceback" not in r.stderr
