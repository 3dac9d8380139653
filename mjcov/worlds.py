"""Groups of worlds stepped together: in this process, or in a worker process.

``Worlds`` steps some CoverageEnvs with next-step autoreset, their physics in one
``mujoco.batch`` call when it has several C threads to use (mjcov.batchphysics).
``Remote`` runs a ``Worlds`` in a worker process: commands and info dicts go through a
pipe, actions and step results through shared memory. Both ends poll briefly before they
block, because a vCPU that goes idle between two env steps is slow to wake on these VMs
(docs/benchmarks.md).
"""

from __future__ import annotations

import multiprocessing as mp
import pickle
import signal
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from mjcov.batchphysics import BatchPhysics
from mjcov.env import CoverageEnv

WORKER_TIMEOUT_S = 120.0
"""Longest wait for a worker process's answer before the vector env gives up."""


class Worlds:
    """Some CoverageEnvs in this process, with next-step autoreset.

    With ``nthread`` > 1 their physics runs in one ``mujoco.batch`` call on that many C
    threads (mjcov.batchphysics); with 1, each world steps on its own, which is faster
    for one thread (no batch state copies)."""

    def __init__(self, num: int, nthread: int, kwargs: dict[str, Any]) -> None:
        self.envs = [CoverageEnv(**kwargs) for _ in range(num)]
        self.physics = BatchPhysics(self.envs, nthread) if nthread > 1 else None
        self.done = np.zeros(num, dtype=bool)

    def reset(self, seeds: list[int | None], options: dict | None):
        results = [env.reset(seed=s, options=options) for env, s in zip(self.envs, seeds)]
        if self.physics is not None:
            self.physics.load(list(range(len(self.envs))))
        self.done[:] = False
        return np.stack([r[0] for r in results]), [r[1] for r in results]

    def step(self, actions: np.ndarray):
        """(obs, rewards, terminated, truncated, infos) with next-step autoreset."""
        results, resets = self._step_live(actions), []
        for i, env in enumerate(self.envs):
            if self.done[i]:
                obs, info = env.reset()
                results[i] = (obs, 0.0, False, False, info)
                resets.append(i)
        if resets and self.physics is not None:
            self.physics.load(resets)
        terminated = np.array([r[2] for r in results], dtype=bool)
        truncated = np.array([r[3] for r in results], dtype=bool)
        self.done = terminated | truncated
        return (np.stack([r[0] for r in results]), np.array([r[1] for r in results]),
                terminated, truncated, [r[4] for r in results])

    def _step_live(self, actions: np.ndarray) -> list:
        """Step the worlds that are not done; None for the others."""
        live = [i for i in range(len(self.envs)) if not self.done[i]]
        if self.physics is None:
            out = {i: self.envs[i].step(actions[i]) for i in live}
        else:
            controls = {i: self.envs[i].begin_step(actions[i]) for i in live}
            unstable = self.physics.step(controls) if controls else {}
            out = {i: self.envs[i].finish_step(unstable[i]) for i in live}
        return [out.get(i) for i in range(len(self.envs))]

    def render(self) -> list:
        return [env.render() for env in self.envs]

    def close(self) -> None:
        for env in self.envs:
            env.close()


_SHARED = (("actions", np.float32, 2), ("obs", np.float32, None), ("reward", np.float64, 1),
           ("terminated", np.bool_, 1), ("truncated", np.bool_, 1))
"""(name, dtype, width per world; None: the observation size) of the shared arrays."""


def _views(raws: dict[str, Any], num: int, obs_dim: int) -> dict[str, np.ndarray]:
    """numpy views of the shared buffers: actions in, step results out."""
    out = {}
    for name, dtype, width in _SHARED:
        shape = (num,) if width == 1 else (num, width or obs_dim)
        out[name] = np.frombuffer(raws[name], dtype=dtype).reshape(shape)
    return out


SPIN_S = 0.002
"""Seconds a process polls its pipe before it blocks: a vCPU that goes idle between two
env steps is slow to wake on these VMs (docs/benchmarks.md)."""


def _spin(conn) -> None:
    """Poll ``conn`` for up to SPIN_S, so that an answer due soon is caught awake."""
    end = time.perf_counter() + SPIN_S
    while not conn.poll(0) and time.perf_counter() < end:
        pass


def _serve(conn, parent_ends: list, raws: dict[str, Any], num: int, obs_dim: int,
           kwargs: dict[str, Any]) -> None:
    """A worker process: runs its Worlds on commands from ``conn`` until 'close'.

    Arrays travel through shared memory; only the info dicts go through the pipe. Ctrl-C
    is the parent's to handle (it closes the worker); a parent that dies closes the pipe,
    and the worker ends quietly."""
    for end in parent_ends:  # a forked child holds the parent's ends too: no EOF without this
        end.close()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # not a handler inherited from the parent
    try:
        worlds, io = Worlds(num, 1, kwargs), _views(raws, num, obs_dim)
    except BaseException as exc:  # reported to the parent, which raises it
        conn.send(("error", f"{type(exc).__name__}: {exc}"))
        return
    conn.send(("ok", None))
    while True:
        try:
            _spin(conn)
            cmd, arg = conn.recv()
        except (EOFError, OSError):  # the parent is gone
            worlds.close()
            return
        try:
            if cmd == "close":
                worlds.close()
                conn.send(("ok", None))
                return
            if cmd == "render":
                conn.send(("ok", worlds.render()))
                continue
            if cmd == "reset":
                io["obs"][:], infos = worlds.reset(*arg)
            elif cmd != "step":
                raise RuntimeError(f"unknown command {cmd!r}")
            else:
                io["obs"][:], io["reward"][:], io["terminated"][:], io["truncated"][:], infos = (
                    worlds.step(io["actions"]))
            conn.send(("ok", infos))
        except BaseException as exc:
            conn.send(("error", _portable(exc)))


def _portable(exc: BaseException) -> BaseException:
    """The exception itself where it pickles (a ValueError stays a ValueError)."""
    try:
        pickle.dumps(exc)
        return exc
    except Exception:
        return RuntimeError(f"{type(exc).__name__}: {exc}")


class Remote:
    """Worlds in a worker process: a pipe for commands and infos, shared arrays for the rest."""

    def __init__(self, num: int, obs_dim: int, kwargs: dict[str, Any],
                 others: tuple["Remote", ...] = ()) -> None:
        """``others``: the workers started before this one, whose pipe ends it closes."""
        # fork where there is one: spawn would re-import the user's __main__, which breaks
        # scripts without an ``if __name__ == "__main__"`` guard. The child only builds
        # its own worlds; it uses nothing of the parent's threads. But a forked child
        # cannot make a GL context once the parent has one: renderers start clean.
        rendering = kwargs.get("render_mode") is not None
        fork = "fork" in mp.get_all_start_methods() and not rendering
        ctx = mp.get_context("fork" if fork else "spawn")
        raws = {name: ctx.RawArray("b", num * (width or obs_dim) * np.dtype(dtype).itemsize)
                for name, dtype, width in _SHARED}
        self.io = _views(raws, num, obs_dim)
        self.conn, child = ctx.Pipe()
        ends = [self.conn, *(r.conn for r in others)]
        self.proc = ctx.Process(target=_serve, args=(child, ends, raws, num, obs_dim, kwargs),
                                daemon=True, name="mjcov-vector-worker")
        self.proc.start()
        child.close()
        self.receive()

    def send(self, cmd: str, arg: Any = None) -> None:
        self.conn.send((cmd, arg))

    def step(self, actions: np.ndarray) -> None:
        self.io["actions"][:] = actions
        self.send("step")

    def receive(self) -> Any:
        _spin(self.conn)
        if not self.conn.poll(WORKER_TIMEOUT_S):
            raise RuntimeError(f"the vector env's worker process gave no answer in "
                               f"{WORKER_TIMEOUT_S:g} s")
        try:
            status, out = self.conn.recv()
        except EOFError:
            raise RuntimeError("the vector env's worker process died") from None
        if status == "error":
            if isinstance(out, BaseException):
                out.add_note("(raised in the vector env's worker process)")
                raise out
            raise RuntimeError(f"in the vector env's worker process: {out}")
        return out

    def results(self) -> tuple:
        """The last step's (obs, rewards, terminated, truncated, infos): views of the
        shared arrays, valid until the next command (the vector env concatenates them)."""
        infos = self.receive()
        io = self.io
        return io["obs"], io["reward"], io["terminated"], io["truncated"], infos

    def close(self) -> None:
        if self.proc.is_alive():
            try:
                self.send("close")
                self.receive()
            except (RuntimeError, OSError):
                pass
        self.proc.join(timeout=5)
        if self.proc.is_alive():
            self.proc.terminate()
        self.conn.close()


def answer(fetch: Callable[[], Any]) -> Any:
    """fetch(), or the exception it raised (so that every worker is read before raising)."""
    try:
        return fetch()
    except Exception as exc:
        return exc
