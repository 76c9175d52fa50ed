"""Gravity-up from a camera cloud alone (no IMU), for any segmenter that needs it.

The learning-free baseline's own up search (`planes.estimate_up` then the normal shared by
the horizontal planes found with it, `planes.pooled_up`) as a stage of its own: every
visible upward surface (floor, treads, landings) faces the camera and shares one normal,
while risers and walls facing the camera and ceilings point outside a cone of
`UP_PRIOR_DEG` about the camera's -y (so the estimate holds for cameras pitched down by up
to about that angle). The PointNet++ segmenter rotates a cloud by this estimate when no
up is given, so that the net sees the gravity-aligned clouds it was trained on.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import UP_PRIOR_DEG, UP_SUPPORT_DEG, BaselineConfig, as_config
from .planes import CAM_UP, estimate_normals, estimate_up, extract_planes, pooled_up, voxel_downsample

__all__ = ["UpEstimate", "estimate_cloud_up", "up_and_planes", "UP_VOXEL_M"]

#: voxel edge (m) the cloud is thinned to before its normals: the up needs the large level
#: surfaces, not every point (the normals' 10 neighbours then span ~15 cm)
UP_VOXEL_M = 0.05


@dataclass(frozen=True, eq=False)
class UpEstimate:
    """up: (3,) unit gravity-up estimate in the points' frame (the camera optical frame).
    source: "estimated", or "camera" when the cloud shows no level surface facing the
    camera (then up is the camera's -y and `note` says so). num_planes: level planes the
    estimate pooled (found with the search's up); support: point normals within the up search's support cone."""

    up: np.ndarray
    source: str
    num_planes: int
    support: int
    note: str = ""


def up_and_planes(points: np.ndarray, normals: np.ndarray, cfg: BaselineConfig,
                  rng: np.random.Generator, replan: bool = True):
    """(up (3,), the level planes extracted with it, normal support) of camera-frame points
    (N, 3) with camera-oriented normals (N, 3): the search's up, refined to the planes'
    pooled normal and the planes extracted again with it (none found, or a pooled normal
    further than UP_SUPPORT_DEG from the search's: the search's up and its planes).
    replan=False skips that second extraction (the planes returned are the first ones): for
    callers that need the up alone."""
    u0, support = estimate_up(normals, cfg, rng)
    planes = extract_planes(points, normals, u0, cfg, rng)
    if not planes:
        return u0, planes, support
    u = pooled_up(planes, u0)
    if u @ u0 < np.cos(np.radians(UP_SUPPORT_DEG)):
        # narrow strips (a descent's treads) leave the pooled scatter's smallest axis
        # ill-defined: a plane normal the point normals do not support is no refinement
        return u0, planes, support
    return u, (extract_planes(points, normals, u, cfg, rng) if replan else planes), support


def estimate_cloud_up(points, *, cfg: BaselineConfig | None = None,
                      rng: np.random.Generator | None = None) -> UpEstimate:
    """UpEstimate of a camera-frame cloud (N, 3) float, metres, optical frame (x right,
    y down, z forward): `up_and_planes` on the cloud thinned to UP_VOXEL_M voxels.
    cfg: the baseline's normals and plane settings (None: defaults)."""
    cfg = as_config(cfg)
    rng = np.random.default_rng(0) if rng is None else rng
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must have shape (N, 3); got {pts.shape}")
    pts = pts[np.isfinite(pts).all(axis=1)]
    if pts.shape[0] >= 3:
        work, _ = voxel_downsample(pts, UP_VOXEL_M)
    else:
        work = pts
    if work.shape[0] < 3:
        return UpEstimate(CAM_UP.copy(), "camera", 0, 0,
                          f"{pts.shape[0]} finite points: too few for an up estimate; the "
                          f"camera's -y is taken as up")
    u, planes, support = up_and_planes(work, estimate_normals(work, cfg), cfg, rng,
                                       replan=False)
    if support == 0:
        return UpEstimate(CAM_UP.copy(), "camera", 0, 0,
                          f"no level surface faces the camera within {UP_PRIOR_DEG:.0f} deg "
                          f"of its -y: the camera's -y is taken as up")
    return UpEstimate(np.asarray(u, dtype=np.float64), "estimated", len(planes), support)
