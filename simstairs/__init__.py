"""simstairs: simulation-augmented training and testing of staircase perception.

Importing simstairs (or any of its modules) changes no environment variable. MuJoCo chooses
its OpenGL back end from `MUJOCO_GL` when `mujoco` is first imported, so a program that
renders offscreen without a display sets it first, e.g. `MUJOCO_GL=egl` (Mesa EGL) in the
shell or `os.environ.setdefault("MUJOCO_GL", "egl")` before importing simstairs' renderers.
The `simstairs` command sets `MUJOCO_GL=egl` when it is unset.
"""

__version__ = "0.1.0"
