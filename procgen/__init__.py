"""procgen: procedural staircases as tagged geometry, exact ground truth and MuJoCo scenes.

Depends on numpy, trimesh and mujoco only (no torch, no open3d).
"""

import os

# Headless offscreen rendering through Mesa's EGL; must be chosen before mujoco is imported.
os.environ.setdefault("MUJOCO_GL", "egl")

from .spec import ClutterBox, SpecError, StairRanges, StairSpec, regular_spec, sample_spec  # noqa: E402

__all__ = ["ClutterBox", "SpecError", "StairRanges", "StairSpec", "regular_spec", "sample_spec"]
