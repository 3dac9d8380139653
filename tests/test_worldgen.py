"""World generation: hand-computed geometry and a thousand random layouts."""

import numpy as np
import pytest

from mjcov.config import WorldConfig
from mjcov.worldgen import (box_cells, box_distance, clearance, component_labels, dilate_disc,
                            free_centres, generate)

R = 0.15


def test_box_distance_hand_computed():
    boxes = np.array([[0.0, 0.0, 1.0, 1.0]])
    assert box_distance(boxes, 3.0, 0.0, 0.5, 0.5)[0] == pytest.approx(1.5)  # side by side
    assert box_distance(boxes, 4.0, 5.0, 1.0, 1.0)[0] == pytest.approx(np.hypot(2.0, 3.0))
    assert box_distance(boxes, 0.5, 0.5, 0.1, 0.1)[0] == 0.0  # overlapping


def test_box_cells_marks_centres_inside():
    grid = box_cells(np.array([[0.5, 0.5, 0.2, 0.2]]), 10, 0.1, inflate=0.0)
    # centres 0.35 .. 0.65 lie within [0.3, 0.7]: cells 3..6
    assert grid.sum() == 16 and grid[3:7, 3:7].all()


def test_free_centres_respects_walls():
    cfg = WorldConfig(grid_size=10, cell_size=0.1, num_obstacles=0)
    free = free_centres(np.zeros((0, 4)), cfg, radius=0.2)
    # centres 0.05 .. 0.95; those >= 0.2 from both walls: 0.25 .. 0.75 -> cells 2..7
    assert free.sum() == 36 and free[2:8, 2:8].all()


def test_dilate_disc_radius_one_and_a_half():
    mask = np.zeros((7, 7), dtype=bool)
    mask[3, 3] = True
    out = dilate_disc(mask, 1.5)
    assert out.sum() == 9 and out[2:5, 2:5].all()


def test_component_labels_counts_components():
    mask = np.array([[1, 1, 0, 1],
                     [0, 1, 0, 1],
                     [1, 0, 0, 1],
                     [1, 1, 1, 1]], dtype=bool)
    labels = component_labels(mask)
    # {(0,0),(0,1),(1,1)} is one component; the rest connect through row 3
    assert len(np.unique(labels[mask])) == 2
    assert labels[0, 0] == labels[1, 1] != labels[2, 0] == labels[0, 3]
    assert (labels[~mask] == 0).all()


def test_component_labels_u_shape_joins_late():
    mask = np.array([[1, 0, 1], [1, 0, 1], [1, 1, 1]], dtype=bool)
    labels = component_labels(mask)
    assert len(np.unique(labels[mask])) == 1


def _check_layout(layout, cfg):
    side, gap = cfg.arena_side, clearance(cfg, R)
    b = layout.boxes
    assert len(b) == cfg.obstacle_count
    assert (((b[:, 0] - b[:, 2]) >= gap - 1e-9).all()
            and ((b[:, 0] + b[:, 2]) <= side - gap + 1e-9).all())
    assert (((b[:, 1] - b[:, 3]) >= gap - 1e-9).all()
            and ((b[:, 1] + b[:, 3]) <= side - gap + 1e-9).all())
    assert (b[:, 2:] * 2 >= cfg.obstacle_size_min - 1e-9).all()
    assert (b[:, 2:] * 2 <= cfg.obstacle_size_max + 1e-9).all()
    for i in range(len(b)):
        others = np.delete(b, i, axis=0)
        if len(others):
            assert box_distance(others, *b[i]).min() >= gap - 1e-9
    labels = component_labels(layout.cfree)
    assert len(np.unique(labels[layout.cfree])) == 1, "free space is not connected"
    x, y, _ = layout.start
    c = cfg.cell_size
    assert layout.cfree[int(x / c), int(y / c)]
    assert not (layout.reachable & layout.occupancy).any()
    assert layout.reachable[layout.cfree].all()


def test_thousand_random_layouts_in_bounds_clear_and_connected():
    rng = np.random.default_rng(0)
    for seed in range(1000):
        g = int(rng.integers(40, 121))
        cfg = WorldConfig(grid_size=g, cell_size=float(rng.choice([0.05, 0.1, 0.15])),
                          obstacle_density=float(rng.uniform(0.0, 0.4)))
        _check_layout(generate(cfg, R, seed), cfg)


def test_grid_500_layout_is_connected():
    cfg = WorldConfig(grid_size=500)
    _check_layout(generate(cfg, R, 7), cfg)


def test_same_seed_same_layout_different_seed_different():
    cfg = WorldConfig()
    a, b, c = generate(cfg, R, 3), generate(cfg, R, 3), generate(cfg, R, 4)
    assert np.array_equal(a.boxes, b.boxes) and a.start == b.start
    assert not np.array_equal(a.boxes, c.boxes)


def test_impossible_obstacle_count_is_a_clear_error():
    with pytest.raises(ValueError, match="num_obstacles=200 cannot be placed"):
        generate(WorldConfig(grid_size=40, num_obstacles=200), R, 0)


def test_arena_too_small_for_a_box_is_a_clear_error():
    with pytest.raises(ValueError, match="grid_size=8"):
        generate(WorldConfig(grid_size=8, num_obstacles=1), R, 0)


def test_a_density_that_asks_for_too_many_boxes_is_refused_at_once():
    """grid 500 at 1 m cells is a 500 m arena: the default density asks 62,500 boxes,
    whose placement (quadratic) would run for many minutes before failing."""
    with pytest.raises(ValueError, match=r"obstacle_density=0.25 asks for 62500 boxes in a "
                                         r"500 m arena .* at most 5000"):
        WorldConfig(grid_size=500, cell_size=1.0)
    assert WorldConfig(grid_size=500, cell_size=0.1).obstacle_count == 625  # the default
    assert WorldConfig(grid_size=500, cell_size=1.0, num_obstacles=10).obstacle_count == 10
