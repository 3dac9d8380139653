"""A native vector env: worlds stepped together, on every core.

The worlds are split between this process and worker processes (one per CPU by
default), each stepping its share (mjcov.worlds): a Python process per share, because
the serial Python part of a step (sensing, coverage, reward: about a third of it) is what
limits one process, and threads share one GIL (docs/benchmarks.md). Every world writes
its results, infos included, into its rows of shared arrays (mjcov.stepbuffers), from
which the batch is read: nothing is pickled per step. With one process,
the physics of all worlds runs in one ``mujoco.batch`` call on MuJoCo's C threads.
Gymnasium's ``make_vec("MjCoverage-v0", num_envs=n)`` builds it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from mjcov.env import CoverageEnv
from mjcov.machine import usable_cpus
from mjcov.stepbuffers import InfoSchema, StepBuffers
from mjcov.worlds import Remote, Worlds, answer, context


def _probe(kwargs: dict[str, Any]) -> tuple[InfoSchema, int]:
    """The info schema and observation size of the worlds, from one throwaway step."""
    probe = CoverageEnv(**kwargs)
    try:
        probe.reset(seed=0)
        info = probe.step(np.zeros(2, np.float32))[4]
        return InfoSchema(info), int(np.prod(probe.observation_space.shape))
    finally:
        probe.close()


class CoverageVectorEnv(gym.vector.VectorEnv):
    """``num_envs`` CoverageEnvs with Gymnasium 1.x next-step autoreset.

    After an episode ends, the next ``step`` resets that world (ignoring its action) and
    returns the first observation of the new episode with reward 0, as Gymnasium's own
    vector envs do by default. Sub-env ``i`` is seeded with ``seed + i``. Every world
    steps exactly as a single CoverageEnv would (tested), in whichever process.

    ``processes`` (default: the number of CPUs, at most ``num_envs``; 1 with a
    ``render_mode``): this process steps the first share of the worlds, each worker
    process an equal share of the rest. Workers are forked, except for rendering: a
    forked process cannot make a GL context once its parent has one, so rendering
    workers are spawned, and a script that asks for them needs the usual
    ``if __name__ == "__main__":`` guard.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": ["rgb_array"]}

    def __init__(self, num_envs: int, processes: int | None = None, **kwargs: Any) -> None:
        if not isinstance(num_envs, int) or isinstance(num_envs, bool) or num_envs < 1:
            raise ValueError(f"num_envs={num_envs!r} must be an integer >= 1")
        rendering = kwargs.get("render_mode") is not None
        procs = processes
        if procs is None:
            procs = 1 if rendering else min(usable_cpus(), num_envs)
        if not isinstance(procs, int) or isinstance(procs, bool) or not 1 <= procs <= num_envs:
            raise ValueError(f"processes={processes!r} must be an integer in [1, {num_envs}]")
        self.num_envs = num_envs
        sizes = [len(part) for part in np.array_split(np.arange(num_envs), procs)]
        bounds = np.cumsum([0] + sizes).tolist()
        schema, obs_dim = _probe(kwargs)  # bad args fail here, in this process
        ctx = context(rendering)
        self.buffers = StepBuffers(num_envs, obs_dim, schema,
                                   allocate=(lambda n: ctx.RawArray("b", n)) if procs > 1 else None)
        threads = 1 if procs > 1 else min(num_envs, usable_cpus())
        self.local = Worlds(sizes[0], threads, kwargs, self.buffers.rows(0, sizes[0]))
        self.remotes: list[Remote] = []
        self._bounds = bounds
        try:
            for a, b in zip(bounds[1:-1], bounds[2:]):
                self.remotes.append(Remote(self.buffers, (a, b), kwargs, ctx, tuple(self.remotes)))
        except BaseException:
            self.close_extras()
            raise
        single = self.local.envs[0]
        self.render_mode = single.render_mode
        self.single_observation_space = single.observation_space
        self.single_action_space = single.action_space
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)

    @property
    def envs(self) -> list[CoverageEnv]:
        """The worlds of this process (the workers' live in their processes)."""
        return self.local.envs

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        seeds = seed if isinstance(seed, list) else [
            None if seed is None else seed + i for i in range(self.num_envs)]
        if len(seeds) != self.num_envs:
            raise ValueError(f"reset got {len(seeds)} seeds for {self.num_envs} envs")
        parts = self._split(seeds)
        for remote, part in zip(self.remotes, parts[1:]):
            remote.send("reset", (part, options))
        self._gather(lambda: self.local.reset(parts[0], options))
        return self.buffers.arrays["obs"].copy(), self.buffers.batched_infos()

    def step(self, actions):
        actions = np.asarray(actions)
        if actions.shape != self.action_space.shape:
            raise ValueError(f"actions must have shape {self.action_space.shape}; "
                             f"got {actions.shape}")
        bad = np.flatnonzero(~np.isfinite(actions).all(axis=1))
        if bad.size:  # checked before any world steps, so that none steps alone
            i = int(bad[0])
            raise ValueError(f"actions[{i}]={actions[i].tolist()} must be finite; "
                             f"accepted: [-1, 1] each")
        self.buffers.arrays["actions"][:] = actions
        for remote in self.remotes:
            remote.step()
        self._gather(self.local.step)
        a = self.buffers.arrays
        return (a["obs"].copy(), a["reward"].copy(), a["terminated"].copy(),
                a["truncated"].copy(), self.buffers.batched_infos())

    def _gather(self, local: Callable[[], None]) -> None:
        """Run ``local()`` here while the workers work; then wait for every worker."""
        try:
            local()
        finally:  # every worker's answer is read, even when this process failed
            answers = [answer(r.receive) for r in self.remotes]
        for a in answers:
            if isinstance(a, BaseException):
                raise a

    def _split(self, items) -> list:
        """``items`` cut into each process's share of the worlds."""
        b = self._bounds
        return [items[lo:hi] for lo, hi in zip(b[:-1], b[1:])]

    def render(self):
        for remote in self.remotes:
            remote.send("render")
        return tuple(self.local.render() + sum((r.receive() for r in self.remotes), []))

    def close_extras(self, **kwargs: Any) -> None:
        for remote in self.remotes:
            remote.close()
        self.local.close()
