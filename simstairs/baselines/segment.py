"""Learning-free stair-tread segmentation: `segment_baseline(points) -> labels`.

A classical plane-segmentation baseline in the spirit of the paper's benchmark
(Westfechtel et al.: normals -> planes -> horizontal planes -> height order):

1. Normals: PCA of the k nearest neighbours (Open3D `estimate_normals`; scipy fallback).
2. Up axis: the caller's (an IMU's gravity-up, `up`), or estimated (`planes.estimate_up`)
   as the most populated camera-facing normal direction within `up_prior_deg` (75 deg) of
   the camera's -y (a robot camera pitches at most ~60 deg down), then refined to the
   least-squares normal shared by all the horizontal planes found, and the planes are
   extracted again with it.
3. Horizontal planes: points whose normal is within `max_normal_tilt_deg` of up are
   clustered by height (`plane_method="height"`: peaks of a smoothed 1-D histogram, i.e. a
   one-point RANSAC in height; or `"ransac"`: Open3D `segment_plane` run iteratively, tilted
   winners - the slope plane through the nosings - split back into heights). Each plane is
   fitted with its normal fixed to up (height only): robust on narrow, noisy far treads.
4. Every point joins the plane it lies on: within a noise-scaled band (2.5 sigma, at
   least 6 mm), normal not near-vertical, inside the plane's horizontal footprint.
5. Surfaces: each plane's points split into parts connected in the image; parts of one
   plane covering the same stretch of the ascent axis merged back (a tread cut by rails).
6. `simstairs.ordering.order_surfaces` decides which surfaces are steps and numbers them: the ascent
   axis from the treads' shape (wider than deep); floors/landings by depth along it (more
   than `max_tread_depth_m`); the stand surface (floor, top landing or the robot's own
   tread) as the nearest surface that reaches the first step from the robot's side; the
   direction (up/down) from the stand surface to the first step; the rise as the median
   level gap refitted over the flight; step numbers by whole rises from the stand surface
   (mid landings use up a number with label 0, like the ground truth); steps must recede
   from the camera (boxes and tables off that order or off the rise grid are dropped).

Limits: a floor/landing visible only as a strip no deeper than the step beyond it (cut by
the image border) is taken for step 1, and a real step 1 cut by the border yet deeper
than step 2 for the stand surface (unless the caller gives the camera's height,
`cam_height_m`); with neither the stand surface nor step 1 in view the
nearest visible tread is called step 1 (the truth may call it 2; also when the nearest
visible surface is a mid landing); a lone tread-sized level with no stand surface in view
is not called a staircase (no rise to check it against); a top landing cut to a
tread-sized strip by the image border or the depth range is taken for a step; far treads
whose estimated normals are poor (D455 noise beyond ~3 m) are often missed; the ascent
axis needs the visible treads wider than deep; turning flights are numbered by height.
Without `up` the points must be in the camera optical frame; with `up` any frame whose
origin is the sensor works (the image-based cues - bottom border, image connectivity -
are used only when the cloud looks like an optical frame: z forward).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from simstairs.validation import check_cam_height, check_points, unit_vector

from .config import BaselineConfig, as_config
from simstairs.ordering import order_surfaces, split_components

from .complete import complete_steps
from .planes import assign_points, estimate_normals, extract_planes, voxel_downsample
from .up import up_and_planes

__all__ = ["Surface", "BaselineResult", "segment_baseline", "segment_baseline_result"]

@dataclass(frozen=True, eq=False)
class Surface:
    """One connected horizontal surface found in the cloud and what the segmenter made of it.

    level: index of its height level (surfaces of one level share one plane).
    role: "step" (label = step >= 1), "stand" (the surface the robot stands on),
      "landing" (a floor or landing that is not the stand surface; it may use up a step
      number, step >= 1, with label 0), or "rejected" (why in `why`).
    step: assigned step number (0 when none). height_m: plane centre along up, m (negative
    below the camera). normal: (3,) unit, up. center: (3,) m. num_points: points assigned.
    s_lo_m, s_hi_m: robust near/far extent along the ascent axis from the camera's foot
    point, m (NaN when no axis). depth_m = s_hi_m - s_lo_m.
    """

    level: int
    role: str
    step: int
    height_m: float
    normal: np.ndarray
    center: np.ndarray
    num_points: int
    s_lo_m: float
    s_hi_m: float
    depth_m: float
    why: str = ""


@dataclass(frozen=True, eq=False)
class BaselineResult:
    """Output of `segment_baseline_result`.

    labels: (N,) int16, 0 = non-step, k >= 1 = step order (1 = nearest step).
    up: (3,) unit up axis used, input frame. up_source: "given" or "estimated".
    ascent_dir: (3,) unit horizontal direction from the camera towards the steps (step 1
      towards step 2), or None when no step-sized plane was found.
    direction: "up" (ascending), "down" (descending) or "unknown".
    rise_m: the rise used for numbering, or None. surfaces: every horizontal surface
    found, by increasing height. timing_s: wall time (s) per stage and "total".
    """

    labels: np.ndarray
    up: np.ndarray
    up_source: str
    ascent_dir: np.ndarray | None
    direction: str
    rise_m: float | None
    surfaces: tuple[Surface, ...]
    timing_s: dict[str, float] = field(default_factory=dict)


# ----------------------------------------------------------------------------- validation

def _validate(points, up, rng, cam_height_m=None
              ) -> tuple[np.ndarray, np.ndarray | None, np.random.Generator]:
    check_cam_height(cam_height_m)
    pts = check_points(points, finite=True)
    if pts.shape[0] == 0:
        raise ValueError("points must hold at least one point; got an empty cloud, shape "
                         f"{pts.shape}")
    u = unit_vector(up, "up")
    if rng is None:
        rng = np.random.default_rng(0)
    elif not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator or None; got "
                         f"{type(rng).__name__}")
    return pts, u, rng


# ----------------------------------------------------------------------------- entry points

def segment_baseline_result(points, *, up=None, cfg: BaselineConfig | None = None,
                            rng: np.random.Generator | None = None,
                            cam_height_m: float | None = None) -> BaselineResult:
    """`segment_baseline` with its intermediate results (planes, roles, up, timing).

    Same arguments as `segment_baseline`; returns a BaselineResult.
    """
    t0 = time.perf_counter()
    cfg = as_config(cfg)
    pts, up_given, rng = _validate(points, up, rng, cam_height_m)
    timing: dict[str, float] = {}

    t = time.perf_counter()
    if cfg.voxel_size_m > 0:
        work, inverse = voxel_downsample(pts, cfg.voxel_size_m)
    else:
        work, inverse = pts, None
    normals = estimate_normals(work, cfg)
    timing["normals"] = time.perf_counter() - t

    t = time.perf_counter()
    if up_given is not None:
        u, source = up_given, "given"
        planes = extract_planes(work, normals, u, cfg, rng)
    else:
        u, planes, _ = up_and_planes(work, normals, cfg, rng)
        source = "estimated"
    timing["planes"] = time.perf_counter() - t

    t = time.perf_counter()
    owner = assign_points(work, normals, u, planes, cfg)
    timing["assign"] = time.perf_counter() - t

    t = time.perf_counter()
    comps = split_components(work, owner, planes, u, cfg.min_plane_points)
    descs, f3, direction, rise = order_surfaces(work, comps, u, cfg.min_plane_points,
                                                cam_height_m)
    labels = np.zeros(work.shape[0], dtype=np.int16)
    for d in descs:
        if d.role == "step":
            labels[d.idx] = d.step
    if cfg.complete_steps and rise is not None and f3 is not None:
        labels = complete_steps(work, normals, owner, labels, descs, u, f3, rise, direction,
                                cfg)
    if inverse is not None:
        labels = labels[inverse]
    # a label with too few points in the full cloud is no step (cannot be modelled)
    if labels.any():
        cnt = np.bincount(labels, minlength=int(labels.max()) + 1)
        small = np.flatnonzero(cnt < cfg.min_plane_points)
        small = small[small > 0]
        if small.size:
            labels[np.isin(labels, small)] = 0
    timing["order"] = time.perf_counter() - t

    surfaces = tuple(Surface(
        level=d.level, role=d.role, step=d.step, height_m=d.height,
        normal=d.plane.normal.copy(), center=d.plane.center.copy(), num_points=d.count,
        s_lo_m=d.s_lo, s_hi_m=d.s_hi, depth_m=d.depth, why=d.why)
        for d in sorted(descs, key=lambda d: d.height))
    timing["total"] = time.perf_counter() - t0
    return BaselineResult(labels=labels.astype(np.int16), up=np.asarray(u, dtype=np.float64),
                          up_source=source, ascent_dir=f3, direction=direction,
                          rise_m=rise, surfaces=surfaces, timing_s=timing)


def segment_baseline(points, *, up=None, cfg: BaselineConfig | None = None,
                     rng: np.random.Generator | None = None,
                     cam_height_m: float | None = None) -> np.ndarray:
    """Label stair treads in a point cloud without learning.

    points: (N, 3) float, metres, camera optical frame by default (x right, y down,
      z forward; the sensor at the origin). With `up` given any frame whose origin is the
      sensor works (the origin defines "nearest" and the camera's foot point).
    up: optional (3,) gravity-up vector in the points' frame (e.g. an IMU's; samples store
      `up_cam`). None: estimated from the cloud (the dominant camera-facing normal within
      `UP_PRIOR_DEG` of -y, refined by the horizontal planes).
    cfg: BaselineConfig (None: defaults) or a mapping of its fields.
    rng: Generator for the random choices (up candidates, Open3D's RANSAC seed); None uses
      np.random.default_rng(0), so results are reproducible without touching global state.
    cam_height_m: the camera's height (m, > 0) above the surface the robot stands on (leg
      kinematics), or None; with it a step 1 cut by the image border is not taken for the
      surface the robot stands on (`simstairs.ordering.order_surfaces`).

    Returns (N,) int16 labels: 0 = non-step (floor, landings, risers, walls, clutter),
    k >= 1 = step order, 1 = the nearest step the robot would step onto, for ascending and
    descending stairs alike; the convention `simstairs.modeling.model_stairs` consumes.
    A cloud without stairs gives all zeros. Raises ValueError (naming the argument) for
    points that are not a non-empty finite (N, 3) array, a bad `up`, `cfg` or `rng`.
    The method and its limits: see the module docstring.
    """
    return segment_baseline_result(points, up=up, cfg=cfg, rng=rng,
                                   cam_height_m=cam_height_m).labels
