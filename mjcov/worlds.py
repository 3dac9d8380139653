"""Groups of worlds stepped together: in this process, or in a worker process.

``Worlds`` steps some CoverageEnvs with next-step autoreset, their physics in one
``mujoco.batch`` call when it has several C threads to use (mjcov.batchphysics).
``Remote`` runs a ``Worlds`` in a worker process: a step is one semaphore each way, its
actions, results and infos in shared memory (mjcov.stepbuffers); other commands and
errors go through a pipe. Both ends poll briefly before they block, because a vCPU that
goes idle between two env steps is slow to wake on these VMs (docs/benchmarks.md).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import pickle
import signal
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from mjcov.batchphysics import BatchPhysics
from mjcov.env import CoverageEnv
from mjcov.stepbuffers import InfoSchema, Rows, StepBuffers

WORKER_TIMEOUT_S = 120.0
"""Longest wait for a worker process's answer before the vector env gives up."""


class Worlds:
    """Some CoverageEnvs in this process, with next-step autoreset, writing their results
    into ``rows`` (mjcov.stepbuffers: shared with the vector env when in a worker).

    With ``nthread`` > 1 their physics runs in one ``mujoco.batch`` call on that many C
    threads (mjcov.batchphysics); with 1, each world steps on its own, which is faster
    for one thread (no batch state copies)."""

    def __init__(self, num: int, nthread: int, kwargs: dict[str, Any], rows: Rows) -> None:
        self.envs = [CoverageEnv(**kwargs) for _ in range(num)]
        self.physics = BatchPhysics(self.envs, nthread) if nthread > 1 else None
        self.done = np.zeros(num, dtype=bool)
        self.rows = rows

    def reset(self, seeds: list[int | None], options: dict | None) -> None:
        for i, (env, seed) in enumerate(zip(self.envs, seeds)):
            obs, info = env.reset(seed=seed, options=options)
            self.rows.write(i, obs, 0.0, False, False, info)
        if self.physics is not None:
            self.physics.load(list(range(len(self.envs))))
        self.done[:] = False

    def step(self) -> None:
        """Step every world on its row's action (a world that ended resets instead)."""
        actions, rows = self.rows.actions, self.rows
        ended = np.flatnonzero(self.done).tolist()
        live = np.flatnonzero(~self.done).tolist()
        if self.physics is None:
            results = ((i, self.envs[i].step(actions[i])) for i in live)
        else:
            controls = {i: self.envs[i].begin_step(actions[i]) for i in live}
            unstable = self.physics.step(controls) if controls else {}
            results = ((i, self.envs[i].finish_step(unstable[i])) for i in live)
        for i, (obs, reward, term, trunc, info) in results:
            rows.write(i, obs, reward, term, trunc, info)
            self.done[i] = term or trunc
        for i in ended:
            obs, info = self.envs[i].reset()
            rows.write(i, obs, 0.0, False, False, info)
            self.done[i] = False
        if ended and self.physics is not None:
            self.physics.load(ended)

    def render(self) -> list:
        return [env.render() for env in self.envs]

    def close(self) -> None:
        for env in self.envs:
            env.close()


SPIN_S = 0.002
"""Seconds a process polls for its next command or answer before it blocks: a vCPU that
goes idle between two env steps is slow to wake on these VMs (docs/benchmarks.md)."""

_STEP, _PIPE = 0, 1
"""Commands: step on the shared actions; read a command from the pipe."""
_OK, _ERROR, _ANSWER = 0, 1, 2
"""Answers: done (results in shared memory); an exception in the pipe; a value in it."""


def _wait(sem, alive: Callable[[], bool], timeout: float) -> bool:
    """Acquire ``sem``: poll for SPIN_S, then block in short slices while ``alive()``.
    False if ``alive()`` turned false or ``timeout`` seconds passed."""
    end = time.perf_counter() + SPIN_S
    while time.perf_counter() < end:
        if sem.acquire(False):
            return True
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if sem.acquire(True, 0.25):
            return True
        if not alive():
            return False
    return False


def _serve(conn, parent_ends: list, link: dict[str, Any], raws: dict[str, Any],
           rows: tuple[int, int], spec: tuple[int, int, InfoSchema],
           kwargs: dict[str, Any]) -> None:
    """A worker process: runs its Worlds until 'close' or until its parent is gone.

    A step is a semaphore each way, its arrays in shared memory; other commands, and
    errors, go through the pipe. Ctrl-C is the parent's to handle (it closes the worker)."""
    for end in parent_ends:  # a forked child holds the parent's ends too: no EOF without this
        end.close()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # not a handler inherited from the parent
    parent, codes = os.getppid(), np.frombuffer(link["codes"], dtype=np.int32)
    go, done = link["go"], link["done"]

    def reply(code: int, payload: Any = None) -> None:
        if code != _OK:
            conn.send(payload)
        codes[1] = code
        done.release()

    try:
        buffers = StepBuffers(*spec, raws=raws)
        worlds = Worlds(rows[1] - rows[0], 1, kwargs, buffers.rows(*rows))
    except BaseException as exc:  # reported to the parent, which raises it
        reply(_ERROR, RuntimeError(f"{type(exc).__name__}: {exc}"))
        return
    reply(_OK)
    while _wait(go, lambda: os.getppid() == parent, float("inf")):
        try:
            if codes[0] == _STEP:
                worlds.step()
                reply(_OK)
                continue
            cmd, arg = conn.recv()
            if cmd == "close":
                break
            if cmd == "render":
                reply(_ANSWER, worlds.render())
            elif cmd == "reset":
                worlds.reset(*arg)
                reply(_OK)
            else:
                raise RuntimeError(f"unknown command {cmd!r}")
        except (EOFError, OSError):  # the parent is gone
            break
        except BaseException as exc:
            reply(_ERROR, _portable(exc))
    worlds.close()
    if os.getppid() == parent:
        reply(_OK)


def _portable(exc: BaseException) -> BaseException:
    """The exception itself where it pickles (a ValueError stays a ValueError)."""
    try:
        pickle.dumps(exc)
        return exc
    except Exception:
        return RuntimeError(f"{type(exc).__name__}: {exc}")


def context(rendering: bool):
    """The multiprocessing context for workers: fork where there is one (spawn would
    re-import the user's __main__, which breaks scripts without an ``if __name__ ==
    "__main__"`` guard), but spawn for rendering: a forked child cannot make a GL context
    once its parent has one."""
    fork = "fork" in mp.get_all_start_methods() and not rendering
    return mp.get_context("fork" if fork else "spawn")


class Remote:
    """Worlds ``rows`` of ``buffers`` stepped in a worker process."""

    def __init__(self, buffers: StepBuffers, rows: tuple[int, int], kwargs: dict[str, Any],
                 ctx, others: tuple["Remote", ...] = ()) -> None:
        """``others``: the workers started before this one, whose pipe ends it closes;
        ``buffers`` must have been allocated in ``ctx``'s shared memory."""
        self.link = {"go": ctx.Semaphore(0), "done": ctx.Semaphore(0),
                     "codes": ctx.RawArray("i", 2)}  # [command, answer]
        self.codes = np.frombuffer(self.link["codes"], dtype=np.int32)
        self.conn, child = ctx.Pipe()
        ends = [self.conn, *(r.conn for r in others)]
        spec = (buffers.num, buffers.obs_dim, buffers.schema)
        self.proc = ctx.Process(target=_serve, daemon=True, name="mjcov-vector-worker",
                                args=(child, ends, self.link, buffers.raws, rows, spec, kwargs))
        self.proc.start()
        child.close()
        self.receive()

    def send(self, cmd: str, arg: Any = None) -> None:
        """A command through the pipe (reset, render, close); ``receive`` its answer."""
        self.conn.send((cmd, arg))
        self.codes[0] = _PIPE
        self.link["go"].release()

    def step(self) -> None:
        """Step on the actions already in the shared rows; ``receive`` when done."""
        self.codes[0] = _STEP
        self.link["go"].release()

    def receive(self) -> Any:
        """Wait for the answer to the last command: None, or what it sent back."""
        if not _wait(self.link["done"], self.proc.is_alive, WORKER_TIMEOUT_S):
            if not self.proc.is_alive():
                raise RuntimeError("the vector env's worker process died")
            raise RuntimeError(f"the vector env's worker process gave no answer in "
                               f"{WORKER_TIMEOUT_S:g} s")
        code = int(self.codes[1])
        if code == _OK:
            return None
        out = self.conn.recv()
        if code == _ERROR:
            out.add_note("(raised in the vector env's worker process)")
            raise out
        return out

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
