import os

# Headless MuJoCo rendering (Mesa EGL); set before any test module imports mujoco.
os.environ.setdefault("MUJOCO_GL", "egl")
