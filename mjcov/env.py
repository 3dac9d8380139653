"""MjCoverage-v0: coverage path planning for a differential-drive robot in MuJoCo."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np

from mjcov import route, worldgen
from mjcov.config import EnvConfig
from mjcov.coverage import CoverageGrid, MultiScaleMaps
from mjcov.mjcf import build_model, robot_dims
from mjcov.observation import (COMPASS_FEATURES, MOTION_FEATURES, clock_reading,
                               compass_reading, compass_targets, obs_layout)
from mjcov.reward import reward_terms
from mjcov.sensors import Footprint, Ring
from mjcov.sim import UPRIGHT_MIN, Simulation

__all__ = ["ARENA_SLACK", "COMPASS_FEATURES", "MOTION_FEATURES", "CoverageEnv"]
# (the feature names are re-exported from mjcov.observation, where they now live)
ARENA_SLACK = 0.5
"""Metres beyond the walls at which the robot counts as having left the arena."""


class CoverageEnv(gym.Env):
    """Cover a random, unknown arena with a differential-drive robot, as fast as possible.

    Each episode generates a new walled square arena with box obstacles (mjcov.worldgen)
    and puts a two-wheeled robot (assets/robot/diffdrive.xml, a 0.30 m disc) at a random
    free pose. The floor cells under the robot's disc, found by a downward
    ``mj_multiRay``, count as covered. The robot knows the arena's boundary but not the
    obstacles in it: it maps them itself from its rangefinder ring.

    ## Action Space
    ``Box(-1, 1, (2,), float32)``: normalised torques of the left and right wheel motors
    (1 = 0.5 N m forward). Finite values outside the box are clipped; NaN or inf raises
    ValueError. Equal torques drive straight; top speed 0.5 m/s.

    ## Observation Space
    ``Box(-1, 1, (D,), float32)``, the concatenation below (``obs_layout`` gives each
    part's slice and shape); nothing in it comes from the true obstacle map:

    - ``ranges`` (num_rangefinders): ring distances / max_range, ray k at angle
      2 pi k / num_rangefinders from the heading, counter-clockwise.
    - ``motion`` (6): forward speed / top speed, yaw rate / top yaw rate, sin and cos of
      the heading (a compass), and the last action.
    - ``maps`` (len(map_scales), 2 or 3, map_size, map_size): crops centred on the robot,
      axis-aligned, of the robot's own maps: channel 0 the covered share of each map cell,
      channel 1 the sensed-obstacle share (1 outside the arena) and, with ``open_map``,
      channel 2: 1 where the map cell holds any floor cell the ring saw free (up to a cell
      short of a hit) that is not covered or sensed as obstacle since. Map cell = scale x
      cell_size. The size does not grow with grid_size.
    - ``compass`` (4, only with ``compass``): towards the nearest open floor cell (as in
      channel 2), straight-line: sin and cos of its bearing from the heading (CCW), its
      distance d / (d + max_range), and 1; all 0 while no cell is open. With
      ``compass_route``, along a route around the sensed obstacles instead: the bearing of
      a waypoint 0.5 m along it, and as d the distance to the waypoint plus the route
      beyond it (mjcov.route); all 0 while no open cell is reachable. With
      ``compass_patch`` k, either compass passes over open cells with fewer than k open
      cells in their 3 x 3 neighbourhood while any open cell (for the route compass: any
      reachable one) has at least k.
    - ``clock`` (1, only with ``stall_clock``): min(k / stall_clock, 1), k the steps in a
      row without new coverage (0 after reset).

    With the defaults D = 16 + 6 + 4 * 2 * 16 * 16 = 2070; ``open_map`` adds
    len(map_scales) * map_size**2, ``compass`` 4, ``stall_clock`` 1.

    ## Rewards
    The paper's equation (1) plus a collision term, each in ``info`` as ``reward_<name>``
    and summing to the reward:
    ``reward_coverage = alpha * (C_t - C_{t-1})`` (C: covered fraction of the reachable
    free area), ``reward_distance = -beta * d`` (metres driven this step), and
    ``reward_collision = -collision_penalty`` on each step that ends with the chassis
    touching a wall or a box, minus ``collision_onset_penalty`` on a step whose contact
    began then. Shaping terms, 0 by default: ``reward_area = area_weight * (new floor in
    m²)`` (the same at every map size), ``reward_time = -time_penalty`` per step, and
    ``reward_frontier = frontier_weight * (d_{t-1} - d_t)``, d the straight-line distance
    from the robot's centre to the nearest reachable cell not yet covered (potential-based
    shaping; computed only when its weight is not 0). Also 0 by default: ``reward_border =
    -border_weight * (B_t - B_{t-1})``, B the length in metres of the border between
    covered and uncovered reachable cells (the total variation of the coverage: leaving an
    island costs, closing one pays; tracked only when its weight is not 0; like the
    coverage term, and unlike the distance and frontier terms, kept on an unstable step);
    ``reward_stop = -stop_penalty`` on a step in which the robot's centre moved less than
    ``stop_distance`` (standing, or turning on the spot; not on an unstable step);
    ``reward_stall = -stall_penalty`` once, on the step at which the ``stall_limit`` ends
    the episode (not on an unstable step); ``reward_remaining = remaining_weight *
    (ln(1 - C_{t-1}) - ln(1 - C_t))``, 1 - C floored at 0.01 (new floor as a share of
    the floor still uncovered: a cell pays about 1 / (1 - C) times what it paid at C = 0;
    like the coverage term, kept on an unstable step).

    ## Starting State
    A new layout for every reset, drawn from the env's seeded generator: the same seed
    gives the same world and, for the same actions, the same trajectory. The robot starts
    at rest at a random free cell centre with a random heading (with
    ``start_beside_obstacle``, that share of episodes beside a box or wall, facing it).
    ``hand_over()`` restarts the episode's counts where another driver left the robot
    (training's handover starts, mjcov.handover).

    ## Episode End
    Terminated when coverage >= coverage_goal, when the robot flips (up axis z < 0.5) or
    leaves the arena. Truncated at ``max_episode_steps = ceil(time_limit_factor * A /
    (w * v_max * dt))``: A the reachable free area, w = 0.3 m the footprint width, v_max the
    top speed and dt the control period, i.e. time_limit_factor times the time an ideal
    sweep would take. If the physics diverges the episode is truncated with
    ``info["physics_unstable"] = True``; the next reset works as usual. With a
    ``stall_limit``, also truncated after that many steps in a row without new coverage.

    ``info`` (after reset and every step): ``coverage``, ``path_length`` (m),
    ``overlap`` ((swept - unique) / unique), ``collisions`` (contact onsets so far),
    ``ranges`` (the ring's distances in metres, no hit = max_range), ``steps``,
    ``max_episode_steps``, ``physics_unstable`` and, after a step, the reward terms.

    ## Arguments
    ``gymnasium.make("MjCoverage-v0", **kwargs)`` with any field of
    :class:`mjcov.config.EnvConfig` flattened (``grid_size``, ``cell_size``,
    ``num_obstacles``, ``num_rangefinders``, ``max_range``, ``frame_skip``,
    ``coverage_goal``, ``alpha``, ``beta``, ``collision_penalty``, ...) and
    ``render_mode="rgb_array"`` (a top-down view with the coverage drawn on the floor,
    ``width`` x ``height`` pixels, 480 x 480 by default). A bad value raises ValueError
    naming the argument and its accepted range.

    ## Version History
    - v0: initial version (added later, off by default: the ``frontier_weight`` term, the
      ``open_map`` channel, the ``compass``, the ``border_weight`` term, the route
      compass, ``compass_route``, the ``stop_penalty`` and ``stall_penalty`` terms, the
      ``stall_clock``, the ``remaining_weight`` term, ``compass_patch`` and
      ``start_beside_obstacle``).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, render_mode: str | None = None, width: int = 480, height: int = 480,
                 **kwargs: Any) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode={render_mode!r}; accepted: None, 'rgb_array'")
        self.config = cfg = EnvConfig.from_kwargs(**kwargs)
        if render_mode is not None:  # the size's error now, not at the first render()
            from mjcov.render import check_size

            check_size(width, height)
        self.render_mode, self.width, self.height = render_mode, width, height
        self.metadata = {**self.metadata, "render_fps": round(1.0 / cfg.control_period)}
        self.frame_skip = cfg.frame_skip
        self.robot = robot_dims()
        self._route_cells = route.cells_for(self.robot.radius, cfg.world.cell_size)
        self.obs_layout = obs_layout(cfg)
        dim = max(stop for _, stop, _ in self.obs_layout.values())
        self.observation_space = gym.spaces.Box(-1.0, 1.0, (dim,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
        self._max_yaw_rate = 2.0 * self.robot.max_speed / (2.0 * self.robot.half_track)
        self._renderer = None
        self.sim: Simulation | None = None

    # -- the Gymnasium API -------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        cfg = self.config
        self.layout = worldgen.generate(cfg.world, self.robot.radius,
                                        int(self.np_random.integers(2**63 - 1)))
        if cfg.start_beside_obstacle and self.np_random.random() < cfg.start_beside_obstacle:
            self.layout = worldgen.start_beside_obstacle(self.layout, self.np_random)
        self.sim = Simulation(build_model(self.layout, cfg.num_rangefinders, cfg.max_range),
                              cfg.frame_skip)
        n, c = cfg.world.grid_size, cfg.world.cell_size
        self.grid = CoverageGrid(self.layout.reachable, track_border=bool(cfg.reward.border_weight))
        self.maps = MultiScaleMaps(n, cfg.map_scales, cfg.map_size, c, cfg.open_map,
                                   track_open=cfg.compass)
        self.ring = Ring(self.model, self.data, cfg.num_rangefinders, cfg.max_range)
        self.footprint = Footprint(self.model, self.data, self.robot.radius, c, n)
        w, self._area = 2.0 * self.robot.radius, self.layout.reachable_area
        self.max_episode_steps = math.ceil(cfg.time_limit_factor * self._area
                                           / (w * self.robot.max_speed * cfg.control_period))
        self.steps, self.path_length, self.collisions, self._touching = 0, 0.0, 0, False
        self._action, self._stalled = (0.0, 0.0), 0
        self._obs = np.zeros(self.observation_space.shape, np.float32)
        self._pose = self.sim.pose()
        self._sense()
        self._frontier = self._frontier_distance()
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        return self._obs.copy(), self._info(False)

    def step(self, action):
        return self.finish_step(self.sim.step(*self.begin_step(action)))

    def begin_step(self, action) -> tuple[float, float]:
        """Check and record the action: the wheel controls for the physics."""
        if self.sim is None:
            raise RuntimeError("call reset() before step()")
        self._action = _check_action(action)
        return self._action

    def finish_step(self, unstable: bool):
        """Everything after the physics: sensing, coverage, reward and episode end.

        Split from ``step`` so that the vector env can run the physics of all its worlds
        in parallel, then finish each world.
        """
        before, edges_before = self.grid.coverage, self.grid.border_edges
        x0, y0, _ = self._pose
        self._pose = x, y, _ = self.sim.pose()
        dist = 0.0 if unstable else math.hypot(x - x0, y - y0)
        self.path_length += dist
        touching = self.sim.in_contact()
        onset = touching and not self._touching
        self.collisions += onset
        self._touching = touching
        self._sense()
        self.steps += 1
        after = self.grid.coverage
        gain = after - before
        frontier, self._frontier = self._frontier, self._frontier_distance()
        border_growth = (self.grid.border_edges - edges_before) * self.config.world.cell_size
        stopped = not unstable and dist < self.config.reward.stop_distance
        self._stalled = 0 if gain > 0 else self._stalled + 1
        if self.config.stall_clock is not None:
            self._obs[self.obs_layout["clock"][0]] = clock_reading(self._stalled,
                                                                   self.config.stall_clock)
        limit = self.config.stall_limit
        stall_ended = limit is not None and self._stalled >= limit
        terms = reward_terms(self.config.reward, gain, dist, touching, onset, gain * self._area,
                             0.0 if unstable else frontier - self._frontier, border_growth,
                             stopped, stall_ended and not unstable, after)
        terminated = (after >= self.config.coverage_goal
                      or self.sim.upright() < UPRIGHT_MIN or not self._in_arena(x, y))
        truncated = unstable or self.steps >= self.max_episode_steps or stall_ended
        info = self._info(unstable)
        info.update(terms)
        return self._obs.copy(), sum(terms.values()), terminated, truncated, info

    def hand_over(self) -> tuple[np.ndarray, dict[str, Any]]:
        """Start the episode's counts again from here, for a training episode that another
        driver began (mjcov.handover): steps (so the time limit), path length and contact
        onsets and the stall count restart (the clock reads 0); the world, pose, coverage
        and maps stay. Returns the observation and info here (its motion part holds the
        other driver's velocity and last action)."""
        if self.sim is None:
            raise RuntimeError("call reset() before hand_over()")
        self.steps, self.path_length, self.collisions, self._stalled = 0, 0.0, 0, 0
        if self.config.stall_clock is not None:
            self._obs[self.obs_layout["clock"][0]] = clock_reading(0, self.config.stall_clock)
        return self._obs.copy(), self._info(False)

    def render(self):
        if self.render_mode != "rgb_array" or self.sim is None:
            return None
        from mjcov.render import TopDownRenderer

        if self._renderer is None:
            self._renderer = TopDownRenderer(self.model, self.width, self.height)
        return self._renderer.render(self.data, self.grid.covered_grid())

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # -- the pieces ------------------------------------------------------------------
    @property
    def model(self):
        """The compiled MjModel of the current world (a new one every reset)."""
        return self.sim.model if self.sim else None

    @property
    def data(self):
        """The MjData of the current world."""
        return self.sim.data if self.sim else None

    @property
    def pose(self) -> tuple[float, float, float]:
        """The robot's ``x, y, yaw`` as of the last reset or step: what sensing and the
        reward saw."""
        return self._pose

    def _sense(self) -> None:
        """Footprint and ring rays; update the grid, the maps and the observation."""
        cfg, x, y, yaw = self.config, *self._pose
        n, c = cfg.world.grid_size, cfg.world.cell_size
        self.maps.cover(self.grid.mark(self.footprint.cast(x, y)))
        self.ranges, origin = self.ring.cast()
        self.maps.add_obstacle_hits(self.ring.hit_cells(self.ranges, origin, c, n))
        if self.maps.tracks_open:
            self.maps.see_free(self.ring.free_cells(self.ranges, origin, c, n))
        lay, obs = self.obs_layout, self._obs
        inv = 1.0 / cfg.max_range
        speed, yaw_rate = self.sim.velocity(yaw)
        speed = min(max(speed / self.robot.max_speed, -1.0), 1.0)
        yaw_rate = min(max(yaw_rate / self._max_yaw_rate, -1.0), 1.0)
        a, b = lay["ranges"][0], lay["motion"][1]  # ranges and motion are adjacent
        obs[a:b] = [r * inv for r in self.ranges] + [
            speed, yaw_rate, math.sin(yaw), math.cos(yaw), *self._action]
        a, b, shape = lay["maps"]
        self.maps.crops(x, y, obs[a:b].reshape(shape))
        if cfg.compass:
            a, b, _ = lay["compass"]
            obs[a:b] = compass_reading(self.compass_target(cfg.compass_route), yaw,
                                       cfg.max_range)

    def compass_target(self, by_route: bool) -> tuple[float, float, float] | None:
        """What a compass points at from the robot: the offset (dx, dy) and distance d in
        metres, along a route around the sensed obstacles (mjcov.route) or straight, or
        None when no open cell is (reachably) left. Needs the compass's open cells."""
        x, y, _ = self._pose
        if by_route:
            return route.reading(self.compass_plan(), self.config.world.cell_size, x, y)
        near = self.maps.nearest_open(
            x, y, compass_targets(self.maps.open_grid(), self.config.compass_patch))
        return None if near is None else (*near, math.hypot(*near))

    def compass_plan(self) -> route.Route | None:
        """The route the route compass reads from here (mjcov.route), or None."""
        (x, y, _), open_cells = self._pose, self.maps.open_grid()
        return route.plan_at(self.maps.sensed_grid(), open_cells, self.config.world.cell_size,
                             x, y, self._route_cells,
                             compass_targets(open_cells, self.config.compass_patch))

    def _frontier_distance(self) -> float:
        """Metres to the nearest uncovered reachable cell: computed only when the
        frontier term is on (it reads the true reachable area, as the coverage reward
        does; the observation never holds it)."""
        if not self.config.reward.frontier_weight:
            return 0.0
        x, y, _ = self._pose
        return self.grid.nearest_uncovered(x, y, self.config.world.cell_size)

    def _in_arena(self, x: float, y: float) -> bool:
        side = self.config.world.arena_side
        return -ARENA_SLACK < x < side + ARENA_SLACK and -ARENA_SLACK < y < side + ARENA_SLACK

    def _info(self, unstable: bool) -> dict[str, Any]:
        g = self.grid
        return {"coverage": g.coverage, "path_length": self.path_length, "overlap": g.overlap,
                "collisions": self.collisions, "ranges": np.array(self.ranges),
                "steps": self.steps, "max_episode_steps": self.max_episode_steps,
                "physics_unstable": unstable}


def _check_action(action: Any) -> tuple[float, float]:
    """Finite actions are clipped to [-1, 1]; NaN or inf raises ValueError."""
    if isinstance(action, np.ndarray) and action.shape == (2,) and action.dtype.kind == "f":
        left, right = action.tolist()  # the fast path: one call instead of three
    else:
        a = np.asarray(action)
        if a.dtype.kind not in "biuf":  # text, objects, complex numbers
            raise ValueError(f"action={action!r} must be two real numbers (left, right "
                             "torque), each in [-1, 1]")
        a = a.astype(np.float64)
        if a.shape != (2,):
            raise ValueError(f"action must have shape (2,) (left, right torque); "
                             f"got {np.shape(action)}")
        left, right = a.tolist()
    if not (math.isfinite(left) and math.isfinite(right)):
        raise ValueError(f"action={[left, right]} must be finite; accepted: [-1, 1] each")
    return min(max(left, -1.0), 1.0), min(max(right, -1.0), 1.0)
