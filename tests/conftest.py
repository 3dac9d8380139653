"""Test set-up: offscreen rendering through EGL, chosen before mujoco is imported."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
