"""GLB export: the file opens again with trimesh and holds every wall and box."""

import numpy as np
import trimesh

from mjcov.config import WorldConfig
from mjcov.export import export_glb
from mjcov.worldgen import generate


def test_glb_round_trip(tmp_path):
    layout = generate(WorldConfig(grid_size=60), 0.15, 4)
    path = export_glb(layout, tmp_path / "world.glb")
    scene = trimesh.load(path)
    assert len(scene.geometry) == 1 + 4 + len(layout.boxes) + 1
    side = layout.config.arena_side
    lo, hi = scene.bounds
    # y-up: x and (minus) z span the arena plus the walls, y the obstacle height
    assert np.isclose(hi[0] - lo[0], side + 0.2) and np.isclose(hi[2] - lo[2], side + 0.2)
    assert np.isclose(hi[1], 0.3)
    assert not list(tmp_path.glob("*.tmp"))
