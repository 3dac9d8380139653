"""Roll a policy out in MjCoverage-v0 and record what a video needs, without rendering.

Per state (the reset and every step): the full ``qpos`` (replayed later into a fresh
MjData), the cells covered for the first time, the coverage rate, the path length and
the step. New cells are found from the CoverageGrid's unique-cell count: when it rose,
only the cells under the footprint are checked (a dozen), with a full diff as fallback,
so recording costs microseconds per step whatever the grid size.

Policies: anything with ``act(obs, info) -> action``; ``load_policy`` resolves a name
through :data:`POLICIES` (extend it with :func:`register_policy`) or a checkpoint path.
mujoco is not imported at module level (see mjcov.render.require_gl).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from mjcov.coverage import footprint_cells


class PolicyError(ValueError):
    """A policy name or checkpoint that cannot be used; the message is one line."""


@runtime_checkable
class Policy(Protocol):
    """Maps an observation (and the env's info dict) to an action in [-1, 1]^2.

    Optional hooks: ``reset(env)``, called after every ``env.reset`` with the unwrapped
    env (a planner binds its view to it, as mjcov.planned.PlannerPolicy does);
    ``env_kwargs`` (dict), the env arguments the policy brings from its training
    (mjcov.config.POLICY_ARGS: what it senses, not the task); ``obs_layout``, checked
    against the env's.
    """

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray: ...


class RandomPolicy:
    """Uniform random wheel torques: the random baseline."""

    def __init__(self, seed: int = 0) -> None:
        self.rng = np.random.default_rng(seed)

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        return self.rng.uniform(-1.0, 1.0, 2).astype(np.float32)


PolicyFactory = Callable[[int], Policy]
"""Builds a policy from a seed."""
POLICIES: dict[str, PolicyFactory] = {"random": RandomPolicy}
"""Named, non-learned policies that ``--policy NAME`` resolves."""


def register_policy(name: str, factory: PolicyFactory) -> None:
    """Make ``load_policy(name)`` (and ``mjcov-render --policy name``) build ``factory(seed)``."""
    POLICIES[name] = factory


def load_policy(name_or_path: str, seed: int = 0) -> Policy:
    """A registered policy by name, or the learned policy of a checkpoint file."""
    import mjcov.planned  # noqa: F401  (registers the classical planners by name)

    if name_or_path in POLICIES:
        return POLICIES[name_or_path](seed)
    if not name_or_path.strip():
        raise PolicyError(f"empty policy name; accepted: {', '.join(sorted(POLICIES))} or a "
                          "checkpoint path")
    path = Path(name_or_path)
    if path.suffix or len(path.parts) > 1 or path.exists():
        return load_checkpoint_policy(path)
    raise PolicyError(f"unknown policy {name_or_path!r}; accepted: {', '.join(sorted(POLICIES))}"
                      f" or a checkpoint path")


def load_checkpoint_policy(path: str | Path) -> Policy:
    """The deterministic actor of a checkpoint written by mjcov-train (TD3 or DDPG).

    Sets torch to one thread, for mjcov-eval and mjcov-render alike: the float sums, and
    so the trajectory on a seed, then agree between them (with two threads they part
    within an episode), and one thread is the fastest way to act on one observation at a
    time (several crawl on a busy machine, docs/benchmarks.md)."""
    import torch

    from mjcov import checkpoint

    try:
        policy = CheckpointPolicy.load(Path(path))
    except checkpoint.CheckpointError as exc:
        raise PolicyError(str(exc)) from None
    torch.set_num_threads(1)
    return policy


class CheckpointPolicy:
    """A trained actor: obs -> (map CNN) -> tanh MLP -> wheel torques; carries the sensing
    arguments of its training env (not its time limit, reward or obstacles: the task)."""

    def __init__(self, actor: Any, env_kwargs: dict[str, Any], obs_layout: dict,
                 path: Path, algo: str) -> None:
        self.actor, self.env_kwargs, self.obs_layout = actor, env_kwargs, obs_layout
        self.path = path
        self.algo = algo  # the algorithm that trained it (TD3Config.algo)

    @classmethod
    def load(cls, path: Path) -> "CheckpointPolicy":
        """Read with mjcov.checkpoint.load (weights only); CheckpointError on any problem."""
        import dataclasses

        import mjcov
        from mjcov import checkpoint
        from mjcov.agent import TD3Config, build_actor

        ckpt = checkpoint.load(path)
        if ckpt["env_id"] != mjcov.ENV_ID:
            raise checkpoint.CheckpointError(f"{path}: trained on {ckpt['env_id']!r}; only "
                                             f"{mjcov.ENV_ID} policies can be rendered")
        known = {f.name for f in dataclasses.fields(TD3Config)}
        saved = {k: tuple(v) if isinstance(v, list) else v
                 for k, v in dict(ckpt["td3_config"]).items() if k in known}
        try:
            td3 = TD3Config(**saved)
            actor = build_actor(int(ckpt["obs_dim"]), int(ckpt["act_dim"]), td3,
                                dict(ckpt["obs_layout"]))
            state = ckpt["networks"]["actor"]
        except (TypeError, ValueError, KeyError) as exc:
            raise checkpoint.CheckpointError(f"{path}: incompatible checkpoint: cannot build "
                                             f"its actor ({type(exc).__name__}: {exc})") from None
        checkpoint.load_state(actor, state, path, "actor")
        actor.eval()
        from mjcov.config import POLICY_ARGS

        carried = {k: v for k, v in dict(ckpt["env_kwargs"]).items() if k in POLICY_ARGS}
        return cls(actor, carried, dict(ckpt["obs_layout"]), path, td3.algo)

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        import torch

        with torch.inference_mode():
            x = torch.as_tensor(obs, dtype=torch.float32).reshape(1, -1)
            return self.actor(x)[0].numpy()


@dataclass(frozen=True)
class Trajectory:
    """One recorded episode: everything needed to replay it, state by state."""

    model: Any
    """The episode's compiled MjModel (each episode has its own world)."""
    layout: Any
    """The episode's mjcov.worldgen.Layout (boxes, start pose, reachable cells)."""
    qpos: np.ndarray
    """(T + 1, nq) float64: the full qpos after the reset and after every step."""
    base_qpos_adr: int
    """Index in qpos of the robot's free joint (x, y, z, quaternion)."""
    cells: np.ndarray
    """int64 flat cell indices ``ix * N + iy``, in the order they were first covered."""
    offsets: np.ndarray
    """(T + 2,) int64: the cells first covered at state t are cells[offsets[t]:offsets[t + 1]]."""
    coverage: np.ndarray
    """(T + 1,) covered share of the reachable free area."""
    path_length: np.ndarray
    """(T + 1,) metres driven so far."""
    steps: np.ndarray
    """(T + 1,) env steps so far."""
    terminated: bool
    """Whether the episode ended (goal reached, flipped, left the arena)."""
    truncated: bool
    """Whether the env's time limit (or a physics divergence) cut it."""

    def __len__(self) -> int:
        return len(self.qpos)

    @property
    def grid_size(self) -> int:
        """Cells per side of the arena."""
        return int(self.layout.config.grid_size)

    @property
    def positions(self) -> np.ndarray:
        """(T + 1, 2) robot positions x, y in metres."""
        return self.qpos[:, self.base_qpos_adr:self.base_qpos_adr + 2]

    def new_cells(self, t: int) -> np.ndarray:
        """Flat indices of the cells first covered at state ``t``."""
        return self.cells[self.offsets[t]:self.offsets[t + 1]]

    def covered_grid(self, t: int = -1) -> np.ndarray:
        """(N, N) bool: the cells covered up to state ``t`` (default: the last)."""
        t = t % len(self)
        n = self.grid_size
        grid = np.zeros(n * n, dtype=bool)
        grid[self.cells[:self.offsets[t + 1]]] = True
        return grid.reshape(n, n)


class _Recorder:
    """Appends one state per call; ``finish`` packs the arrays."""

    def __init__(self, env) -> None:
        self.env, grid = env, env.grid
        self.n, self.cell, self.radius = grid.n, env.config.world.cell_size, env.robot.radius
        self.seen = np.zeros(grid.covered.size, dtype=bool)
        self.unique = 0
        self.qpos: list[np.ndarray] = []
        self.cells: list[int] = []
        self.offsets = [0]
        self.scalars: list[tuple[float, float, int]] = []

    def record(self, info: dict[str, Any]) -> None:
        self.qpos.append(self.env.data.qpos.copy())
        self.cells += self._new_cells()
        self.offsets.append(len(self.cells))
        self.scalars.append((info["coverage"], info["path_length"], info["steps"]))

    def _new_cells(self) -> list[int]:
        grid = self.env.grid
        if grid.unique == self.unique:
            return []
        x, y, _ = self.env.pose
        covered, seen = grid.covered, self.seen
        new = [k for k in footprint_cells(x, y, self.radius, self.cell, self.n)
               if covered[k] and not seen[k]]
        if len(new) != grid.unique - self.unique:
            new = np.flatnonzero(covered & ~seen).tolist()
        seen[new] = True
        self.unique = grid.unique
        return new

    def finish(self, terminated: bool, truncated: bool) -> Trajectory:
        env = self.env
        cov, path, steps = (np.array(c) for c in zip(*self.scalars))
        return Trajectory(model=env.model, layout=env.layout, qpos=np.array(self.qpos),
                          base_qpos_adr=env.sim.qpos_adr, cells=np.array(self.cells, np.int64),
                          offsets=np.array(self.offsets, np.int64), coverage=cov,
                          path_length=path, steps=steps.astype(np.int64),
                          terminated=bool(terminated), truncated=bool(truncated))


def rollout(env, policy: Policy, seed: int | None = None, max_steps: int | None = None,
            on_step: Callable[[], Any] | None = None) -> Trajectory:
    """Run one episode of ``policy`` in ``env`` (a Gymnasium MjCoverage-v0) and record it.

    Ends when the env terminates or truncates, or after ``max_steps`` steps;
    ``on_step`` is called after every step (a progress bar).
    """
    obs, info = env.reset(seed=seed)
    core = env.unwrapped
    hook = getattr(policy, "reset", None)
    if callable(hook):
        hook(core)
    rec = _Recorder(core)
    rec.record(info)
    terminated = truncated = False
    while max_steps is None or info["steps"] < max_steps:
        obs, _, terminated, truncated, info = env.step(policy.act(obs, info))
        rec.record(info)
        if on_step is not None:
            on_step()
        if terminated or truncated:
            break
    return rec.finish(terminated, truncated)


def rollouts(env, policy: Policy, episodes: int, seed: int | None = None,
             max_steps: int | None = None,
             on_step: Callable[[], Any] | None = None) -> list[Trajectory]:
    """``episodes`` episodes: the first reset with ``seed``, the next ones continue its RNG."""
    return [rollout(env, policy, seed if k == 0 else None, max_steps, on_step)
            for k in range(episodes)]


def make_env(policy: Policy, grid_size: int | None = None):
    """MjCoverage-v0 with the policy's env arguments (``grid_size`` overrides), checked
    against the policy's observation layout when it has one."""
    import gymnasium as gym

    import mjcov

    kwargs = dict(getattr(policy, "env_kwargs", None) or {})
    if grid_size is not None:
        kwargs["grid_size"] = grid_size
    env = gym.make(mjcov.ENV_ID, **kwargs)
    expected = getattr(policy, "obs_layout", None)
    actual = env.unwrapped.obs_layout
    if expected is not None and _layout_key(expected) != _layout_key(actual):
        env.close()
        raise PolicyError(f"the policy expects the observation layout {_layout_key(expected)}, "
                          f"the env has {_layout_key(actual)}")
    return env


def _layout_key(layout: dict) -> dict[str, tuple]:
    """Name -> (start, stop, shape) with plain ints, comparable across JSON round trips."""
    return {k: (int(v[0]), int(v[1]), tuple(int(s) for s in v[2])) for k, v in layout.items()}
