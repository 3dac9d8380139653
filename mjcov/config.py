"""Frozen configuration dataclasses for the world, the reward and the environment.

Every field has a docstring (the CLI turns them into ``--help``) and an accepted range,
checked at construction so that a bad value fails at ``gymnasium.make`` time with a
one-line ValueError naming the argument.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

from mjcov.names import TIMESTEP

MAX_OBSTACLES = 5000
"""The most boxes a world may hold, given or from the density (placement is quadratic)."""


def check_range(name: str, value: Any, lo: float, hi: float, integer: bool = False) -> None:
    """Raise ValueError unless ``lo <= value <= hi`` (and an int when ``integer``)."""
    kind = "an integer" if integer else "a number"
    ok_type = isinstance(value, int) if integer else isinstance(value, (int, float))
    convertible = isinstance(value, numbers.Integral if integer else numbers.Real)
    if not ok_type and convertible and not isinstance(value, bool):  # numpy's, say
        raise ValueError(f"{name}={value!r} must be a Python {'int' if integer else 'float'} "
                         f"in [{lo}, {hi}] (convert it with {'int' if integer else 'float'}())")
    if isinstance(value, bool) or not ok_type:
        raise ValueError(f"{name}={value!r} must be {kind} in [{lo}, {hi}]")
    if not (math.isfinite(value) and lo <= value <= hi):
        raise ValueError(f"{name}={value!r} is out of range: accepted [{lo}, {hi}]")


def scales_tuple(value: Any) -> tuple[Any, ...]:
    """map_scales as a tuple (numpy's integers as ints); a ValueError for a value that is
    not a sequence."""
    if isinstance(value, (str, bytes)) or not isinstance(value, Iterable):
        raise ValueError(f"map_scales={value!r} must be a sequence of powers of two >= 1, "
                         "e.g. (1, 2, 4, 8)")
    return tuple(int(v) if isinstance(v, numbers.Integral) and not isinstance(v, bool) else v
                 for v in value)


@dataclass(frozen=True)
class WorldConfig:
    """The arena and its obstacles (pure geometry, no physics)."""

    grid_size: int = 40
    """Cells per side of the square arena (the paper's maps: 40 to 500)."""
    cell_size: float = 0.1
    """Side of one coverage cell in metres."""
    num_obstacles: int | None = None
    """Number of box obstacles; None scales it with the area (obstacle_density)."""
    obstacle_density: float = 0.25
    """Boxes per square metre of arena when num_obstacles is None."""
    obstacle_size_min: float = 0.2
    """Smallest side of a box obstacle in metres."""
    obstacle_size_max: float = 0.6
    """Largest side of a box obstacle in metres."""
    clearance_margin: float = 0.05
    """Gap in metres, beyond the robot's diameter, kept between boxes and from the walls."""

    def __post_init__(self) -> None:
        check_range("grid_size", self.grid_size, 8, 500, integer=True)
        check_range("cell_size", self.cell_size, 0.02, 1.0)
        if self.num_obstacles is not None:
            check_range("num_obstacles", self.num_obstacles, 0, MAX_OBSTACLES, integer=True)
        check_range("obstacle_density", self.obstacle_density, 0.0, 5.0)
        check_range("obstacle_size_min", self.obstacle_size_min, 0.05, 5.0)
        check_range("obstacle_size_max", self.obstacle_size_max, self.obstacle_size_min, 5.0)
        check_range("clearance_margin", self.clearance_margin, 0.0, 1.0)
        if self.num_obstacles is None and self.obstacle_count > MAX_OBSTACLES:
            raise ValueError(f"obstacle_density={self.obstacle_density} asks for "
                             f"{self.obstacle_count} boxes in a {self.arena_side:g} m arena "
                             f"(grid_size x cell_size); at most {MAX_OBSTACLES}: lower the "
                             "density or the arena, or give num_obstacles")

    @property
    def arena_side(self) -> float:
        """Side of the square arena in metres."""
        return self.grid_size * self.cell_size

    @property
    def obstacle_count(self) -> int:
        """The number of boxes to place: explicit, or scaled with the area."""
        if self.num_obstacles is not None:
            return self.num_obstacles
        return int(round(self.obstacle_density * self.arena_side**2))


@dataclass(frozen=True)
class RewardConfig:
    """Weights of the named reward terms; the paper's equation (1) plus a collision term."""

    alpha: float = 100.0
    """Weight of the coverage gain C_t - C_{t-1} (the paper's alpha); 100 makes it percent."""
    beta: float = 0.5
    """Weight of the distance driven d(s_t, s_{t-1}) in metres (the paper's beta)."""
    collision_penalty: float = 0.5
    """Penalty for each env step that ends with the chassis touching a wall or a box."""
    collision_onset_penalty: float = 0.0
    """Shaping: penalty for each new contact (a step in contact after one without)."""
    area_weight: float = 0.0
    """Shaping: reward per m² of newly covered floor, the same at every map size (0: off)."""
    time_penalty: float = 0.0
    """Shaping: penalty per env step, so that standing still costs (0: off)."""
    frontier_weight: float = 0.0
    """Shaping: reward per metre the robot comes closer to the nearest reachable floor not
    yet covered (potential-based: it sums to weight x (first - last distance)). 0: off."""
    border_weight: float = 0.0
    """Shaping: penalty per metre the border between covered and uncovered reachable floor
    grows, reward per metre it shrinks (the total variation term of Jonnarth et al. 2024;
    it sums to weight x (first - last border length)). 0: off."""
    stop_penalty: float = 0.0
    """Shaping: penalty per env step in which the robot's centre moves less than
    stop_distance (standing, turning on the spot, or pinned against a box; not on a step
    whose physics diverged), so that stopping before the floor is covered costs more than
    driving on. 0: off."""
    stop_distance: float = 0.01
    """Metres per env step below which stop_penalty applies (0.01: 0.1 m/s at 0.1 s steps)."""
    stall_penalty: float = 0.0
    """Shaping: penalty paid once, on the step at which the stall limit ends the episode
    (stall_limit steps in a row without new floor), so that a training episode that gives
    up costs more than one that covers on. Needs a stall_limit to fire; not paid on a step
    whose physics diverged. 0: off."""
    remaining_weight: float = 0.0
    """Shaping: reward for new floor as a share of the floor still uncovered, weight x
    (ln(1 - C_{t-1}) - ln(1 - C_t)) with 1 - C floored at 0.01, so that at 90% coverage a
    cell pays about ten times what it paid at C = 0 (over an episode it sums to weight x
    ln((1 - first C) / (1 - last C)), at most weight x ln(100); a coverage_goal above 0.99
    gets nothing for its last cells). 0: off."""

    def __post_init__(self) -> None:
        for name in ("alpha", "beta", "collision_penalty", "collision_onset_penalty",
                     "area_weight", "time_penalty", "frontier_weight", "border_weight",
                     "stop_penalty", "stall_penalty", "remaining_weight"):
            check_range(name, getattr(self, name), 0.0, 1e6)
        check_range("stop_distance", self.stop_distance, 1e-6, 1.0)  # 0: never fires


POLICY_ARGS = ("grid_size", "cell_size", "num_rangefinders", "max_range", "frame_skip",
               "map_size", "map_scales", "open_map", "compass", "compass_route", "compass_patch",
               "stall_clock")
"""Env arguments a trained policy brings to evaluation and rendering: what it senses and
what its actions do, and its map size as a default. The rest (obstacles, time limit, goal,
reward) is the task, which the caller sets: the same for every policy compared."""

TRAINING_ONLY_ARGS = ("start_beside_obstacle",)
"""Env arguments that shape training episodes only: a training run evaluates with their
defaults (EnvConfig.for_evaluation), so a resume that changes one keeps its best.pt."""


@dataclass(frozen=True)
class EnvConfig:
    """Everything MjCoverage-v0 needs; ``EnvConfig.from_kwargs`` takes flat keyword args."""

    world: WorldConfig = field(default_factory=WorldConfig)
    """The arena and its obstacles."""
    reward: RewardConfig = field(default_factory=RewardConfig)
    """The reward weights."""
    num_rangefinders: int = 16
    """Rays in the rangefinder ring, evenly spaced around the robot."""
    max_range: float = 2.0
    """Rangefinder range in metres; no hit within it reads as max_range."""
    frame_skip: int = 20
    """Physics substeps of 5 ms per env step (20: a 0.1 s control period)."""
    coverage_goal: float = 0.99
    """Coverage of the reachable free area that ends the episode as a success."""
    time_limit_factor: float = 3.0
    """Time limit as a multiple of the ideal coverage time (see the env docstring)."""
    stall_limit: int | None = None
    """Truncate after this many steps in a row without new coverage (None: never). For
    training: a robot stuck on a box then stops filling the replay buffer."""
    start_beside_obstacle: float = 0.0
    """Share of episodes (0 to 1) that start beside a box or the arena's wall, facing its
    nearest point to within 45 degrees, instead of at a free cell anywhere: a recovery
    curriculum for training (where the recipe's policies stand still, they touch a box
    or wall on 12-50% of the steps). 0: off, as in v0; a training run's evaluation uses 0."""
    map_size: int = 16
    """Side, in map cells, of each egocentric map crop in the observation."""
    map_scales: tuple[int, ...] = (1, 2, 4, 8)
    """Cells per map cell for each level of the multi-scale maps (powers of two)."""
    open_map: bool = False
    """Add a third map channel: 1 where a map cell holds floor the ring saw free that has
    been neither covered nor sensed as obstacle since (max-pooled, so small uncovered
    islands stay visible at coarse scales). Off in v0's default observation."""
    compass: bool = False
    """Add a compass to the observation: the bearing (sin, cos, CCW from the heading) and the
    distance d / (d + max_range) to the nearest open floor cell (seen free by the ring,
    neither covered nor sensed as obstacle since), and 1 while one is open (all 0 once
    none is). Off in v0's default observation."""
    compass_route: bool = False
    """Needs compass. Point the compass along the shortest route around the obstacles the
    ring has hit (cells within the chassis radius, rounded down to whole cells, of a hit or
    of the arena's edge are blocked; unknown floor counts as free) to the nearest open cell
    it reaches, at a waypoint about 0.5 m along, with the distance measured along the
    route. Replanned every step; travels with a trained policy. Off: straight at the
    nearest open cell, through any box."""
    compass_patch: int = 0
    """Needs compass. Point it only at open cells with at least this many open cells in
    their 3 x 3 neighbourhood (themselves included; 2-9 take effect), while any such
    patch is open (and, for the route compass, reachable); after that at any open cell.
    So with 5 the compass passes over slivers a cell wide along a box, which the
    footprint sweeps only by scraping it, for floor worth driving to. 0 or 1: off (the
    nearest open cell, as in v0's compass)."""
    stall_clock: int | None = None
    """Add a clock to the observation: min(k / stall_clock, 1), k the steps in a row
    without new coverage, so that what a standing robot senses changes for its first
    stall_clock steps (a deterministic policy otherwise sees the same observation, and
    does the same, until something moves it). At most the training's stall_limit, or
    evaluation shows readings that training never did. None: off, as in v0's default."""

    def __post_init__(self) -> None:
        check_range("num_rangefinders", self.num_rangefinders, 4, 64, integer=True)
        check_range("max_range", self.max_range, 0.3, 20.0)
        check_range("frame_skip", self.frame_skip, 1, 200, integer=True)
        check_range("coverage_goal", self.coverage_goal, 0.01, 1.0)
        check_range("time_limit_factor", self.time_limit_factor, 0.01, 100.0)
        if self.stall_limit is not None:
            check_range("stall_limit", self.stall_limit, 1, 10**9, integer=True)
        if self.stall_clock is not None:
            check_range("stall_clock", self.stall_clock, 1, 10**9, integer=True)
        check_range("map_size", self.map_size, 4, 64, integer=True)
        if self.map_size % 2:
            raise ValueError(f"map_size={self.map_size} must be even")
        scales = scales_tuple(self.map_scales)
        if not scales or any(not isinstance(s, int) or s < 1 or s & (s - 1) for s in scales):
            raise ValueError(f"map_scales={scales!r} must be powers of two >= 1")
        if list(scales) != sorted(set(scales)):
            raise ValueError(f"map_scales={scales!r} must be strictly increasing")
        for name in ("open_map", "compass", "compass_route"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name}={getattr(self, name)!r} must be True or False")
        check_range("compass_patch", self.compass_patch, 0, 9, integer=True)
        check_range("start_beside_obstacle", self.start_beside_obstacle, 0.0, 1.0)
        if self.compass_patch and not self.compass:
            raise ValueError(f"compass_patch={self.compass_patch} needs compass=True (it "
                             "changes what the compass points at)")
        if self.compass_route and not self.compass:
            raise ValueError("compass_route=True needs compass=True (it changes what the "
                             "compass points at)")

    @classmethod
    def from_kwargs(cls, **kwargs: Any) -> "EnvConfig":
        """Build from flat keyword arguments such as ``grid_size=100, alpha=1.0``."""
        groups: dict[str, dict[str, Any]] = {"world": {}, "reward": {}, "env": {}}
        owners = {f.name: "world" for f in dataclasses.fields(WorldConfig)}
        owners |= {f.name: "reward" for f in dataclasses.fields(RewardConfig)}
        owners |= {f.name: "env" for f in dataclasses.fields(cls) if f.name not in groups}
        for key, value in kwargs.items():
            if key not in owners:
                raise ValueError(f"unknown argument {key!r}; accepted: {', '.join(sorted(owners))}")
            groups[owners[key]][key] = scales_tuple(value) if key == "map_scales" else value
        return cls(world=WorldConfig(**groups["world"]), reward=RewardConfig(**groups["reward"]),
                   **groups["env"])

    @staticmethod
    def with_defaults(saved: dict[str, Any]) -> dict[str, Any]:
        """Saved env arguments (a checkpoint's) with every argument added since they were
        written at its default: the value that run had."""
        return EnvConfig().to_kwargs() | dict(saved)

    def for_evaluation(self) -> "EnvConfig":
        """This config with the TRAINING_ONLY_ARGS at their defaults: the task as evaluated."""
        defaults = EnvConfig().to_kwargs()
        return EnvConfig.from_kwargs(**(self.to_kwargs()
                                        | {k: defaults[k] for k in TRAINING_ONLY_ARGS}))

    def to_kwargs(self) -> dict[str, Any]:
        """The flat keyword arguments that rebuild this config (JSON-friendly)."""
        out = dataclasses.asdict(self.world) | dataclasses.asdict(self.reward)
        out |= {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                if f.name not in ("world", "reward")}
        out["map_scales"] = list(self.map_scales)
        return out

    @property
    def control_period(self) -> float:
        """Seconds of simulated time per env step."""
        return TIMESTEP * self.frame_skip
