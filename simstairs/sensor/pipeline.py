"""One labeled cloud of a given staircase from a given camera pose (no sampling)."""

from __future__ import annotations

import numpy as np

from simstairs.procgen.geometry import build_geometry
from simstairs.procgen.spec import StairSpec
from simstairs.procgen.truth import stair_truth
from simstairs.sensor.camera import intrinsics
from simstairs.sensor.cloud import LabeledCloud, make_cloud
from simstairs.sensor.config import SensorConfig
from simstairs.sensor.render import make_renderer, scene_model
from simstairs.sensor.viewpoint import Viewpoint


def render_cloud(spec: StairSpec, vp: Viewpoint, sensor: SensorConfig, n_points: int,
                 rng: np.random.Generator, backend: str = "mujoco", renderer=None,
                 keep_depth: bool = False) -> tuple[LabeledCloud, object]:
    """Render `spec` from `vp` with `sensor`; returns the cloud and the renderer (pass it back
    in to reuse its GL context for the next scene)."""
    geom = build_geometry(spec)
    sm = scene_model(geom, intrinsics(sensor.camera))
    if renderer is None:
        renderer = make_renderer(backend, sm)
    else:
        renderer.set_scene(sm)
    out = renderer.render(vp.T_world_cam)
    cloud = make_cloud(out, sm, stair_truth(spec), vp, sensor.noise, sensor.camera.baseline_m,
                       n_points, rng, keep_depth=keep_depth)
    return cloud, renderer
