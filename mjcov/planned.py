"""Classical planners as env policies: a planner's waypoints through the shared tracker.

Every planner drives the same robot through the same MjCoverage-v0 with wheel torques:
the planner (mjcov.policies) picks the next waypoint from a MapView, and
mjcov.controller.track turns it into torques. Online planners see only what the robot
senses: its coverage, the obstacles its ring hit and the free space its rays crossed,
built here from ``info["ranges"]``. Known-map planners also get the true occupancy grid.
The robot's pose comes from the simulator, i.e. perfect odometry.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mjcov.controller import TrackerConfig, track
from mjcov.coverage import ray_cells
from mjcov.policies import PLANNER_NAMES, make_planner
from mjcov.policies.grid import MapView
from mjcov.rollout import register_policy

FREE_MARGIN = 0.05
"""Metres short of a ray's hit up to which its cells count as seen free."""


class FreeSpaceMap:
    """Cells the rangefinder rays have crossed without a hit: the robot's seen free space."""

    def __init__(self, grid_size: int, cell: float, num_rays: int, max_range: float) -> None:
        self.n, self.cell, self.max_range = grid_size, cell, max_range
        self.free = np.zeros((grid_size, grid_size), dtype=bool)
        self.angles = 2.0 * np.pi * np.arange(num_rays) / num_rays

    def update(self, x: float, y: float, yaw: float, ranges: np.ndarray) -> None:
        """Mark the cells along every ray, up to FREE_MARGIN short of its hit."""
        a = yaw + self.angles
        reach = np.minimum(ranges, self.max_range) - FREE_MARGIN
        dirs = np.stack([np.cos(a), np.sin(a)], axis=1)
        cells = ray_cells(x, y, dirs, reach, self.max_range, self.cell, self.n)
        self.free.flat[cells] = True


class PlannerPolicy:
    """A planner plus the waypoint tracker, acting in a CoverageEnv."""

    def __init__(self, name: str, seed: int = 0, tracker: TrackerConfig = TrackerConfig()) -> None:
        self.planner = make_planner(name, seed=seed)
        self.name, self.tracker, self.done = name, tracker, False

    def reset(self, env: Any) -> None:
        """Bind to the env's current episode (call after ``env.reset``)."""
        self.env = env.unwrapped
        cfg = self.env.config
        self.free = FreeSpaceMap(cfg.world.grid_size, cfg.world.cell_size,
                                 cfg.num_rangefinders, cfg.max_range)
        self.done = False
        self.planner.reset(self._view(self.env.ranges))

    def _view(self, ranges: Any) -> MapView:
        env = self.env
        x, y, yaw = env.pose
        self.free.update(x, y, yaw, np.asarray(ranges))
        truth = env.layout.occupancy if self.planner.known_map else None
        return MapView(covered=env.grid.covered_grid(), sensed_obstacles=env.maps.sensed_grid(),
                       known_free=self.free.free, x=x, y=y, yaw=yaw,
                       cell_size=env.config.world.cell_size, true_occupancy=truth)

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        """Wheel torques towards the planner's next waypoint; zeros once it is done."""
        view = self._view(info["ranges"])
        waypoint = None if self.done else self.planner.next_waypoint(view)
        if waypoint is None:
            self.done = True
            return np.zeros(2, np.float32)
        return np.array(track(view.x, view.y, view.yaw, *waypoint, self.tracker), np.float32)



for _name in PLANNER_NAMES:
    register_policy(_name, lambda seed, name=_name: PlannerPolicy(name, seed))
