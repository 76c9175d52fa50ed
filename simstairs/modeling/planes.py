"""Robust plane fitting: vectorised numpy RANSAC (default) or Open3D `segment_plane`.

Both back ends pick an inlier set by RANSAC and then refit by least squares, so they differ
only in how hypotheses are drawn and scored. The refit is done in one of two spaces:

- "euclidean": the plane through the inlier mean whose normal is the scatter matrix's
  smallest eigenvector (total least squares: right for isotropic noise, any frame).
- "disparity": for points in a stereo camera's optical frame (origin at the camera, z the
  depth > 0). A stereo camera's error is along each pixel's ray and about constant in
  disparity 1/z, and a plane n . p + d = 0 is linear there: 1/z = theta . (x/z, y/z, 1) with
  theta = -n / d and the pixel coordinates (x/z, y/z) exact. Ordinary least squares of 1/z
  on them is the maximum-likelihood plane; the euclidean fit is biased towards the rays,
  badly so for the narrow strips a descending view sees of each tread (measured: `fit_plane`
  docstring).
Frames: whatever frame the points are in (disparity: the camera frame); the normal's sign
is arbitrary here (callers orient it).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from simstairs.geometry.quantile import median

__all__ = ["PlaneFit", "fit_plane", "ransac_numpy", "ransac_open3d", "refit_plane",
           "refit_plane_disparity", "disparity_normal", "PLANE_SPACES"]

#: spaces of the least-squares refit (module docstring)
PLANE_SPACES = ("euclidean", "disparity")


@dataclass(frozen=True, eq=False)
class PlaneFit:
    """A plane n . p + offset = 0 fitted to a point set.

    normal: (3,) unit normal (sign arbitrary). offset: float, metres.
    center: (3,) mean of the inliers (disparity fits: projected onto the plane), metres.
    inliers: (M,) int64 indices into the fitted
    points. rms_m: RMS point-to-plane distance of the inliers. scatter: (3, 3) sum over
    inliers of (p - center)(p - center)^T, m^2 (lets callers pool several planes).
    core: (C,) int64 indices of the points within the RANSAC distance of the euclidean
    refit, the tight set a disparity refit starts from (stray points of other faces rarely
    reach it: the pooled up axis is fitted on these); None for euclidean fits (= inliers).
    """

    normal: np.ndarray
    offset: float
    center: np.ndarray
    inliers: np.ndarray
    rms_m: float
    scatter: np.ndarray
    core: np.ndarray | None = None

    @property
    def core_inliers(self) -> np.ndarray:
        return self.inliers if self.core is None else self.core

    @property
    def num_inliers(self) -> int:
        return int(self.inliers.size)


def _ls_plane(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Least-squares plane of (M, 3) points: (center, unit normal, scatter matrix)."""
    center = pts.mean(axis=0)
    x = pts - center
    scatter = x.T @ x
    _, vecs = np.linalg.eigh(scatter)  # ascending eigenvalues: column 0 is the normal
    return center, vecs[:, 0], scatter


def refit_plane(points: np.ndarray, inliers: np.ndarray, dist_m: float,
                refine_iters: int = 2) -> PlaneFit | None:
    """Least-squares refit on `inliers`, re-selecting inliers (|distance| < dist_m) and
    refitting `refine_iters` times. Returns None when fewer than 3 inliers remain."""
    inl = np.asarray(inliers, dtype=np.int64)
    if inl.size < 3:
        return None
    center, normal, scatter = _ls_plane(points[inl])
    for _ in range(refine_iters):
        new = np.flatnonzero(np.abs((points - center) @ normal) < dist_m)
        if new.size < 3:
            break
        if new.size == inl.size and np.array_equal(new, inl):
            break  # converged: the same inliers give the same plane
        inl = new
        center, normal, scatter = _ls_plane(points[inl])
    resid = (points[inl] - center) @ normal
    return PlaneFit(normal=normal, offset=float(-normal @ center), center=center,
                    inliers=inl, rms_m=float(np.sqrt(np.mean(resid**2))), scatter=scatter)


def _pixel_design(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(M, 3) rows (x/z, y/z, 1) and (M,) disparities 1/z of camera-frame points (z > 0)."""
    inv_z = 1.0 / points[:, 2]
    return np.c_[points[:, :2] * inv_z[:, None], np.ones(points.shape[0])], inv_z


def _disparity_theta(design: np.ndarray, disp: np.ndarray) -> np.ndarray | None:
    """theta of the least-squares disparity plane disp = design @ theta, or None when the
    design is rank-deficient (collinear pixels; a plane through the camera, seen edge-on)."""
    theta, _, rank, _ = np.linalg.lstsq(design, disp, rcond=None)
    return theta if rank == 3 and np.linalg.norm(theta) > 0 else None


def refit_plane_disparity(points: np.ndarray, inliers: np.ndarray, dist_m: float,
                          trim: float = 3.0, refine_iters: int = 3,
                          band_m: float = 0.02) -> PlaneFit | None:
    """Plane of camera-frame points (N, 3), z > 0, by least squares in disparity (module
    docstring), started from `inliers` (e.g. RANSAC's). Each round fits 1/z = theta . (x/z,
    y/z, 1) on the current inliers; the candidates are the points within `band_m` of that
    plane (keeps another tread of a merged group, >= one rise away, out of the statistics);
    the new inliers are the candidates whose disparity residual is within `trim` x 1.4826
    x the current inliers' median absolute residual (a robust sigma: disparity noise is
    about the same for every pixel, so one threshold fits near and far points) or whose
    distance to the plane is within dist_m (so that a clean plane keeps all its points);
    `refine_iters` rounds at most (0: one fit on `inliers`). normal = theta / |theta|,
    offset = -1 / |theta|; center: the final inliers' mean projected onto the plane; rms_m
    and scatter (about center) are the inliers' euclidean ones. None when fewer than 3
    inliers remain or the pixel design is rank-deficient (collinear pixels; a plane through
    the camera, which it sees edge-on)."""
    inl = np.asarray(inliers, dtype=np.int64)
    if inl.size < 3:
        return None
    design, disp = _pixel_design(points)
    for _ in range(refine_iters):
        theta = _disparity_theta(design[inl], disp[inl])
        if theta is None:
            return None
        resid = np.abs(design @ theta - disp)
        dist = np.abs(points @ theta - 1.0) / max(float(np.linalg.norm(theta)), 1e-300)
        cand = dist < band_m
        if not cand.any():
            break
        sigma = 1.4826 * median(resid[inl])
        new = np.flatnonzero(cand & ((resid <= trim * sigma) | (dist < dist_m)))
        if new.size < 3 or (new.size == inl.size and np.array_equal(new, inl)):
            break
        inl = new
    else:
        theta = _disparity_theta(design[inl], disp[inl])
        if theta is None:
            return None
    norm = float(np.linalg.norm(theta))
    normal = theta / norm
    pts = points[inl]
    dist = pts @ normal - 1.0 / norm
    # the inliers' mean projected onto the plane: its height is the plane's (stray points
    # of a riser or side face in the band would otherwise move it up or down)
    center = pts.mean(axis=0) - dist.mean() * normal
    x = pts - center
    return PlaneFit(normal=normal, offset=-1.0 / norm, center=center, inliers=inl,
                    rms_m=float(np.sqrt(np.mean(dist**2))), scatter=x.T @ x)


def disparity_normal(points: np.ndarray) -> np.ndarray | None:
    """(3,) unit normal (sign arbitrary) of the least-squares disparity plane of all (M, 3)
    camera-frame points (z > 0), no trimming; None for M < 3 or a degenerate fit."""
    if points.shape[0] < 3:
        return None
    theta = _disparity_theta(*_pixel_design(points))
    return None if theta is None else theta / np.linalg.norm(theta)


def ransac_numpy(points: np.ndarray, dist_m: float, iters: int, rng: np.random.Generator,
                 score_points: int = 1024, confidence: float = 0.999999,
                 batch: int = 32) -> np.ndarray:
    """Batched MSAC: 3-point hypotheses are built and scored `batch` at a time.

    Hypotheses are drawn from, and scored on, a random subset of at most `score_points`
    points (scoring is one (batch x subset) matmul); the winner's inliers are then taken
    over all points. MSAC's truncated quadratic loss (sum of min(d, t)^2) ranks hypotheses
    with equal inlier counts by how tightly they fit. Sampling stops early once the best
    inlier fraction w makes another all-inlier sample unnecessary at `confidence`
    (after n hypotheses with 1 - (1 - w^3)^n >= confidence), and after `iters` in any case.
    Returns (M,) inlier indices (empty when every hypothesis was degenerate).
    """
    n = points.shape[0]
    # Centre first: hypotheses and distances are then computed near the origin, which keeps
    # them accurate for clouds far from it (results are translation-invariant either way).
    pts = points - points.mean(axis=0)
    sub = pts if n <= score_points else pts[rng.choice(n, size=score_points, replace=False)]
    m = sub.shape[0]
    sub_t = np.ascontiguousarray(sub.T)
    t2 = dist_m * dist_m
    best_loss, best_n, best_off = np.inf, None, 0.0
    drawn, needed = 0, iters
    while drawn < min(iters, needed):
        k = min(batch, iters - drawn)
        drawn += k
        idx = rng.integers(0, m, size=(k, 3))
        a, b, c = sub[idx[:, 0]], sub[idx[:, 1]], sub[idx[:, 2]]
        nrm = np.cross(b - a, c - a)
        length = np.linalg.norm(nrm, axis=1)
        valid = length > 1e-12  # repeated or collinear samples span no plane
        if not valid.any():
            continue
        nrm = nrm[valid] / length[valid, None]
        off = -np.einsum("ij,ij->i", nrm, a[valid])
        # (k, m) layout so the reductions run along contiguous memory, and in place: one
        # temporary instead of four (allocation and strided sums dominated the cost).
        d = nrm @ sub_t
        d += off[:, None]
        np.square(d, out=d)
        inl = np.count_nonzero(d < t2, axis=1)
        np.minimum(d, t2, out=d)
        loss = d.sum(axis=1)
        j = int(np.argmin(loss))
        if loss[j] < best_loss:
            best_loss, best_n, best_off = float(loss[j]), nrm[j], float(off[j])
            w = inl[j] / m
            miss = 1.0 - w**3
            if miss <= 0.0:
                needed = 0
            elif miss < 1.0:
                needed = int(np.ceil(np.log(1.0 - confidence) / np.log(miss)))
    if best_n is None:
        return np.empty(0, dtype=np.int64)
    return np.flatnonzero(np.abs(pts @ best_n + best_off) < dist_m)


def ransac_open3d(points: np.ndarray, dist_m: float, iters: int, rng: np.random.Generator,
                  confidence: float = 0.999999) -> np.ndarray:
    """Open3D `segment_plane` inliers. Open3D's own RNG is seeded from `rng` so a run is
    reproducible; Open3D is imported here so the module works without it."""
    import open3d as o3d  # optional dependency: only this back end needs it

    pts = points - points.mean(axis=0)
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    o3d.utility.random.seed(int(rng.integers(0, 2**31 - 1)))
    _, inliers = pcd.segment_plane(distance_threshold=float(dist_m), ransac_n=3,
                                   num_iterations=int(iters),
                                   probability=float(confidence))
    return np.asarray(inliers, dtype=np.int64)


def fit_plane(points: np.ndarray, *, dist_m: float, iters: int, rng: np.random.Generator,
              method: str = "numpy", score_points: int = 1024,
              refine_iters: int = 2, confidence: float = 0.999999,
              space: str = "euclidean", disparity_trim: float = 3.0,
              disparity_band_m: float = 0.02) -> PlaneFit | None:
    """RANSAC + least-squares plane of (N, 3) points; None when N < 3 or no plane is found.

    method: "numpy" (`ransac_numpy`) or "open3d" (`ransac_open3d`); both stop sampling early
    at `confidence` and use at most `iters` hypotheses. space: the refit (module docstring):
    "euclidean" (`refit_plane`, inliers within dist_m) or "disparity" (the euclidean refit's
    inliers are the `core`; `refit_plane_disparity` from them, trimmed at `disparity_trim`
    robust sigmas within `disparity_band_m`, refine_iters + 1 rounds at most; camera-frame
    points with z > 0). Measured on
    the true tread points of 50 d455 test frames (143 treads of >= 30 points): mean normal
    error euclidean 2.97 deg (ascending views 2.00, descending 9.29), disparity 1.34 deg
    (0.99, 3.62).
    """
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must have shape (N, 3); got {pts.shape}")
    if space not in PLANE_SPACES:
        raise ValueError(f"space must be one of {PLANE_SPACES}; got {space!r}")
    if space == "disparity" and not (pts[:, 2] > 0).all():
        raise ValueError(f"space 'disparity' needs camera-frame points with z > 0; got "
                         f"min z {float(pts[:, 2].min())!r}")
    if pts.shape[0] < 3:
        return None
    if method == "numpy":
        inl = ransac_numpy(pts, dist_m, iters, rng, score_points, confidence)
    elif method == "open3d":
        inl = ransac_open3d(pts, dist_m, iters, rng, confidence)
    else:
        raise ValueError(f"method must be 'numpy' or 'open3d'; got {method!r}")
    if space == "disparity":
        core = refit_plane(pts, inl, dist_m, refine_iters)
        if core is None:
            return None
        fit = refit_plane_disparity(pts, core.inliers, dist_m, disparity_trim,
                                    max(refine_iters, 1) + 1, disparity_band_m)
        return None if fit is None else dataclasses.replace(fit, core=core.inliers)
    return refit_plane(pts, inl, dist_m, refine_iters)
