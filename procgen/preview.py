"""An overview picture of a scene (MuJoCo offscreen; headless with MUJOCO_GL=egl)."""

from __future__ import annotations

import math

import numpy as np

from .geometry import StairGeometry


import mujoco


def render_preview(model: mujoco.MjModel, geom: StairGeometry, width: int = 960,
                   height: int = 640) -> np.ndarray:
    """(H, W, 3) uint8 view from the front-left of the stair, looking at its middle.

    Needs an OpenGL context: without a display, set `MUJOCO_GL=egl` (or osmesa) before
    `mujoco` is first imported; this package does not set it."""
    pts = np.array([b.center for b in geom.boxes if b.name.split("_")[0] in
                    ("tread", "landing", "riser")])
    centre = pts.mean(0) if len(pts) else geom.T_world_stair[:3, 3]
    span = float(np.ptp(pts, axis=0).max()) if len(pts) else 3.0
    yaw = math.atan2(geom.T_world_stair[1, 0], geom.T_world_stair[0, 0])
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = centre
    cam.distance = 1.4 * span + 1.5
    # azimuth 0 looks along +x: stand in front of the first riser, a little to the side, above
    cam.azimuth = math.degrees(yaw) - 25
    cam.elevation = -35
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    with mujoco.Renderer(model, height, width) as r:
        r.update_scene(data, camera=cam)
        return r.render().copy()
