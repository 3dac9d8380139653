"""Layout + the robot's MJCF -> an MjSpec -> a compiled MjModel.

The world (floor, walls, boxes, the top camera, the coverage texture on the floor) is
written with ``mujoco.MjSpec``; the robot is read from assets/robot/diffdrive.xml, given
its rangefinder ring, and attached at the start pose.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from mjcov import names
from mjcov.worldgen import Layout

FLOOR_RGB = (0.78, 0.78, 0.74)
"""Floor colour where nothing is covered yet."""
OBSTACLE_RGBA = (0.36, 0.34, 0.32, 1.0)
"""Colour of walls and boxes."""
OBSTACLE_EMISSION = 0.6
"""Self-lighting of walls and boxes, so that their tops read clearly from above."""
PITCH_DOWN = [math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0]
"""Quaternion of a pi/2 rotation about y: turns a site's +z onto the body's +x."""
CAMERA_FOVY = 45.0
"""Field of view of the top camera in degrees."""


@dataclass(frozen=True)
class RobotDims:
    """Dimensions read from the robot's MJCF: the single source of truth for its size."""

    radius: float
    """Footprint radius in metres (the chassis cylinder's)."""
    wheel_radius: float
    """Tire radius in metres."""
    half_track: float
    """Half the distance between the tires in metres."""
    max_speed: float
    """Top forward speed at full torque in m/s: wheel_radius * gear / damping."""
    ring_height: float
    """Height of the rangefinder ring above the floor in metres."""


def robot_spec() -> mujoco.MjSpec:
    """A fresh spec of the robot from its MJCF file."""
    if not names.ROBOT_XML.exists():
        raise FileNotFoundError(f"robot MJCF not found at {names.ROBOT_XML}; install mjcov "
                                f"from its repository with 'pip install -e .'")
    return mujoco.MjSpec.from_file(str(names.ROBOT_XML))


@functools.cache
def robot_dims() -> RobotDims:
    """Read the robot's dimensions once from its compiled MJCF."""
    m = robot_spec().compile()
    chassis = m.geom(names.CHASSIS_GEOM)
    tire = m.geom("left_tire")
    wheel = m.body("left_wheel_body")
    motor = m.actuator(names.LEFT_MOTOR)
    joint = m.joint(names.LEFT_WHEEL_JOINT)
    r = float(tire.size[0])
    return RobotDims(
        radius=float(chassis.size[0]),
        wheel_radius=r,
        half_track=float(abs(wheel.pos[1])),
        max_speed=r * float(motor.gear[0]) / float(m.dof_damping[joint.dofadr[0]]),
        ring_height=r + float(m.site(names.RING_SITE).pos[2]),
    )


def add_ring(robot: mujoco.MjSpec, num_rangefinders: int, max_range: float) -> None:
    """Add the rangefinder ring: sites rotated about z at ring_origin, +z pointing out."""
    origin = robot.site(names.RING_SITE)
    chassis = robot.body(names.CHASSIS_BODY)
    field = 1 << int(mujoco.mjtRayDataField.mjRAYDATA_DIST)
    for i in range(num_rangefinders):
        theta = 2.0 * math.pi * i / num_rangefinders
        # +z of the site along (cos theta, sin theta, 0): pi/2 about y, then theta about z.
        quat = np.zeros(4)
        mujoco.mju_mulQuat(quat, [math.cos(theta / 2), 0, 0, math.sin(theta / 2)], PITCH_DOWN)
        name = names.RANGEFINDER_SITE.format(i=i)
        chassis.add_site(name=name, pos=origin.pos, quat=quat, size=[0.004, 0, 0],
                         group=names.ROBOT_GROUP)
        robot.add_sensor(name=names.RANGEFINDER_SENSOR.format(i=i),
                         type=mujoco.mjtSensor.mjSENS_RANGEFINDER,
                         objtype=mujoco.mjtObj.mjOBJ_SITE, objname=name, cutoff=max_range,
                         intprm=[field, 0, 0])


def _add_box(body: mujoco.MjsBody, name: str, pos: list[float], half: list[float]) -> None:
    body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX, pos=pos, size=half,
                  material=names.OBSTACLE_MATERIAL, group=names.OBSTACLE_GROUP,
                  contype=2, conaffinity=2)


def world_spec(layout: Layout) -> mujoco.MjSpec:
    """Floor with the coverage texture, four walls, the boxes, light and top camera."""
    spec = mujoco.MjSpec()
    spec.modelname = "mjcov_world"
    spec.option.timestep = names.TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    n, side = layout.config.grid_size, layout.config.arena_side
    h, t = names.OBSTACLE_HEIGHT / 2, names.WALL_THICKNESS / 2
    spec.add_texture(name=names.FLOOR_TEXTURE, type=mujoco.mjtTexture.mjTEXTURE_2D,
                     builtin=mujoco.mjtBuiltin.mjBUILTIN_FLAT, width=n, height=n, nchannel=3,
                     rgb1=FLOOR_RGB, rgb2=FLOOR_RGB)
    mat = spec.add_material(name=names.FLOOR_MATERIAL, texrepeat=[1, 1], texuniform=False)
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = names.FLOOR_TEXTURE
    spec.add_material(name=names.OBSTACLE_MATERIAL, rgba=OBSTACLE_RGBA, emission=OBSTACLE_EMISSION,
                      specular=0.0)
    world = spec.worldbody
    world.add_geom(name=names.FLOOR_GEOM, type=mujoco.mjtGeom.mjGEOM_PLANE,
                   pos=[side / 2, side / 2, 0], size=[side / 2, side / 2, 0.05],
                   material=names.FLOOR_MATERIAL, group=names.FLOOR_GROUP,
                   contype=1, conaffinity=1)
    walls = [([side / 2, -t, h], [side / 2 + 2 * t, t, h]),
             ([side / 2, side + t, h], [side / 2 + 2 * t, t, h]),
             ([-t, side / 2, h], [t, side / 2, h]),
             ([side + t, side / 2, h], [t, side / 2, h])]
    for i, (pos, half) in enumerate(walls):
        _add_box(world, names.WALL_GEOM.format(i=i), pos, half)
    for i, (cx, cy, hx, hy) in enumerate(layout.boxes):
        _add_box(world, names.BOX_GEOM.format(i=i), [cx, cy, h], [hx, hy, h])
    height = (side / 2 + 2 * t) / math.tan(math.radians(CAMERA_FOVY / 2)) * 1.02
    world.add_camera(name=names.TOP_CAMERA, pos=[side / 2, side / 2, height], fovy=CAMERA_FOVY)
    world.add_light(pos=[side / 2, side / 2, height], dir=[0, 0, -1],
                    type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
                    diffuse=[0.8, 0.8, 0.8], castshadow=False)
    spec.visual.global_.offwidth = 1920
    spec.visual.global_.offheight = 1080
    return spec


def build_model(layout: Layout, num_rangefinders: int, max_range: float) -> mujoco.MjModel:
    """Compile the world of ``layout`` with the robot at its start pose."""
    spec = world_spec(layout)
    robot = robot_spec()
    add_ring(robot, num_rangefinders, max_range)
    x, y, yaw = layout.start
    frame = spec.worldbody.add_frame(pos=[x, y, robot_dims().wheel_radius],
                                     quat=[math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)])
    spec.attach(robot, prefix=names.ROBOT_PREFIX, frame=frame)
    return spec.compile()
