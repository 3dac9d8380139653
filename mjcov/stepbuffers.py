"""The step results of many worlds in fixed arrays that processes can share.

A vector env's worlds write their observations, rewards, episode flags and info values
straight into rows of these arrays, in whichever process they live, and the vector env
reads its batch from them: nothing is pickled or concatenated per step. The info dicts
become one column per key (``InfoSchema``, taken from a sample step's info) with a
presence mask, which is Gymnasium's batched-info format already. Pure numpy.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

Allocate = Callable[[int], Any]
"""Returns a writable buffer of that many bytes (e.g. a multiprocessing RawArray)."""


class InfoSchema:
    """Key, dtype and shape of each info value, in a fixed order.

    dtypes follow Gymnasium's ``VectorEnv._add_info``: a Python int, float or bool, or a
    numpy scalar, batches to an array of its type; an array to a stacked array."""

    def __init__(self, sample: dict[str, Any]) -> None:
        fields = []
        for key, value in sample.items():
            if isinstance(value, np.ndarray):
                fields.append((key, value.dtype, value.shape))
            elif type(value) in (int, float, bool) or isinstance(value, np.number):
                fields.append((key, np.dtype(type(value)), ()))
            else:
                raise TypeError(f"info[{key!r}] is a {type(value).__name__}: the vector env "
                                f"batches only numbers, booleans and numpy arrays")
        self.fields = tuple(fields)
        self.keys = tuple(f[0] for f in fields)
        self.index = {k: j for j, k in enumerate(self.keys)}


class StepBuffers:
    """Per-world rows of actions, step results and info columns for ``num`` worlds.

    Scalar info values of one dtype share one (keys, num) block, so that a batch of
    infos is a handful of copies, each key a row of one (Gymnasium wants a fresh array
    per key; a row of a fresh copy is one)."""

    def __init__(self, num: int, obs_dim: int, schema: InfoSchema,
                 allocate: Allocate | None = None, raws: dict[str, Any] | None = None) -> None:
        """Allocate the arrays (``allocate``, default: private memory), or view ``raws``:
        the buffers of another StepBuffers, e.g. in a worker process."""
        self.num, self.obs_dim, self.schema = num, obs_dim, schema
        shapes = {"actions": ((num, 2), np.float64), "obs": ((num, obs_dim), np.float32),
                  "reward": ((num,), np.float64), "terminated": ((num,), np.bool_),
                  "truncated": ((num,), np.bool_),
                  "present": ((len(schema.keys), num), np.bool_)}
        place = []  # each key's (array name, row in it, or None for an array of its own)
        for key, dtype, shape in schema.fields:
            if shape:
                shapes[f"info:{key}"] = ((num, *shape), dtype)
                place.append((f"info:{key}", None))
            else:
                name = f"info:{dtype.str}"
                count = shapes[name][0][0] if name in shapes else 0
                shapes[name] = ((count + 1, num), dtype)
                place.append((name, count))
        if raws is None:
            alloc = allocate or bytearray
            raws = {name: alloc(max(1, int(np.prod(shape)) * np.dtype(dtype).itemsize))
                    for name, (shape, dtype) in shapes.items()}
        self.raws = raws
        self.arrays = {name: np.frombuffer(raws[name], dtype=dtype,
                                           count=int(np.prod(shape))).reshape(shape)
                       for name, (shape, dtype) in shapes.items()}
        self._names = list(enumerate(zip(schema.keys, [f"_{k}" for k in schema.keys], place)))
        self._info_arrays = sorted({name for name, _ in place})
        self.columns = [self.arrays[name] if row is None else self.arrays[name][row]
                        for name, row in place]

    def rows(self, start: int, stop: int) -> "Rows":
        """A writer for the worlds ``start`` to ``stop - 1``."""
        return Rows(self, start, stop)

    def batched_infos(self) -> dict[str, Any]:
        """The infos as Gymnasium batches them: ``key`` and its mask ``_key`` (copies)."""
        copies = {name: self.arrays[name].copy() for name in self._info_arrays}
        present = self.arrays["present"].copy()
        seen = present.any(axis=1)
        out: dict[str, Any] = {}
        for j, (key, mask_key, (name, row)) in self._names:
            if seen[j]:
                out[key] = copies[name] if row is None else copies[name][row]
                out[mask_key] = present[j]
        return out


class Rows:
    """Writes the step results of some consecutive worlds into their rows."""

    def __init__(self, buffers: StepBuffers, start: int, stop: int) -> None:
        self.buffers = buffers
        self.arrays = {name: buffers.arrays[name][start:stop]
                       for name in ("actions", "obs", "reward", "terminated", "truncated")}
        self.arrays["present"] = buffers.arrays["present"][:, start:stop]  # (keys, worlds)
        self.columns = [c[start:stop] for c in buffers.columns]
        self._full = np.ones(len(buffers.schema.keys), dtype=bool)

    @property
    def actions(self) -> np.ndarray:
        return self.arrays["actions"]

    def write(self, i: int, obs: np.ndarray, reward: float, terminated: bool, truncated: bool,
              info: dict[str, Any]) -> None:
        """World ``i`` (counted from ``start``): one step's (or reset's) results."""
        a = self.arrays
        a["obs"][i], a["reward"][i], a["terminated"][i], a["truncated"][i] = (
            obs, reward, terminated, truncated)
        schema, columns = self.buffers.schema, self.columns
        if tuple(info) == schema.keys:  # the common case: a step's info, every key in order
            a["present"][:, i] = self._full
            for column, value in zip(columns, info.values()):
                column[i] = value
            return
        index = schema.index
        present = np.zeros(len(index), dtype=bool)
        for key, value in info.items():
            j = index.get(key)
            if j is None:
                raise KeyError(f"info key {key!r} is not in the vector env's schema "
                               f"{list(index)}")
            columns[j][i], present[j] = value, True
        for j in np.flatnonzero(~present):
            columns[j][i] = 0  # as Gymnasium's batching leaves a missing key
        a["present"][:, i] = present
