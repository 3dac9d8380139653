"""Unit tests of the classical planners (mjcov.policies) on small hand-made grids and on a
tiny pure-numpy kinematic simulator: a disc that drives straight at the waypoints, covers
the cells under it and senses boxes with a ring of rays."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mjcov.planned import FREE_MARGIN, FreeSpaceMap
from mjcov.policies import KNOWN_MAP_PLANNERS, PLANNER_NAMES, MapView, make_planner
from mjcov.policies.aco import ACOPlanner
from mjcov.policies.astar import astar, distances, nearest
from mjcov.policies.geometry import ROBOT_RADIUS, path_length
from mjcov.policies.grid import ToolGrid, tool_block_size
from mjcov.policies.tour import route_targets

CELL = 0.1
"""Fine cell side in metres, as the env's default."""
SENSE_RANGE = 2.0
"""Range of the simulated rangefinders in metres."""
RAYS = 90
"""Rays in the simulated ring."""
STEP = 0.05
"""Metres the simulated disc moves per control step (0.5 m/s at 0.1 s)."""
HIT_NUDGE = 1e-4
"""Metres a ray hit is pushed into the obstacle before its cell is marked."""
RAY_OFFSET = 1e-3
"""Radians the ring is turned by, so that no ray is exactly axis-aligned."""
MAP_SEEDS = (0, 1, 2)
"""Seeds of the random 40 x 40 maps the planners are driven on."""
MAX_BOX_TRIES = 200
"""Rejected box placements per box before a map gets fewer boxes."""


# ---- the tiny simulator ---------------------------------------------------------------
def random_boxes(seed: int, n: int = 40, count: int = 4) -> np.ndarray:
    """(count, 4) boxes x0, x1, y0, y1 in metres, 0.2-0.6 m, 0.5 m from walls and each other."""
    rng = np.random.default_rng(seed)
    side, gap, boxes = n * CELL, 2 * ROBOT_RADIUS + 2 * CELL, []
    for _ in range(MAX_BOX_TRIES * count):
        if len(boxes) == count:
            break
        w, h = rng.uniform(0.2, 0.6, 2)
        x0, y0 = rng.uniform(gap, side - gap - w), rng.uniform(gap, side - gap - h)
        b = (x0, x0 + w, y0, y0 + h)
        if all(max(o[0] - b[1], b[0] - o[1], o[2] - b[3], b[2] - o[3]) >= gap for o in boxes):
            boxes.append(b)
    return np.array(boxes)


def ray_box(origin: np.ndarray, d: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """(R,) distance along each ray (unit directions d, (R, 2)) to the first box; inf if none."""
    if len(boxes) == 0:
        return np.full(d.shape[0], np.inf)
    tx = (boxes[None, :, 0:2] - origin[0]) / d[:, None, :1]
    ty = (boxes[None, :, 2:4] - origin[1]) / d[:, None, 1:]
    t0 = np.maximum(tx.min(axis=2), ty.min(axis=2))
    t1 = np.minimum(tx.max(axis=2), ty.max(axis=2))
    return np.where((t1 >= np.maximum(t0, 0)), np.maximum(t0, 0), np.inf).min(axis=1)


def box_gap(boxes: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Distance from points (x, y) to the nearest box (0 inside), shape of x."""
    if len(boxes) == 0:
        return np.full(np.shape(x), np.inf)
    x, y = np.asarray(x)[..., None], np.asarray(y)[..., None]
    dx = np.maximum(np.maximum(boxes[:, 0] - x, x - boxes[:, 1]), 0)
    dy = np.maximum(np.maximum(boxes[:, 2] - y, y - boxes[:, 3]), 0)
    return np.hypot(dx, dy).min(axis=-1)


class World:
    """Boxes, the grids derived from them (as mjcov.worldgen does) and the robot's maps."""

    def __init__(self, boxes: np.ndarray, n: int = 40, seed: int = 0) -> None:
        self.boxes, self.n, self.side = boxes, n, n * CELL
        c = (np.arange(n) + 0.5) * CELL
        cx, cy = np.meshgrid(c, c, indexing="ij")
        self.occupancy = box_gap(boxes, cx, cy) == 0
        wall = np.minimum(np.minimum(cx, self.side - cx), np.minimum(cy, self.side - cy))
        cfree = (box_gap(boxes, cx, cy) >= ROBOT_RADIUS) & (wall >= ROBOT_RADIUS - 1e-9)
        ok = np.flatnonzero(cfree & (box_gap(boxes, cx, cy) >= ROBOT_RADIUS + 0.02))
        k = int(np.random.default_rng(seed).choice(ok))
        self.pos = np.array([cx.flat[k], cy.flat[k]])
        self.reachable = _dilate(_component(cfree, k), ROBOT_RADIUS / CELL)
        self.covered = np.zeros((n, n), dtype=bool)
        self.sensed = np.zeros((n, n), dtype=bool)
        self.known_free = np.zeros((n, n), dtype=bool)
        self.centres = np.stack((cx, cy), axis=-1)
        self.collisions = 0
        self.cover()
        self.sense()

    def collides(self, p: np.ndarray) -> bool:
        """True when the disc at p overlaps a wall or a box."""
        wall = min(p[0], self.side - p[0], p[1], self.side - p[1])
        return wall < ROBOT_RADIUS or float(box_gap(self.boxes, p[0], p[1])) < ROBOT_RADIUS

    def cover(self) -> None:
        """Mark the cells whose centre lies under the disc."""
        i0, j0 = np.maximum(((self.pos - ROBOT_RADIUS) // CELL).astype(int), 0)
        i1, j1 = ((self.pos + ROBOT_RADIUS) // CELL).astype(int) + 1
        d2 = ((self.centres[i0:i1, j0:j1] - self.pos) ** 2).sum(axis=-1)
        self.covered[i0:i1, j0:j1] |= d2 <= ROBOT_RADIUS ** 2

    def sense(self) -> None:
        """Cast the ring: mark the cell of each box hit, and the free cells before it."""
        ang = np.linspace(0, 2 * np.pi, RAYS, endpoint=False) + RAY_OFFSET
        d = np.stack((np.cos(ang), np.sin(ang)), axis=1)
        hit = np.minimum(ray_box(self.pos, d, self.boxes), SENSE_RANGE)
        wall = np.where(d > 0, (self.side - self.pos) / d, -self.pos / d).min(axis=1)
        t = np.arange(0.0, SENSE_RANGE, CELL / 2)
        seen = t[None, :] < np.minimum(hit, wall)[:, None]
        px = self.pos[0] + d[:, :1] * t
        py = self.pos[1] + d[:, 1:] * t
        self.known_free[(px[seen] // CELL).astype(int), (py[seen] // CELL).astype(int)] = True
        box = hit < np.minimum(SENSE_RANGE, wall)
        h = self.pos + (hit[box] + HIT_NUDGE)[:, None] * d[box]
        self.sensed[(h[:, 0] // CELL).astype(int), (h[:, 1] // CELL).astype(int)] = True
        self.known_free &= ~self.sensed

    def view(self, known: bool) -> MapView:
        """What the planner is given (copies, so a planner cannot alter the world)."""
        return MapView(self.covered.copy(), self.sensed.copy(), self.known_free.copy(),
                       float(self.pos[0]), float(self.pos[1]), 0.0, CELL,
                       self.occupancy.copy() if known else None)

    def coverage(self) -> float:
        """Covered fraction of the reachable free area."""
        return float((self.covered & self.reachable).sum() / self.reachable.sum())


def _component(mask: np.ndarray, start: int) -> np.ndarray:
    """4-connected component of flat cell ``start`` in ``mask``."""
    n = mask.shape[0]
    out = np.zeros(mask.size, dtype=bool)
    out[start], todo, flat = True, [start], mask.ravel()
    while todo:
        u = todo.pop()
        i, j = divmod(u, n)
        for v, ok in ((u + n, i + 1 < n), (u - n, i > 0), (u + 1, j + 1 < n), (u - 1, j > 0)):
            if ok and flat[v] and not out[v]:
                out[v] = True
                todo.append(v)
    return out.reshape(mask.shape)


def _dilate(mask: np.ndarray, radius_cells: float) -> np.ndarray:
    """Cells whose centre lies within ``radius_cells`` of a True cell's centre."""
    out, r, n = mask.copy(), int(radius_cells), mask.shape[0]
    for dx in range(-r, r + 1):
        for dy in range(-r, r + 1):
            if dx * dx + dy * dy <= radius_cells ** 2 + 1e-9:
                out[max(dx, 0):n + min(dx, 0), max(dy, 0):n + min(dy, 0)] |= \
                    mask[max(-dx, 0):n + min(-dx, 0), max(-dy, 0):n + min(-dy, 0)]
    return out


def drive(name: str, world: World, max_steps: int = 6000, seed: int = 0) -> dict:
    """Run planner ``name`` in ``world`` until it returns None; report what happened."""
    planner = make_planner(name, seed=seed)
    known = name in KNOWN_MAP_PLANNERS
    planner.reset(world.view(known))
    waypoints, length, last = 0, 0.0, None
    for _ in range(max_steps):
        wp = planner.next_waypoint(world.view(known))
        if wp is None:
            break
        waypoints += wp != last
        last = wp
        delta = np.array(wp) - world.pos
        dist = float(np.hypot(*delta))
        nxt = world.pos + delta * min(1.0, STEP / dist) if dist > 0 else world.pos
        if world.collides(nxt):
            world.collisions += 1
        else:
            length += float(np.hypot(*(nxt - world.pos)))
            world.pos = nxt
        world.cover()
        world.sense()
    return {"coverage": world.coverage(), "waypoints": waypoints, "length": length,
            "collisions": world.collisions, "done": wp is None}


def _empty_view(n: int, cell: float, x: float, y: float,
                occupancy: np.ndarray | None = None) -> MapView:
    z = np.zeros((n, n), dtype=bool)
    return MapView(z, z, z, x, y, 0.0, cell, occupancy)


def _six_by_six() -> tuple[np.ndarray, int]:
    """18 x 18 fine cells of 0.1 m = 6 x 6 tool cells; tool cell (2, 3) is a box."""
    occ = np.zeros((18, 18), dtype=bool)
    occ[6:9, 9:12] = True
    return occ, 2 * 6 + 3


def _step_costs(grid: ToolGrid, nodes: list[int]) -> float:
    """Path cost in tool widths (1 straight, sqrt 2 diagonal), checking each step is an edge."""
    total = 0.0
    for a, b in zip(nodes, nodes[1:]):
        da, db = divmod(a, grid.m), divmod(b, grid.m)
        d = (abs(da[0] - db[0]), abs(da[1] - db[1]))
        assert max(d) == 1, f"{da} -> {db} is not a grid step"
        total += math.sqrt(2) if d == (1, 1) else 1.0
    return total


# ---- tests ----------------------------------------------------------------------------
def test_make_planner_builds_each_and_rejects_unknown_names() -> None:
    for name in PLANNER_NAMES:
        planner = make_planner(name, seed=1)
        assert planner.name == name
        assert planner.known_map == (name in ("aco", "ga", "oracle"))
    with pytest.raises(ValueError) as err:
        make_planner("dijkstra")
    assert "dijkstra" in str(err.value)
    assert all(name in str(err.value) for name in PLANNER_NAMES)


def test_tool_block_size_is_about_a_footprint_and_covers_its_corners() -> None:
    assert tool_block_size(0.1) == 3
    assert tool_block_size(0.3) == 1
    for cell in (0.02, 0.05, 0.1, 0.15, 0.3):
        k = tool_block_size(cell)
        assert math.sqrt(2) * (k - 1) / 2 * cell <= ROBOT_RADIUS  # corners under the disc
        assert k * cell <= 2 * ROBOT_RADIUS + 1e-9


def test_tool_grid_on_a_six_by_six_grid_with_one_box() -> None:
    occ, box = _six_by_six()
    g = ToolGrid(18, CELL, ROBOT_RADIUS + 0.01, ROBOT_RADIUS + 0.01)
    g.set_obstacles(occ)
    assert g.m == 6 and g.k == 3
    assert not g.free[box] and g.free.sum() == 35
    assert g.checker.fits(g.wp[g.free]).all()
    inner = g.node_at(1.05, 0.45)  # away from walls and the box: the block's centre
    assert g.at_nominal[inner] and np.allclose(g.wp[inner], (1.05, 0.45))
    assert not g.at_nominal[g.node_at(0.45, 1.05)]  # beside the box: shifted off it
    assert np.isfinite(distances(g, inner)[g.free]).all()


def test_astar_gives_hand_computed_shortest_lengths() -> None:
    """6 x 6 cells of 0.4 m (tool cell = cell, every centre fits): a wall at x = 2 with a
    gap at the top; the shortest paths must go through the gap without cutting corners."""
    occ = np.zeros((6, 6), dtype=bool)
    occ[2, :5] = True
    g = ToolGrid(6, 0.4, ROBOT_RADIUS + 0.01, ROBOT_RADIUS + 0.01)
    g.set_obstacles(occ)
    assert g.k == 1 and g.at_nominal.sum() == 31
    start, goal, gap = 0 * 6 + 0, 4 * 6 + 0, 2 * 6 + 5
    four = astar(g, start, goal, diagonal=False)
    assert _step_costs(g, four) == pytest.approx(14.0) and gap in four
    eight = astar(g, start, goal)
    assert _step_costs(g, eight) == pytest.approx(10 + 2 * math.sqrt(2)) and gap in eight
    assert distances(g, start)[goal] == pytest.approx(10 + 2 * math.sqrt(2))
    near = nearest(g, start, lambda u: u in (goal, 1 * 6 + 3))
    assert near[-1] == 1 * 6 + 3 and _step_costs(g, near) == pytest.approx(2 + math.sqrt(2))
    occ[2, 5] = True
    g.set_obstacles(occ)
    assert astar(g, start, goal) is None
    assert not np.isfinite(distances(g, start)[goal])


@pytest.mark.parametrize("name", KNOWN_MAP_PLANNERS)
def test_known_map_tours_visit_every_free_tool_cell(name: str) -> None:
    occ, box = _six_by_six()
    planner = make_planner(name, seed=0)
    planner.reset(_empty_view(18, CELL, 0.45, 0.45, occ))
    g = planner.grid
    visits = [t.node for t in planner.tour_targets]
    assert set(visits) == set(np.flatnonzero(g.free).tolist()) and box not in visits
    prev = planner.node
    for t in planner.tour_targets:  # every leg is an edge, or an A* route made of edges
        _step_costs(g, t.route if t.route else [prev, t.node])
        prev = t.node


def test_disc_checker_walls_boxes_and_corners() -> None:
    g = ToolGrid(10, CELL, 0.16, 0.16)
    occ = np.zeros((10, 10), dtype=bool)
    occ[5, 5] = True  # the square [0.5, 0.6] x [0.5, 0.6]
    g.set_obstacles(occ)
    fits = g.checker.fits(np.array([(0.165, 0.3), (0.155, 0.3), (0.335, 0.55), (0.345, 0.55)]))
    assert fits.tolist() == [True, False, True, False]
    assert g.checker.segment_clear((0.3, 0.3), (0.3, 0.8))
    assert not g.checker.segment_clear((0.3, 0.3), (0.8, 0.8))  # through the box
    assert not g.checker.segment_clear((0.3, 0.75), (0.75, 0.3))  # grazes its corner
    assert path_length([(0, 0), (3, 4), (3, 5)]) == pytest.approx(6.0)


def test_backtracking_points_are_the_corners_of_the_uncovered_region() -> None:
    from mjcov.policies.boustrophedon import backtracking_points
    g = ToolGrid(15, CELL, 0.16, 0.16)  # 5 x 5 free tool cells
    g.set_obstacles(np.zeros((15, 15), dtype=bool))
    for covered, corners in (([0, 1, 2, 3, 4], [0, 4]),         # west column: s1 terms
                             ([20, 21, 22, 23, 24], [20, 24]),  # east column: s5 terms
                             ([4, 9, 14, 19, 24], [4, 24])):    # top row: s7 terms
        todo = np.ones(25, dtype=bool)
        todo[covered] = False
        assert np.flatnonzero(backtracking_points(g, todo)).tolist() == corners


def test_spiral_stc_walk_visits_each_cell_once_along_edges() -> None:
    from mjcov.policies.spiral import SpiralPlanner
    planner = SpiralPlanner()
    planner.reset(_empty_view(12, CELL, 0.45, 0.45))  # 4 x 4 tool cells, 2 x 2 mega-cells
    cells = []
    while planner._extend(_empty_view(12, CELL, 0.45, 0.45)):
        cells.extend(t.node for t in planner.targets)
        planner.targets.clear()
    assert sorted(cells) == list(range(16))
    _step_costs(planner.grid, cells)
    assert all(abs(a // 4 - b // 4) + abs(a % 4 - b % 4) == 1 for a, b in zip(cells, cells[1:]))


@pytest.mark.parametrize("name", ("aco", "ga"))
def test_aco_ga_beat_a_row_order_tour_and_are_deterministic(name: str) -> None:
    world = World(random_boxes(0), seed=0)
    view = world.view(known=True)
    tours = []
    for _ in range(2):
        planner = make_planner(name, seed=7)
        planner.reset(view)
        tours.append(planner.planned_points(tuple(world.pos)))
    assert tours[0] == tours[1]
    g, start = planner.grid, planner.node
    cells = [t.node for t in planner.tour_targets]
    rows = sorted(cells, key=lambda n: (n % g.m, n // g.m))  # row by row, west to east
    naive = ACOPlanner()
    naive.grid, naive.tour_targets = g, route_targets(g, start, rows)
    assert path_length(tours[0]) <= path_length(naive.planned_points(tuple(world.pos)))


@pytest.mark.parametrize("seed", MAP_SEEDS)
@pytest.mark.parametrize("name", PLANNER_NAMES)
def test_planners_cover_random_maps(name: str, seed: int) -> None:
    world = World(random_boxes(seed), seed=seed)
    result = drive(name, world)
    assert result["done"], result
    assert result["coverage"] >= 0.99, result
    assert result["collisions"] == 0, result
    assert result["waypoints"] <= 3 * (40 // 3 + 1) ** 2, result


def test_planners_cover_every_cell_of_the_six_by_six_grid() -> None:
    """Every reachable cell but the arena's four corner cells, which only a disc touching
    both walls covers (the planners keep a clearance from walls)."""
    occ, _ = _six_by_six()
    boxes = np.array([[0.6, 0.9, 0.9, 1.2]])
    corners = np.zeros_like(occ)
    corners[::17, ::17] = True
    for name in PLANNER_NAMES:
        world = World(boxes, n=18, seed=0)
        assert (world.occupancy == occ).all()
        result = drive(name, world, max_steps=2000)
        missed = world.reachable & ~world.covered
        assert result["done"] and not (missed & ~corners).any(), (name, np.argwhere(missed))


def _free_cells_before_ray_cells(grid: int, cell: float, rays: int, max_range: float,
                                 x: float, y: float, yaw: float, ranges: np.ndarray) -> np.ndarray:
    """FreeSpaceMap.update as it was written before it used coverage.ray_cells."""
    free = np.zeros((grid, grid), dtype=bool)
    a = yaw + 2.0 * np.pi * np.arange(rays) / rays
    reach = np.minimum(ranges, max_range) - FREE_MARGIN
    t = np.arange(0.0, max_range, cell / 2)[None, :]
    keep = t <= reach[:, None]
    ix = np.floor((x + t * np.cos(a)[:, None]) / cell).astype(np.int64)[keep]
    iy = np.floor((y + t * np.sin(a)[:, None]) / cell).astype(np.int64)[keep]
    inside = (ix >= 0) & (ix < grid) & (iy >= 0) & (iy < grid)
    free[ix[inside], iy[inside]] = True
    return free


def test_free_space_map_marks_the_same_cells_as_before():
    rng = np.random.default_rng(0)
    for _ in range(200):
        grid, rays, max_range = int(rng.integers(10, 60)), int(rng.integers(4, 33)), 2.0
        fsm = FreeSpaceMap(grid, 0.1, rays, max_range)
        x, y = rng.uniform(-0.5, grid * 0.1 + 0.5, 2)  # some poses outside the grid
        yaw, ranges = rng.uniform(-np.pi, np.pi), rng.uniform(0.0, 2.5, rays)
        fsm.update(x, y, yaw, ranges)
        want = _free_cells_before_ray_cells(grid, 0.1, rays, max_range, x, y, yaw, ranges)
        np.testing.assert_array_equal(fsm.free, want)
