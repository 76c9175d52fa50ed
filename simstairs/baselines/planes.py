"""Geometry of the learning-free segmenter: normals, the up axis, horizontal planes, and the
assignment of points to planes.

All functions work on (N, 3) float64 points in metres, in the camera optical frame (x right,
y down, z forward; the sensor at the origin) or, where `up` is given, in any frame (the
up estimate alone needs the optical frame: it orients normals towards the origin and
searches around -y). Open3D is optional and imported inside the functions that use it
(normals, the "ransac" plane method); scipy stands in for the normals without it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from simstairs.geometry import CAM_UP
from simstairs.geometry.footprint import horizontal_basis
from simstairs.modeling.planes import refit_plane

from .config import (UP_PRIOR_DEG, UP_MAX_ROLL_DEG, UP_SUPPORT_DEG, UP_CANDIDATES, MAX_NORMAL_TILT_DEG,
                     MAX_PLANES, MAX_PLANE_TILT_DEG, ASSIGN_SIGMA, ASSIGN_MIN_M,
                     ASSIGN_MAX_FRAC, ASSIGN_MAX_TILT_DEG, FOOTPRINT_CELL_M, BaselineConfig)

__all__ = ["Plane", "voxel_downsample", "estimate_normals", "estimate_up",
           "extract_planes", "assign_points", "pooled_up"]



@dataclass(frozen=True, eq=False)
class Plane:
    """A horizontal plane (a height level): n . p + offset = 0 with n = up.

    normal: (3,) unit, the up axis it was fitted with. offset: m (= -height_m).
    center: (3,) mean of the inliers, m. height_m: its height along up (m; negative below
    the camera). inliers: (M,) int64 indices into the points the plane was extracted from.
    spread_m: robust (MAD) spread of its cluster's heights about it. scatter: (3, 3) inlier
    scatter matrix about center (m^2): pooled over planes it gives their common normal
    (`pooled_up`).
    """

    normal: np.ndarray
    offset: float
    center: np.ndarray
    height_m: float
    inliers: np.ndarray
    spread_m: float
    scatter: np.ndarray


def voxel_downsample(points: np.ndarray, voxel_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Centroids of the occupied voxels of edge `voxel_m` and, per input point, its voxel.

    points: (N, 3). Returns (centroids (V, 3), inverse (N,) int64 with points[i] in voxel
    inverse[i]). Voxels are ordered by their integer key, so the result is deterministic.
    """
    keys = np.floor(points / voxel_m).astype(np.int64)
    keys -= keys.min(axis=0)
    dims = keys.max(axis=0) + 1
    # one int64 per voxel, ordered like the (x, y, z) keys: a 1-D unique, not a row sort
    flat = (keys[:, 0] * dims[1] + keys[:, 1]) * dims[2] + keys[:, 2]
    _, inverse, counts = np.unique(flat, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    sums = np.stack([np.bincount(inverse, weights=points[:, j], minlength=counts.size)
                     for j in range(3)], axis=1)
    return sums / counts[:, None], inverse


def _normals_open3d(points: np.ndarray, knn: int, radius: float) -> np.ndarray:
    import open3d as o3d  # heavy optional import at the edge

    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    pcd.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=radius, max_nn=knn))
    return np.asarray(pcd.normals).copy()


def _normals_scipy(points: np.ndarray, knn: int, radius: float) -> np.ndarray:
    from scipy.spatial import cKDTree

    n = points.shape[0]
    k = min(knn, n)
    dist, idx = cKDTree(points).query(points, k=k, distance_upper_bound=radius)
    dist = dist.reshape(n, k)
    idx = idx.reshape(n, k)
    valid = np.isfinite(dist)
    w = valid.astype(np.float64)
    cnt = w.sum(axis=1)
    nb = points[np.minimum(idx, n - 1)]  # (N, k, 3); invalid slots are weighted out
    mean = (nb * w[..., None]).sum(axis=1) / np.maximum(cnt, 1)[:, None]
    x = (nb - mean[:, None, :]) * w[..., None]
    cov = np.einsum("nki,nkj->nij", x, x)
    _, vecs = np.linalg.eigh(cov)
    out = vecs[:, :, 0]
    out[cnt < 3] = np.nan
    return out


def estimate_normals(points: np.ndarray, cfg: BaselineConfig) -> np.ndarray:
    """(N, 3) unit PCA normals from the `normal_knn` nearest neighbours within
    `normal_radius_m`, oriented towards the origin (the camera): n . p <= 0. Rows are NaN
    where a normal is undefined (scipy back end: fewer than 3 neighbours)."""
    backend = cfg.normal_backend
    if backend == "auto":
        try:
            import open3d  # noqa: F401
            backend = "open3d"
        except (ImportError, OSError):  # absent, or a broken install (its system library missing)
            backend = "scipy"
    if points.shape[0] < 3:
        return np.full(points.shape, np.nan)
    if backend == "open3d":
        nrm = _normals_open3d(points, cfg.normal_knn, cfg.normal_radius_m)
    else:
        nrm = _normals_scipy(points, cfg.normal_knn, cfg.normal_radius_m)
    flip = np.einsum("ij,ij->i", nrm, points) > 0
    nrm[flip] *= -1.0
    return nrm


def estimate_up(normals: np.ndarray, cfg: BaselineConfig,
                rng: np.random.Generator) -> tuple[np.ndarray, int]:
    """Up axis from camera-oriented point normals: the most populated normal direction
    inside a cone of `up_prior_deg` about the camera up (-y).

    Every visible upward surface (floor, treads, landings) lies below the camera, faces it
    and shares one normal, up. Risers face the camera horizontally: for a camera pitched
    down their camera-oriented normals point below the optical horizon, more than 90 deg
    from -y; side walls' normals are horizontal, about 90 deg from -y, but one receding
    from a camera pitched steeply down faces it from inside the cone, at a large roll: the
    cone is cut to rolls within UP_MAX_ROLL_DEG. So inside it the upward surfaces dominate
    whenever a camera pitched down by less than up_prior_deg sees them at all.
    `up_candidates` normals drawn from the cone are scored by how many normals lie within
    `up_support_deg` of them (ties: the closer to -y); the winner is refined by averaging
    its supporters twice. Returns (up (3,) unit, support count); (-y, 0) when the cone holds
    fewer than 3 normals.
    """
    ok = np.isfinite(normals).all(axis=1)
    nrm = normals[ok]
    cone = nrm @ CAM_UP >= math.cos(math.radians(UP_PRIOR_DEG))
    cone &= np.abs(nrm[:, 0]) <= math.tan(math.radians(UP_MAX_ROLL_DEG)) * -nrm[:, 1]
    nrm = nrm[cone]
    if nrm.shape[0] < 3:
        return CAM_UP.copy(), 0
    cos_s = math.cos(math.radians(UP_SUPPORT_DEG))
    score_set = nrm if nrm.shape[0] <= 4000 else nrm[rng.choice(nrm.shape[0], 4000,
                                                                replace=False)]
    m = min(UP_CANDIDATES, nrm.shape[0])
    cand = nrm[rng.choice(nrm.shape[0], m, replace=False)]
    support = np.count_nonzero(cand @ score_set.T >= cos_s, axis=1).astype(np.float64)
    best = cand[int(np.argmax(support + 1e-3 * (cand @ CAM_UP)))]
    for _ in range(2):
        members = nrm[nrm @ best >= cos_s]
        if members.shape[0] == 0:
            break
        v = members.sum(axis=0)
        best = v / np.linalg.norm(v)
    return best, int(np.count_nonzero(nrm @ best >= cos_s))


def pooled_up(planes: list[Plane], prior: np.ndarray) -> np.ndarray:
    """Least-squares normal shared by `planes` (smallest eigenvector of the sum of their
    scatter matrices), oriented like `prior`."""
    _, vecs = np.linalg.eigh(sum(p.scatter for p in planes))
    u = vecs[:, 0]
    return u if u @ prior >= 0 else -u


def _candidates(normals: np.ndarray, up: np.ndarray, tilt_deg: float) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        c = np.abs(normals @ up)
    return np.flatnonzero(c >= math.cos(math.radians(tilt_deg)))  # NaN rows compare False


def _height_peaks(h: np.ndarray, cfg: BaselineConfig) -> np.ndarray:
    """Heights (m) of the peaks of the smoothed candidate-height histogram, strongest first,
    no two within min_peak_sep_m, each holding at least min_plane_points / 4 per bin-width
    of height_tol_m (so a plane of min_plane_points points spread over the tolerance band
    can still peak)."""
    b = cfg.height_bin_m
    lo = float(h.min()) - 3 * b
    nb = int(math.ceil((float(h.max()) + 3 * b - lo) / b)) + 1
    counts = np.bincount(((h - lo) / b).astype(np.int64), minlength=nb).astype(np.float64)
    # Gaussian smoothing (sigma about a third of the tolerance) merges noisy far treads
    sig = max(1.0, cfg.height_tol_m / (3 * b))
    r = int(math.ceil(3 * sig))
    x = np.arange(-r, r + 1)
    kern = np.exp(-0.5 * (x / sig) ** 2)
    sm = np.convolve(counts, kern / kern.sum(), mode="same")
    left = np.r_[-np.inf, sm[:-1]]
    right = np.r_[sm[1:], -np.inf]
    is_peak = (sm >= left) & (sm > right)
    floor = cfg.min_plane_points * b / (4.0 * cfg.height_tol_m)
    idx = np.flatnonzero(is_peak & (sm >= floor))
    idx = idx[np.argsort(-sm[idx], kind="stable")]
    centers = lo + (idx + 0.5) * b
    kept: list[float] = []
    for c in centers.tolist():
        if all(abs(c - k) >= cfg.min_peak_sep_m for k in kept):
            kept.append(c)
    return np.array(kept)


def _level_plane(points: np.ndarray, idx: np.ndarray, seed: np.ndarray, up: np.ndarray,
                 cfg: BaselineConfig) -> Plane | None:
    """Horizontal plane (normal = up) through the cluster points[idx].

    Its height starts at the median height of the seed points (indices into idx) and is
    refined three times as the mean height of the cluster points within dist_m of it.
    Fitting the height only, with the normal fixed to up, is what keeps narrow, noisy far
    treads horizontal: a free least-squares plane on a 0.2 m deep strip whose noise runs
    along the viewing rays tilts by 10-20 deg on a D455 cloud. None when fewer than
    min_plane_points inliers remain.
    """
    h = points[idx] @ up
    h0 = float(np.median(h[seed]))
    inl = np.zeros(idx.size, dtype=bool)
    for _ in range(3):
        inl = np.abs(h - h0) < cfg.dist_m
        if np.count_nonzero(inl) < cfg.min_plane_points:
            return None
        h0 = float(h[inl].mean())
    resid = h - h0
    spread = 1.4826 * float(np.median(np.abs(resid - np.median(resid))))
    q = points[idx[inl]]
    center = q.mean(axis=0)
    x = q - center
    return Plane(normal=up.copy(), offset=-h0, center=center, height_m=h0,
                 inliers=idx[inl], spread_m=spread, scatter=x.T @ x)


def _planes_height(points, normals, up, cfg, rng) -> list[Plane]:
    cand = _candidates(normals, up, MAX_NORMAL_TILT_DEG)
    if cand.size < cfg.min_plane_points:
        return []
    h = points[cand] @ up
    peaks = _height_peaks(h, cfg)
    if peaks.size == 0:
        return []
    # each candidate joins its nearest peak when within height_tol_m
    dist = np.abs(h[:, None] - peaks[None, :])
    near = np.argmin(dist, axis=1)
    near_d = dist[np.arange(h.size), near]
    planes = []
    for j in range(peaks.size):
        idx = cand[(near == j) & (near_d <= cfg.height_tol_m)]
        if idx.size < cfg.min_plane_points:
            continue
        p = _level_plane(points, idx, np.arange(idx.size), up, cfg)
        if p is not None:
            planes.append(p)
    return planes


def _planes_ransac(points, normals, up, cfg, rng) -> list[Plane]:
    """Iterative Open3D `segment_plane` on the tread candidates, largest plane first.

    Plain RANSAC on a staircase prefers the slope plane through all nosings (with a
    1.5 cm threshold it collects a strip of every tread: more points than any single
    tread). So a plane tilted beyond max_plane_tilt_deg is not kept as is: its inliers are
    split by height (`_height_peaks`), and each height seeds a horizontal plane over the
    remaining candidates. The points of every plane found, and the RANSAC inliers, are
    removed before the next round.
    """
    import open3d as o3d  # heavy optional import at the edge

    remaining = _candidates(normals, up, MAX_NORMAL_TILT_DEG)
    planes: list[Plane] = []
    o3d.utility.random.seed(int(rng.integers(0, 2**31 - 1)))
    cos_t = math.cos(math.radians(MAX_PLANE_TILT_DEG))
    for _ in range(MAX_PLANES):
        if remaining.size < cfg.min_plane_points:
            break
        sub = points[remaining]
        pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(sub - sub.mean(axis=0)))
        _, inl = pcd.segment_plane(distance_threshold=float(cfg.dist_m), ransac_n=3,
                                   num_iterations=int(cfg.ransac_iters))
        inl = np.asarray(inl, dtype=np.int64)
        if inl.size < cfg.min_plane_points:
            break
        fit = refit_plane(sub, inl, cfg.dist_m, refine_iters=1)
        h = sub @ up
        if fit is not None and abs(float(fit.normal @ up)) >= cos_t:
            seeds = [float(np.median(h[fit.inliers]))]
        else:  # a tilted plane: one seed per height cluster of its inliers
            seeds = _height_peaks(h[inl], cfg).tolist()
        drop = np.zeros(remaining.size, dtype=bool)
        drop[inl] = True
        for h0 in seeds:
            near = np.flatnonzero(np.abs(h - h0) <= cfg.height_tol_m)
            if near.size < cfg.min_plane_points:
                continue
            p = _level_plane(points, remaining[near], np.arange(near.size), up, cfg)
            if p is not None:
                planes.append(p)
                drop |= np.abs(h - p.height_m) < cfg.dist_m
        remaining = remaining[~drop]
    return planes


def _merge_same_height(planes: list[Plane], points, up, cfg) -> list[Plane]:
    """Planes whose heights differ by less than min_peak_sep_m are one surface: refit."""
    planes = sorted(planes, key=lambda p: p.height_m)
    out: list[Plane] = []
    for p in planes:
        if out and p.height_m - out[-1].height_m < cfg.min_peak_sep_m:
            q = out.pop()
            idx = np.union1d(q.inliers, p.inliers)
            merged = _level_plane(points, idx, np.arange(idx.size), up, cfg)
            out.append(merged if merged is not None else max((p, q),
                                                             key=lambda a: a.inliers.size))
        else:
            out.append(p)
    return out


def extract_planes(points: np.ndarray, normals: np.ndarray, up: np.ndarray,
                   cfg: BaselineConfig, rng: np.random.Generator) -> list[Plane]:
    """Horizontal planes (normal = `up`) through the tread candidates, by
    `cfg.plane_method`; levels closer than min_peak_sep_m merged; ordered by increasing
    height. points, normals: (N, 3). rng seeds Open3D's RANSAC ("ransac" method)."""
    if cfg.plane_method == "height":
        planes = _planes_height(points, normals, up, cfg, rng)
    else:
        planes = _planes_ransac(points, normals, up, cfg, rng)
    return _merge_same_height(planes, points, up, cfg)


def _in_footprint(ab_ref: np.ndarray, ab: np.ndarray, cell: float) -> np.ndarray:
    """(M,) bool: which of the (M, 2) horizontal points `ab` fall in the cells (edge `cell`)
    occupied by `ab_ref`, dilated by one cell (8-neighbourhood)."""
    from scipy import ndimage

    span = np.ptp(ab_ref, axis=0)
    cell = max(cell, float(np.sqrt(span[0] * span[1] / 4e6)))  # at most ~4M grid cells
    ij_ref = np.floor(ab_ref / cell).astype(np.int64)
    lo = ij_ref.min(axis=0) - 1
    ij_ref -= lo
    grid = np.zeros(tuple(ij_ref.max(axis=0) + 2), dtype=bool)
    grid[ij_ref[:, 0], ij_ref[:, 1]] = True
    grid = ndimage.binary_dilation(grid, structure=np.ones((3, 3), dtype=bool))
    ij = np.floor(ab / cell).astype(np.int64) - lo
    inside = (ij >= 0).all(axis=1) & (ij[:, 0] < grid.shape[0]) & (ij[:, 1] < grid.shape[1])
    out = np.zeros(ab.shape[0], dtype=bool)
    out[inside] = grid[ij[inside, 0], ij[inside, 1]]
    return out


def assign_points(points: np.ndarray, normals: np.ndarray, up: np.ndarray,
                  planes: list[Plane], cfg: BaselineConfig) -> np.ndarray:
    """Per point, the index of the plane it belongs to, or -1 (see BaselineConfig:
    assign_sigma, assign_max_frac, assign_max_tilt_deg, footprint_cell_m). planes must be
    ordered by height. Returns (N,) int64."""
    n = points.shape[0]
    owner = np.full(n, -1, dtype=np.int64)
    if not planes:
        return owner
    best = np.full(n, np.inf)
    basis = horizontal_basis(up)
    ab = points @ basis.T
    with np.errstate(invalid="ignore"):
        tilt_ok = ~(np.abs(normals @ up) < math.cos(math.radians(ASSIGN_MAX_TILT_DEG)))
    heights = np.array([p.height_m for p in planes])
    cell = FOOTPRINT_CELL_M
    for j, p in enumerate(planes):
        band = max(ASSIGN_MIN_M, ASSIGN_SIGMA * p.spread_m)
        gaps = np.abs(np.delete(heights, j) - p.height_m)
        if gaps.size:
            band = min(band, ASSIGN_MAX_FRAC * float(gaps.min()))
        d = np.abs(points @ p.normal + p.offset)
        sel = np.flatnonzero((d < band) & tilt_ok)
        if sel.size == 0:
            continue
        sel = sel[_in_footprint(ab[p.inliers], ab[sel], cell)]
        score = d[sel] / band
        win = score < best[sel]
        owner[sel[win]] = j
        best[sel[win]] = score[win]
    return owner
