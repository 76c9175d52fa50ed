"""Analytic labelled stair clouds with exact answers, for tests and benchmarks.

Not a sensor model (that is `simstairs.sensor`): points are sampled uniformly on ideal
rectangles (treads labelled k, risers / floor / walls labelled 0), everything sampled is
"visible", and optional noise is isotropic Gaussian. Exactness is the point: every tread
is complete, so its inlier mean is the full tread centre and centre differences equal the
going and rise exactly.

World frame (docs/design.md §3): z up, the stair runs along +x from x = 0, width centred on y = 0.
Ascending: floor z = 0 for x < 0, tread k top at z = k * rise over x in [(k-1) g, k g],
riser k the plane x = (k-1) g between z = (k-1) r and k r (faces -x, towards the camera).
Descending: landing z = 0 for x < 0, tread k at z = -k * rise over the same x range; its
risers face away from the camera and are not sampled (a camera cannot see them).
The camera stands at (-distance, lateral, height) looking along +x rotated by yaw, pitched
down, rolled; points are returned in its optical frame (x right, y down, z forward).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["AnalyticStairCloud", "analytic_stair_cloud", "camera_rotation", "spiral_treads",
           "spiral_walkline"]


@dataclass(frozen=True, eq=False)
class AnalyticStairCloud:
    """points: (N, 3) m, camera optical frame. labels: (N,) int64 (paper labels).
    up: (3,) gravity-up in the camera frame. T_world_cam: (4, 4) camera pose in the world.
    tread_centers: (K, 3) full tread centres, camera frame. R_true: (3, 3) ideal correction
    (rows: stair right, stair down, forward from step 1 to 2, in the camera frame).
    rise_m, going_m: the exact answer. direction: "up" or "down"."""

    points: np.ndarray
    labels: np.ndarray
    up: np.ndarray
    T_world_cam: np.ndarray
    tread_centers: np.ndarray
    R_true: np.ndarray
    rise_m: float
    going_m: float
    direction: str


def camera_rotation(yaw_rad: float, pitch_rad: float, roll_rad: float) -> np.ndarray:
    """R_world_cam (3, 3): columns are the optical x (right), y (down), z (forward) axes in
    the world (z up). yaw about world z from +x, pitch > 0 looks down, roll about z_cam."""
    fwd = np.array([np.cos(pitch_rad) * np.cos(yaw_rad), np.cos(pitch_rad) * np.sin(yaw_rad),
                    -np.sin(pitch_rad)])
    right = np.cross(fwd, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    down = np.cross(fwd, right)
    c, s = np.cos(roll_rad), np.sin(roll_rad)
    x, y = c * right + s * down, -s * right + c * down
    return np.stack([x, y, fwd], axis=1)


def _rect(rng, n, x, y, z, grid=True):
    """About n points on an axis-aligned rectangle; one of x, y, z is a scalar.

    grid=True: cell centres of a regular grid with roughly square cells, so the points'
    mean is exactly the rectangle's centre (tests can then demand exact answers).
    grid=False: n uniform random points.
    """
    spans = [v for v in (x, y, z) if not np.isscalar(v)]
    if grid:
        a, b = (float(s[1] - s[0]) for s in spans)
        na = max(1, int(round(np.sqrt(n * a / b))))
        nb = max(1, int(round(n / na)))
        ga = spans[0][0] + (np.arange(na) + 0.5) * a / na
        gb = spans[1][0] + (np.arange(nb) + 0.5) * b / nb
        ua, ub = (g.ravel() for g in np.meshgrid(ga, gb, indexing="ij"))
    else:
        ua = rng.uniform(spans[0][0], spans[0][1], n)
        ub = rng.uniform(spans[1][0], spans[1][1], n)
    free = iter((ua, ub))
    m = ua.size
    return np.stack([np.full(m, float(v)) if np.isscalar(v) else next(free) for v in (x, y, z)],
                    axis=1)


def analytic_stair_cloud(*, rise_m: float = 0.17, going_m: float = 0.30, num_steps: int = 5,
                         width_m: float = 1.0, approach: str = "ascending",
                         risers: bool = True, floor: bool = True, walls: bool = False,
                         cam_height_m: float = 1.2, cam_distance_m: float = 1.0,
                         lateral_m: float = 0.0, yaw_deg: float = 0.0,
                         pitch_deg: float = 30.0, roll_deg: float = 0.0,
                         points_per_tread: int = 1400, points_per_riser: int = 300,
                         floor_points: int = 1500, wall_points: int = 800,
                         noise_m: float = 0.0, disparity_noise: float = 0.0,
                         grid: bool = True,
                         rng: np.random.Generator | None = None) -> AnalyticStairCloud:
    """Sample an ideal staircase seen from a camera (see the module docstring).

    approach: "ascending" or "descending". risers: sample the (visible) risers of an
    ascending stair (False: open risers). walls: side walls at y = +-(width/2 + 0.02) along
    the stair, from its surface up 0.9 m (uniform random points). noise_m: sigma of
    isotropic Gaussian noise. disparity_noise: sigma (1/m) of Gaussian noise on 1/z, each
    point moved along its ray (a stereo camera's error; points with z <= 0 are left as
    they are). grid: sample rectangles on regular grids (exact centres).
    Default counts give ~10k points for 5 steps.
    """
    if approach not in ("ascending", "descending"):
        raise ValueError(f"approach must be 'ascending' or 'descending'; got {approach!r}")
    rng = np.random.default_rng(0) if rng is None else rng
    sgn = 1.0 if approach == "ascending" else -1.0
    half = width_m / 2.0
    chunks, labs = [], []
    for k in range(1, num_steps + 1):
        chunks.append(_rect(rng, points_per_tread, ((k - 1) * going_m, k * going_m),
                            (-half, half), sgn * k * rise_m, grid))
        labs.append(np.full(len(chunks[-1]), k, dtype=np.int64))
        if risers and approach == "ascending":
            chunks.append(_rect(rng, points_per_riser, (k - 1) * going_m, (-half, half),
                                ((k - 1) * rise_m, k * rise_m), grid))
            labs.append(np.zeros(len(chunks[-1]), dtype=np.int64))
    if floor:
        chunks.append(_rect(rng, floor_points, (-0.8 * cam_distance_m, 0.0),
                            (-half - 0.2, half + 0.2), 0.0, grid))
        labs.append(np.zeros(len(chunks[-1]), dtype=np.int64))
    if walls:
        for side in (-1.0, 1.0):
            x = rng.uniform(0.0, num_steps * going_m, wall_points)
            base = sgn * np.minimum(np.ceil(x / going_m), num_steps) * rise_m
            z = base + rng.uniform(0.0, 0.9, wall_points)
            chunks.append(np.stack([x, np.full(wall_points, side * (half + 0.02)), z], axis=1))
            labs.append(np.zeros(wall_points, dtype=np.int64))
    pw = np.concatenate(chunks)
    labels = np.concatenate(labs).astype(np.int64)

    R_wc = camera_rotation(np.radians(yaw_deg), np.radians(pitch_deg), np.radians(roll_deg))
    t_wc = np.array([-cam_distance_m, lateral_m, cam_height_m])
    pc = (pw - t_wc) @ R_wc  # p_cam = R_wc^T (p_w - t)
    if noise_m > 0:
        pc = pc + rng.normal(0.0, noise_m, pc.shape)
    if disparity_noise > 0:
        front = pc[:, 2] > 0
        w = 1.0 / pc[front, 2]
        noisy = np.maximum(w + rng.normal(0.0, disparity_noise, w.shape), 1e-3)
        pc[front] *= (w / noisy)[:, None]  # z' = 1 / noisy, along the ray
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R_wc, t_wc
    ks = np.arange(1, num_steps + 1)
    centres_w = np.stack([(ks - 0.5) * going_m, np.zeros(num_steps), sgn * ks * rise_m], axis=1)
    R_true = np.stack([R_wc.T @ [0.0, -1.0, 0.0], R_wc.T @ [0.0, 0.0, -1.0],
                       R_wc.T @ [1.0, 0.0, 0.0]])
    return AnalyticStairCloud(points=pc, labels=labels, up=R_wc.T @ [0.0, 0.0, 1.0],
                              T_world_cam=T, tread_centers=(centres_w - t_wc) @ R_wc,
                              R_true=R_true, rise_m=rise_m, going_m=going_m,
                              direction="up" if sgn > 0 else "down")


def spiral_treads(*, num_treads: int = 6, inner_radius_m: float = 0.3,
                  outer_radius_m: float = 1.1, turn_deg: float = 22.5, rise_m: float = 0.18,
                  points_per_tread: int = 800, noise_m: float = 0.0, handedness: int = 1,
                  rng: np.random.Generator | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Treads of a spiral stair around a column on the world z axis (z up), area-uniform
    points: tread k (1..num_treads) is the annular sector of radii [inner, outer] from
    (k - 1) to k times turn_deg (counter-clockwise seen from above with handedness 1,
    clockwise with -1) at height k rise_m. Returns (points (N, 3) m, labels (N,) int64 k).
    No risers or column: the treads alone, as a perfect segmenter labels them."""
    rng = np.random.default_rng(0) if rng is None else rng
    a = np.radians(turn_deg)
    pts, labs = [], []
    for k in range(1, num_treads + 1):
        u = rng.random(points_per_tread)
        r = np.sqrt(inner_radius_m ** 2 + u * (outer_radius_m ** 2 - inner_radius_m ** 2))
        ph = handedness * ((k - 1) + rng.random(points_per_tread)) * a
        pts.append(np.c_[r * np.cos(ph), r * np.sin(ph), np.full(points_per_tread, k * rise_m)])
        labs.append(np.full(points_per_tread, k, dtype=np.int64))
    p = np.concatenate(pts)
    if noise_m > 0:
        p = p + rng.normal(0.0, noise_m, p.shape)
    return p, np.concatenate(labs)


def spiral_walkline(inner_radius_m: float, outer_radius_m: float, turn_deg: float
                    ) -> tuple[float, float]:
    """(radius, going) m of the walkline of `spiral_treads`, as the generator's spiral truth
    has it: the circle halfway between the treads' inner and outer ends, (r + R) / 2, and
    its arc per tread."""
    rw = 0.5 * (inner_radius_m + outer_radius_m)
    return float(rw), float(rw * np.radians(turn_deg))
