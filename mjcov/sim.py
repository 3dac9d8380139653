"""The physics of one world: stepping with a frame skip, the robot's pose, contacts and
instability detection.

Rangefinder sensors are disabled while stepping (``mjDSBL_SENSOR``): the env reads the
ring once per env step with one ``mj_multiRay`` (mjcov.sensors), which is cheaper than
evaluating sixteen sensors on every substep.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from mjcov import names

_DIVERGENCE_WARNINGS = [int(mujoco.mjtWarning.mjWARN_BADQPOS),
                        int(mujoco.mjtWarning.mjWARN_BADQVEL),
                        int(mujoco.mjtWarning.mjWARN_BADQACC)]
"""The warnings MuJoCo raises when it resets a diverged simulation."""
UPRIGHT_MIN = 0.5
"""Smallest z-component of the chassis' up axis before the robot counts as flipped."""


class Simulation:
    """Model, data and the ids the env needs, with ``step`` doing ``frame_skip`` substeps."""

    def __init__(self, model: mujoco.MjModel, frame_skip: int) -> None:
        self.model, self.frame_skip = model, frame_skip
        model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_SENSOR
        self.data = mujoco.MjData(model)
        p = names.ROBOT_PREFIX
        self.chassis_id = model.body(p + names.CHASSIS_BODY).id
        self.chassis_geom = model.geom(p + names.CHASSIS_GEOM).id
        base = model.joint(p + names.FREEJOINT).id
        self.qpos_adr, self.dof_adr = int(model.jnt_qposadr[base]), int(model.jnt_dofadr[base])
        self.act_ids = [model.actuator(p + names.LEFT_MOTOR).id,
                        model.actuator(p + names.RIGHT_MOTOR).id]
        groups = model.geom_group
        self.obstacle_geoms = frozenset(np.flatnonzero(groups == names.OBSTACLE_GROUP).tolist())
        lo, hi = min(_DIVERGENCE_WARNINGS), max(_DIVERGENCE_WARNINGS) + 1
        assert hi - lo == len(_DIVERGENCE_WARNINGS)
        self._bad_counts = self.data.warning.number[lo:hi]  # a live view
        mujoco.mj_forward(model, self.data)

    def step(self, left: float, right: float) -> bool:
        """Apply the wheel controls for ``frame_skip`` substeps; True if the physics diverged."""
        mark = self.set_controls(left, right)
        mujoco.mj_step(self.model, self.data, nstep=self.frame_skip)
        return self.after_physics(mark)

    def set_controls(self, left: float, right: float) -> tuple[float, int]:
        """Write the wheel controls; returns the marker ``after_physics`` compares against."""
        d = self.data
        d.ctrl[self.act_ids[0]] = left
        d.ctrl[self.act_ids[1]] = right
        return d.time, self._divergences()

    def after_physics(self, mark: tuple[float, int]) -> bool:
        """Finish a step (whoever ran the substeps); True if the physics diverged.

        Kinematics are recomputed so that sites (the ring) match the final qpos. MuJoCo
        resets the data itself when it diverges (``mjWARN_BADQPOS/QVEL/QACC``): that shows
        as those warning counts rising, or as ``data.time`` going back.
        """
        mujoco.mj_kinematics(self.model, self.data)
        return self.data.time < mark[0] or self._divergences() > mark[1]

    def _divergences(self) -> int:
        """How often MuJoCo has found NaN, inf or huge values in qpos, qvel or qacc."""
        return sum(self._bad_counts.tolist())

    def pose(self) -> tuple[float, float, float]:
        """The chassis' planar pose ``x, y, yaw``."""
        x, y, _, qw, qx, qy, qz = self.data.qpos[self.qpos_adr:self.qpos_adr + 7].tolist()
        return x, y, math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))

    def velocity(self, yaw: float) -> tuple[float, float]:
        """Forward speed (m/s, body frame) and yaw rate (rad/s) of the chassis."""
        vx, vy, _, _, _, wz = self.data.qvel[self.dof_adr:self.dof_adr + 6].tolist()
        return vx * math.cos(yaw) + vy * math.sin(yaw), wz

    def upright(self) -> float:
        """z-component of the chassis' up axis: 1 upright, below UPRIGHT_MIN flipped."""
        return float(self.data.xmat[self.chassis_id, 8])

    def in_contact(self) -> bool:
        """Whether the chassis touches a wall or a box right now."""
        d = self.data
        if d.ncon == 0:
            return False
        obstacles, chassis = self.obstacle_geoms, self.chassis_geom
        for g1, g2 in d.contact.geom[: d.ncon].tolist():
            if (g1 == chassis and g2 in obstacles) or (g2 == chassis and g1 in obstacles):
                return True
        return False
