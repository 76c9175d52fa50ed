"""simstairs: simulation-augmented training and testing of staircase perception."""

import os

# Headless offscreen rendering through Mesa's EGL; must be chosen before mujoco is imported.
os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"
