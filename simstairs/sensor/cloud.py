"""From a rendered, noised depth frame to a `LabeledCloud` with exact per-point truth."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from simstairs.procgen.geometry import RISER, TREAD
from simstairs.procgen.spec import MATERIALS
from simstairs.procgen.truth import StairTruth, approach_step_maps
from simstairs.sensor.camera import Intrinsics
from simstairs.sensor.noise import NoiseConfig, sample_valid_pixels
from simstairs.sensor.render import RenderOut, SceneModel, hit_labels
from simstairs.sensor.viewpoint import Viewpoint


class CloudError(ValueError):
    """A frame that cannot give the requested cloud (e.g. fewer valid pixels than N)."""


@dataclass(frozen=True)
class LabeledCloud:
    """One labeled point cloud in the camera optical frame (x right, y down, z forward).

    points: (N, 3) float32, metres, noisy sensor points; cls: (N,) uint8 semantic class;
    step: (N,) int16 step index in approach order (1 = the first step the robot would step
    onto; tread and riser points only, else 0); normals: (N, 3) float32 exact unit surface
    normals; pixels: (N, 2) int32 (u, v); flying: (N,) bool mixed-depth pixels;
    T_world_cam: (4, 4) float64; up_cam: (3,) gravity-up in the camera frame;
    truth: StairTruth in the camera frame, steps renumbered in approach order;
    visible_center: (S, 3) float64 mean exact position of each step's tread points in this
    cloud (NaN where none); visible_count: (S,) int number of them;
    depth_mm: (H, W) uint16 noisy depth image (0 = invalid) or None.
    """

    points: np.ndarray
    cls: np.ndarray
    step: np.ndarray
    normals: np.ndarray
    pixels: np.ndarray
    flying: np.ndarray
    T_world_cam: np.ndarray
    up_cam: np.ndarray
    intr: Intrinsics
    truth: StairTruth
    visible_center: np.ndarray
    visible_count: np.ndarray
    approach: str
    stand_k: int
    depth_mm: np.ndarray | None = None

    @property
    def label(self) -> np.ndarray:
        """The paper's per-point label: step index on treads, else 0. (N,) int16."""
        return np.where(self.cls == TREAD, self.step, 0).astype(np.int16)

    @property
    def num_points(self) -> int:
        return len(self.points)

    @property
    def num_visible_treads(self) -> int:
        return int(((self.visible_count > 0) & ~self.truth.is_landing).sum())


def ahead_tread_pixels(render: RenderOut, sm: SceneModel, vp: Viewpoint,
                       depth_range_m: tuple[float, float] = (0.0, float("inf"))) -> int:
    """Pixels showing a tread slab of a step ahead of the robot (the 'sees a tread' check),
    counting only clean depths inside `depth_range_m` (the sensor's working range: a tread
    closer than its minimum range gives no points)."""
    tread_map, _ = approach_step_maps(sm.geometry.spec.num_steps, vp.approach, vp.stand_k)
    ok = (sm.labels.cls_top == TREAD) & (tread_map[sm.labels.step] > 0)
    g = render.geom_id
    hit = g >= 0
    z = render.depth_m[hit]
    return int((ok[g[hit]] & (z >= depth_range_m[0]) & (z <= depth_range_m[1])).sum())


def make_cloud(render: RenderOut, sm: SceneModel, truth_world: StairTruth, vp: Viewpoint,
               noise: NoiseConfig, baseline_m: float, n_points: int, rng: np.random.Generator,
               keep_depth: bool = False) -> LabeledCloud:
    """Noise the clean render, pick `n_points` valid pixels uniformly and label them exactly.

    The noise is evaluated at the pixels of the pick (`sample_valid_pixels`), and on the
    whole frame only with `keep_depth`; the cloud is the same either way."""
    intr = sm.intr
    gid = render.geom_id
    # material per geom, and -1 (none) for pixels without one (the last entry)
    geom_material = np.append(sm.labels.material, -1)
    noisy = sample_valid_pixels(
        render.depth_m, intr, baseline_m, noise, rng, n_points, candidates=gid >= 0,
        material_at=lambda i: geom_material[gid.ravel()[i]], material_names=MATERIALS,
        depth_image=keep_depth)
    if len(noisy.idx) < n_points:
        raise CloudError(f"n_points={n_points} is larger than the {len(noisy.idx)} valid "
                         f"pixels of this frame")
    idx = noisy.idx
    v, u = np.divmod(idx, intr.width)
    rays = np.stack([(u - intr.cx) / intr.fx, (v - intr.cy) / intr.fy, np.ones(len(u))], axis=1)
    z_noisy = noisy.depth_m.astype(np.float64)
    z_clean = render.depth_m.ravel()[idx].astype(np.float64)
    T = vp.T_world_cam
    R, t = T[:3, :3], T[:3, 3]
    clean_cam = rays * z_clean[:, None]
    hits = hit_labels(sm.geometry, sm.labels, gid.ravel()[idx], clean_cam @ R.T + t)
    tread_map, riser_map = approach_step_maps(truth_world.num_steps, vp.approach, vp.stand_k)
    step = np.where(hits.cls == TREAD, tread_map[hits.step],
                    np.where(hits.cls == RISER, riser_map[hits.step], 0)).astype(np.int16)
    T_cam_world = np.linalg.inv(T)
    truth = truth_world.for_approach(vp.approach, vp.stand_k).transformed(T_cam_world, "camera")
    S = truth.num_steps
    on_tread = hits.cls == TREAD
    step_t = step[on_tread]
    count = np.bincount(step_t, minlength=S + 1)[1:S + 1]
    centre = np.full((S, 3), np.nan)
    seen = count > 0
    for a in range(3):
        sums = np.bincount(step_t, weights=clean_cam[on_tread, a], minlength=S + 1)[1:S + 1]
        centre[seen, a] = sums[seen] / count[seen]
    depth_mm = None
    if keep_depth:
        depth_mm = np.clip(np.round(noisy.depth_image * 1000.0), 0, 65535).astype(np.uint16)
    return LabeledCloud(
        points=(rays * z_noisy[:, None]).astype(np.float32), cls=hits.cls, step=step,
        normals=(hits.normal_world @ R).astype(np.float32),  # R^T n, world -> camera
        pixels=np.stack([u, v], axis=1).astype(np.int32), flying=noisy.flying,
        T_world_cam=T.copy(), up_cam=R.T @ np.array([0.0, 0.0, 1.0]), intr=intr, truth=truth,
        visible_center=centre, visible_count=count.astype(np.int64), approach=vp.approach,
        stand_k=vp.stand_k, depth_mm=depth_mm)
