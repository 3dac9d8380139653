"""Generate assets/robot/chassis_shell.stl: the robot's bevelled chassis shell, with trimesh.

The shell is visual only (collision uses the chassis cylinder in diffdrive.xml). It is a
solid of revolution of a profile with a rounded top edge and a bumper lip, so the render
shows a robot vacuum rather than a plain cylinder.

    python scripts/make_chassis_mesh.py
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import trimesh

from mjcov.names import CHASSIS_MESH

RADIUS = 0.15
"""Outer radius in metres: the robot's footprint radius."""
HEIGHT = 0.10
"""Shell height in metres."""
BEVEL = 0.025
"""Radius of the rounded top edge in metres."""


def shell_profile() -> np.ndarray:
    """(r, z) profile from the axis at the bottom, around the bevel, back to the axis on top."""
    arc = np.linspace(0.0, np.pi / 2, 12)
    bevel = np.stack([RADIUS - BEVEL + BEVEL * np.cos(arc),
                      HEIGHT - BEVEL + BEVEL * np.sin(arc)], axis=1)
    lip = [[RADIUS - 0.01, 0.0], [RADIUS, 0.01], [RADIUS, 0.03], [RADIUS - 0.004, 0.035]]
    return np.vstack([[[0.0, 0.0]], lip, bevel, [[0.0, HEIGHT]]])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, default=CHASSIS_MESH,
                   help="STL file to write (default: the robot's asset, %(default)s)")
    out = p.parse_args().out
    mesh = trimesh.creation.revolve(shell_profile(), sections=64)
    mesh.apply_translation([0.0, 0.0, -HEIGHT / 2])
    if not mesh.is_watertight:
        raise SystemExit("chassis shell is not watertight")
    out.parent.mkdir(parents=True, exist_ok=True)
    mesh.export(out)
    print(f"wrote {out} ({len(mesh.faces)} faces, volume {mesh.volume:.5f} m^3)")


if __name__ == "__main__":
    main()
