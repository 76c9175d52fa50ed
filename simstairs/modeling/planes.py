"""Robust plane fitting: vectorised numpy RANSAC (default) or Open3D `segment_plane`.

Both back ends pick an inlier set by RANSAC and then refit by least squares (the plane
through the inlier mean whose normal is the scatter matrix's smallest eigenvector), so
they differ only in how hypotheses are drawn and scored. Frames: whatever frame the points
are in; the normal's sign is arbitrary here (callers orient it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["PlaneFit", "fit_plane", "ransac_numpy", "ransac_open3d", "refit_plane"]


@dataclass(frozen=True, eq=False)
class PlaneFit:
    """A plane n . p + offset = 0 fitted to a point set.

    normal: (3,) unit normal (sign arbitrary). offset: float, metres.
    center: (3,) mean of the inliers, metres. inliers: (M,) int64 indices into the fitted
    points. rms_m: RMS point-to-plane distance of the inliers. scatter: (3, 3) sum over
    inliers of (p - center)(p - center)^T, m^2 (lets callers pool several planes).
    """

    normal: np.ndarray
    offset: float
    center: np.ndarray
    inliers: np.ndarray
    rms_m: float
    scatter: np.ndarray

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
              refine_iters: int = 2, confidence: float = 0.999999) -> PlaneFit | None:
    """RANSAC + least-squares plane of (N, 3) points; None when N < 3 or no plane is found.

    method: "numpy" (`ransac_numpy`) or "open3d" (`ransac_open3d`); both stop sampling early
    at `confidence` and use at most `iters` hypotheses.
    """
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must have shape (N, 3); got {pts.shape}")
    if pts.shape[0] < 3:
        return None
    if method == "numpy":
        inl = ransac_numpy(pts, dist_m, iters, rng, score_points, confidence)
    elif method == "open3d":
        inl = ransac_open3d(pts, dist_m, iters, rng, confidence)
    else:
        raise ValueError(f"method must be 'numpy' or 'open3d'; got {method!r}")
    return refit_plane(pts, inl, dist_m, refine_iters)
