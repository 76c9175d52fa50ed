"""simstairs.procgen: procedural staircases as tagged geometry, exact ground truth and MuJoCo scenes.

Depends on numpy, trimesh and mujoco only (no torch, no open3d). The folder is the top-level
`procgen/` of the repository, installed as the subpackage `simstairs.procgen` (see
pyproject.toml); import it as `simstairs.procgen`.

Importing it sets no environment variable: MuJoCo chooses its OpenGL back end from
`MUJOCO_GL` when `mujoco` is first imported, so a program that renders headless (e.g.
`simstairs.procgen.preview`) sets `MUJOCO_GL=egl` before that import (the `simstairs` command
does).
"""

from .spec import ClutterBox, SpecError, StairRanges, StairSpec, regular_spec, sample_spec

__all__ = ["ClutterBox", "SpecError", "StairRanges", "StairSpec", "regular_spec", "sample_spec"]
