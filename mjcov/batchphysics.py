"""The physics of many worlds in one ``mujoco.batch`` call, off the GIL.

Python threads cannot help here: on these VMs a per-step hand-off between threads costs
as much as the physics it hands off (measured: lockstep threads gave no speed-up), while
``mujoco.batch`` runs its own C thread pool. Each world keeps its own MjData for sensing;
after a batch step its simulation is copied into it (``get_data``, about 5 us).
"""

from __future__ import annotations

import mujoco
from mujoco import batch as mjbatch

from mjcov.env import CoverageEnv

_STATE = mujoco.mjtState.mjSTATE_INTEGRATION


class BatchPhysics:
    """Steps the physics of ``envs`` together; ``load`` after any of them resets."""

    def __init__(self, envs: list[CoverageEnv], nthread: int) -> None:
        self.envs, self.nthread = envs, nthread
        self.batch: mjbatch.Batch | None = None

    def load(self, ids: list[int]) -> None:
        """Take the worlds ``ids`` (just reset: a new model each) into the batch."""
        models = [e.model for e in self.envs]
        if self.batch is None:
            self.batch = mjbatch.Batch(models[0], len(self.envs), self.nthread, persistent=True)
        try:
            self.batch.set_models(models)
        except ValueError as exc:  # worlds of different sizes (e.g. obstacle counts)
            raise ValueError(f"the vector env's worlds must have the same sizes ({exc})") from None
        for i in ids:
            env = self.envs[i]
            mujoco.mj_getState(env.model, env.data, self.batch.state[i], _STATE)
        self.batch.forward(ids=ids)
        self._ctrl = self.batch.bind("ctrl")

    def step(self, controls: dict[int, tuple[float, float]]) -> dict[int, bool]:
        """Step the worlds in ``controls`` by their frame skip; world -> diverged."""
        ids = sorted(controls)
        marks = {i: self.envs[i].sim.set_controls(*controls[i]) for i in ids}
        ctrl = self._ctrl
        for i in ids:  # the state rows hold the rest: each step ends by copying them out
            ctrl[i] = self.envs[i].data.ctrl
        self.batch.step(ids=ids if len(ids) < len(self.envs) else None,
                        nstep=self.envs[0].frame_skip)
        out = {}
        for i in ids:
            env = self.envs[i]
            self.batch.get_data(i, data=env.data)
            out[i] = env.sim.after_physics(marks[i])
        return out
