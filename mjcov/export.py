"""Export a generated world to a GLB file (any 3D viewer opens it), with trimesh.

Pure geometry from the layout: floor, walls, boxes and the robot's start pose as a disc,
each a named node, in metres with z up (glTF viewers show y up; the scene is rotated).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import trimesh

from mjcov import names
from mjcov.atomic import atomic_write
from mjcov.worldgen import Layout

COLOURS = {"floor": (200, 200, 190, 255), "wall": (90, 97, 115, 255),
           "box": (90, 97, 115, 255), "start": (20, 20, 20, 255)}
"""RGBA of each kind of node."""
Z_UP_TO_Y_UP = trimesh.transformations.rotation_matrix(-np.pi / 2, [1, 0, 0])
"""glTF is y-up: rotate the z-up world so viewers show it standing."""


def _box(centre: tuple[float, float, float], extents: tuple[float, float, float],
         kind: str) -> trimesh.Trimesh:
    mesh = trimesh.creation.box(extents=extents)
    mesh.apply_translation(centre)
    mesh.visual.vertex_colors = COLOURS[kind]
    return mesh


def world_scene(layout: Layout) -> trimesh.Scene:
    """The layout as a trimesh scene of named nodes."""
    side, h, t = layout.config.arena_side, names.OBSTACLE_HEIGHT, names.WALL_THICKNESS
    scene = trimesh.Scene()
    scene.add_geometry(_box((side / 2, side / 2, -0.005), (side, side, 0.01), "floor"),
                       node_name=names.FLOOR_GEOM)
    walls = [((side / 2, -t / 2), (side + 2 * t, t)), ((side / 2, side + t / 2), (side + 2 * t, t)),
             ((-t / 2, side / 2), (t, side)), ((side + t / 2, side / 2), (t, side))]
    for i, ((x, y), (ex, ey)) in enumerate(walls):
        scene.add_geometry(_box((x, y, h / 2), (ex, ey, h), "wall"),
                           node_name=names.WALL_GEOM.format(i=i))
    for i, (cx, cy, hx, hy) in enumerate(layout.boxes):
        scene.add_geometry(_box((cx, cy, h / 2), (2 * hx, 2 * hy, h), "box"),
                           node_name=names.BOX_GEOM.format(i=i))
    x, y, _ = layout.start
    r = layout.robot_radius
    disc = trimesh.creation.revolve([[0, 0], [r, 0], [r, 0.02], [0, 0.02]], sections=32)
    disc.apply_translation((x, y, 0.0))
    disc.visual.vertex_colors = COLOURS["start"]
    scene.add_geometry(disc, node_name="start")
    scene.apply_transform(Z_UP_TO_Y_UP)
    return scene


def export_glb(layout: Layout, path: str | os.PathLike) -> Path:
    """Write the layout to ``path`` as GLB, atomically (temp file, then rename)."""
    data = world_scene(layout).export(file_type="glb")
    return atomic_write(path, lambda f: f.write(data))
