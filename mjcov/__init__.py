"""mjcov: coverage path planning in MuJoCo physics, learned with TD3.

Importing the package registers the Gymnasium environment ``MjCoverage-v0``.
"""

from __future__ import annotations

import os

# Offscreen rendering through EGL works on CPU-only machines (Mesa's llvmpipe); it must be
# chosen before mujoco is first imported. A user's own MUJOCO_GL wins.
os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"

ENV_ID = "MjCoverage-v0"


def _register() -> None:
    import gymnasium

    if ENV_ID not in gymnasium.registry:
        gymnasium.register(
            id=ENV_ID,
            entry_point="mjcov.env:CoverageEnv",
            vector_entry_point="mjcov.vector:CoverageVectorEnv",
            disable_env_checker=False,
        )


_register()
