"""Sim-to-real statistics of depth captures: what a real sensor's frames look like, in numbers.

    stats = cloud_stats(points, up=..., organized=depth_m, intr=intr, rng=rng)

(`simstairs.sim2real.report.compare` gives the distances of two such dicts.)

The statistics (all binned by range, the camera z-depth for camera-frame clouds, else the
ray length from the sensor at the origin; bins `StatsConfig.range_bins_m`):

- plane noise: horizontal planes (floor, treads, landings) are found among the points whose
  estimated normal is near `up` (height clustering along up, then a least-squares plane
  with per-range-bin sigma clipping). `plane_residual_m[b]` is the Gaussian-consistent
  clipped RMS of the point-to-plane residuals in bin b; `plane_noise_m[b]` the same residuals
  converted to depth noise along the measuring axis (residual * z / |plane offset|: a point
  at depth z moved by dz along its ray moves by dz * |d| / z off a plane n.x = d), so that
  it can be compared between scenes seen at other incidence angles.
- local noise (organized depth images only): on a plane the inverse depth 1/z is affine in
  the pixel coordinates, so the second difference of 1/z along image rows and columns is
  pure noise: `local_noise_m[b]` = z^2 * robust std(second difference) / sqrt(6), the
  high-frequency (pixel-to-pixel) depth noise; for the disparity-domain noise model it is
  z^2 sigma_d / (f B) (docs/design.md §5). `plane_noise_m` >> `local_noise_m` means low-frequency
  (undulation, multipath) error.
- `normal_err_deg[b]`: median angle between the estimated normals of plane points and their
  plane's normal; `normal_angle_counts`: histogram of the angle between every estimated
  normal and up (0 = facing up, 90 = vertical surfaces).
- `density_pts_m2[b]`: points per m^2 on the fitted planes (interior grid cells of
  `density_cell_m`, scaled back to the full cloud when it was subsampled), median per bin;
  `range_counts[b]`: points per range bin.
- organized only: `invalid_fraction` (pixels without depth), `hole_fraction` (invalid pixels
  inside the valid region: holes closed by a `hole_close_px` disk, over the closed region's
  area; large no-return areas like the sky or beyond the range are not holes),
  `hole_fraction_by_range[b]` (holes and closed area binned by the depth of the nearest valid
  pixel), `invalid_fraction_by_range[b]` (every invalid pixel, binned the same way: with
  most pixels near, large dropout blobs that are no "holes" show here), `mean_hole_px`,
  `edge_fraction` (pixels at depth discontinuities, per valid pixel) and
  `flying_fraction` (pixels at a discontinuity whose depth lies between the two sides and
  continues neither: mixed pixels, per valid pixel), `flying_per_edge`.

Per-frame statistics of several frames combine with `merge_stats` (counts add, RMS values
combine by their counts). Binned values with fewer than `min_bin_count` samples are None.
Everything random (subsampling; normal estimation is deterministic) uses the `rng` argument.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from simstairs.validation import check_ints, check_numbers, check_points

__all__ = ["PlaneSet", "StatsConfig", "cloud_stats", "depth_stats", "find_planes", "merge_stats"]

_SQRT6 = math.sqrt(6.0)


# ---------------------------------------------------------------------------------------------
# Configuration


@dataclass
class StatsConfig:
    """Parameters of `cloud_stats` (metres, degrees where `_deg`, pixels where `_px`).

    range_bins_m: bin edges of every per-range statistic (increasing).
    max_points: the cloud statistics (normals, planes) use at most this many points, a
        uniform random subsample (0: all).
    normal_knn, normal_radius_m: PCA normals of the k nearest neighbours within the radius.
    plane_tilt_deg: a point is a horizontal-plane candidate when its normal is within this
        angle of up; assign_tilt_deg: looser limit for the final plane members.
    refine_up: re-estimate up as the mean normal of the near-up candidates (an IMU up a few
        degrees off smears the height clusters of a staircase into each other).
    height_bin_m, height_tol_m, min_peak_sep_m: height clustering along up (histogram bin,
        half-width of a cluster, minimum distance of two clusters).
    min_plane_points: smaller clusters are no plane.
    clip_sigma: sigma clipping of the plane and local-noise residuals (Gaussian-consistent:
        the clipped RMS is divided by its value for a unit normal distribution).
    min_incidence: plane points whose |plane offset| / range is below this (grazing views,
        where the depth-noise conversion explodes) are left out.
    min_bin_count: binned values from fewer samples are None.
    angle_bin_deg: bin of the normal-angle histogram (0-180 deg).
    density_cell_m: grid cell of the density statistic.
    hole_close_px: radius of the disk that closes the holes of the valid mask.
    edge_jump_m, edge_jump_rel, edge_noise_k: a depth discontinuity is a jump between the two
        neighbours of a pixel larger than max(edge_jump_m, edge_jump_rel * z,
        edge_noise_k * the frame's local noise at z), so that noise alone makes no edges.
    """

    range_bins_m: list[float] = field(default_factory=lambda: [
        0.4, 0.6, 0.8, 1.0, 1.25, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0, 6.0])
    max_points: int = 40000
    normal_knn: int = 20
    normal_radius_m: float = 0.1
    plane_tilt_deg: float = 20.0
    assign_tilt_deg: float = 60.0
    refine_up: bool = True
    height_bin_m: float = 0.005
    height_tol_m: float = 0.03
    min_peak_sep_m: float = 0.04
    min_plane_points: int = 200
    clip_sigma: float = 3.5
    min_incidence: float = 0.08
    min_bin_count: int = 50
    angle_bin_deg: float = 3.0
    density_cell_m: float = 0.1
    hole_close_px: int = 10
    edge_jump_m: float = 0.05
    edge_jump_rel: float = 0.03
    edge_noise_k: float = 6.0

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        o = "StatsConfig"
        b = list(self.range_bins_m)
        if len(b) < 2 or not all(isinstance(x, (int, float)) and math.isfinite(x) for x in b) \
                or any(b[i] >= b[i + 1] for i in range(len(b) - 1)) or b[0] < 0:
            raise ValueError(f"{o}.range_bins_m must be >= 2 increasing finite edges >= 0, "
                             f"got {self.range_bins_m!r}")
        check_ints(self, ("max_points",), ge=0)
        check_ints(self, ("normal_knn", "min_plane_points", "min_bin_count", "hole_close_px"))
        check_numbers(self, ("normal_radius_m", "height_bin_m", "height_tol_m", "min_peak_sep_m",
                             "clip_sigma", "angle_bin_deg", "density_cell_m", "edge_jump_m"), gt=0)
        check_numbers(self, ("plane_tilt_deg", "assign_tilt_deg"), gt=0, lt=90, unit=" degrees")
        check_numbers(self, ("edge_noise_k",), ge=0)
        check_numbers(self, ("min_incidence", "edge_jump_rel"), ge=0, lt=1)


# ---------------------------------------------------------------------------------------------
# Robust helpers

def _clip_corr(c: float) -> float:
    """RMS of a unit normal variable clipped to |x| < c."""
    from scipy.stats import norm

    p = 2 * norm.cdf(c) - 1
    return math.sqrt(max(1e-12, 1 - 2 * c * norm.pdf(c) / p))


def _clipped_sigma(x: np.ndarray, clip: float, iters: int = 4,
                   center: bool = True) -> tuple[float, np.ndarray]:
    """Gaussian-consistent sigma of x by iterative sigma clipping (start: 1.4826 MAD) and the
    mask of the values kept."""
    x = np.asarray(x, dtype=np.float64)
    if x.size == 0:
        return float("nan"), np.zeros(0, bool)
    m = float(np.median(x)) if center else 0.0
    dev = np.abs(x - m)
    s = 1.4826 * float(np.median(dev))
    if not s > 0:  # quantised data: most deviations are exactly 0
        s = float(np.sqrt(np.mean(dev ** 2)))
    keep = np.ones(x.size, bool)
    if not s > 0:
        return 0.0, keep
    corr = _clip_corr(clip)
    for _ in range(iters):
        k = dev <= clip * s
        if k.sum() < 3:
            break
        keep = k
        if center:
            m = float(np.mean(x[keep]))
            dev = np.abs(x - m)
            k = dev <= clip * s
            if k.sum() < 3:
                break
            keep = k
        s_new = float(np.sqrt(np.mean(dev[keep] ** 2))) / corr
        if abs(s_new - s) <= 1e-4 * s:
            s = s_new
            break
        s = s_new
    return s, keep


def _bin_index(values: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Bin of each value (0 .. len(edges)-2), -1 outside the edges."""
    b = np.searchsorted(edges, values, side="right") - 1
    b[(values < edges[0]) | (values >= edges[-1])] = -1
    return b


# ---------------------------------------------------------------------------------------------
# Horizontal planes


@dataclass
class PlaneSet:
    """Horizontal planes found in a cloud: members[k] indexes the cloud's points of plane k;
    up: the (possibly refined) up used; up_refine_deg: angle between given and refined up."""

    members: list[np.ndarray]
    up: np.ndarray
    up_refine_deg: float


def _normals(points: np.ndarray, cfg: StatsConfig) -> np.ndarray:
    from simstairs.baselines.config import BaselineConfig
    from simstairs.baselines.planes import estimate_normals

    bc = BaselineConfig(normal_knn=cfg.normal_knn, normal_radius_m=cfg.normal_radius_m)
    return estimate_normals(points, bc)


def _estimate_up(points: np.ndarray, normals: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    from simstairs.baselines.config import BaselineConfig
    from simstairs.baselines.planes import estimate_up

    u, _ = estimate_up(normals, BaselineConfig(), rng)
    return np.asarray(u, dtype=np.float64)


def _refine_up(normals: np.ndarray, up: np.ndarray, tilt_deg: float = 15.0) -> np.ndarray:
    ok = np.isfinite(normals).all(axis=1)
    n = normals[ok]
    u = up.copy()
    for _ in range(4):
        cand = n @ u > math.cos(math.radians(tilt_deg))
        if cand.sum() < 100:
            return up.copy()
        m = n[cand].mean(axis=0)
        u = m / np.linalg.norm(m)
    return u


def _fit_plane(p: np.ndarray, up: np.ndarray) -> tuple[np.ndarray, float]:
    c = p.mean(axis=0)
    _, _, vt = np.linalg.svd(p - c, full_matrices=False)
    n = vt[-1]
    if n @ up < 0:
        n = -n
    return n, float(n @ c)


def _ranges(points: np.ndarray, optical: bool) -> np.ndarray:
    return points[:, 2].copy() if optical else np.linalg.norm(points, axis=1)


def find_planes(points: np.ndarray, normals: np.ndarray, up: np.ndarray, cfg: StatsConfig,
                optical: bool = True) -> PlaneSet:
    """Horizontal planes of a cloud: height clusters of the near-up candidates, refitted with
    per-range-bin sigma clipping; each point joins at most one plane (the biggest first)."""
    up = np.asarray(up, dtype=np.float64)
    up = up / np.linalg.norm(up)
    u0 = up
    if cfg.refine_up:
        up = _refine_up(normals, up)
    ok = np.isfinite(normals).all(axis=1)
    cos_n = np.where(ok, normals @ up, np.nan) if len(normals) else np.zeros(0)
    cand = ok & (cos_n > math.cos(math.radians(cfg.plane_tilt_deg)))
    loose = ~ok | (cos_n > math.cos(math.radians(cfg.assign_tilt_deg)))
    h = points @ up
    rng_ = _ranges(points, optical)
    edges = np.asarray(cfg.range_bins_m, dtype=np.float64)
    members: list[np.ndarray] = []
    if cand.sum() < cfg.min_plane_points:
        return PlaneSet(members, up, math.degrees(math.acos(min(1.0, float(up @ u0)))))
    from scipy.ndimage import gaussian_filter1d

    hc = h[cand]
    lo, hi = float(hc.min()), float(hc.max())
    nb = max(1, int(math.ceil((hi - lo) / cfg.height_bin_m)) + 1)
    hist, bin_edges = np.histogram(hc, bins=nb, range=(lo, lo + nb * cfg.height_bin_m))
    smooth = gaussian_filter1d(hist.astype(np.float64), 1.5)
    centers = 0.5 * (bin_edges[:-1] + bin_edges[1:])
    peaks = []
    for _ in range(30):
        k = int(np.argmax(smooth))
        if smooth[k] <= 0:
            break
        hp = centers[k]
        cnt = int((np.abs(hc - hp) < cfg.height_tol_m).sum())
        smooth[np.abs(centers - hp) < max(cfg.height_tol_m, cfg.min_peak_sep_m)] = 0
        if cnt < cfg.min_plane_points:
            continue
        peaks.append((cnt, hp))
    peaks.sort(key=lambda t: -t[0])
    taken = np.zeros(len(points), bool)
    bins = _bin_index(rng_, edges)
    for _, hp in peaks:
        idx = np.flatnonzero(cand & ~taken & (np.abs(h - hp) < cfg.height_tol_m))
        if idx.size < cfg.min_plane_points:
            continue
        pool = np.flatnonzero(loose & ~taken & (np.abs(h - hp) < 2 * cfg.height_tol_m))
        for _ in range(3):
            n, d = _fit_plane(points[idx], up)
            if abs(d) < 1e-6:
                break
            r = points[pool] @ n - d
            e = r * rng_[pool] / abs(d)
            band = np.full(pool.size, np.inf)
            # per-range-bin robust scale of the depth-equivalent residuals of current members
            r_m = points[idx] @ n - d
            e_m = r_m * rng_[idx] / abs(d)
            b_m = bins[idx]
            s_all, _ = _clipped_sigma(e_m, cfg.clip_sigma)
            floor = 5e-4  # m: clean (quantised) data still gets a band
            for b in np.unique(bins[pool]):
                sel_m = b_m == b
                s = _clipped_sigma(e_m[sel_m], cfg.clip_sigma)[0] if sel_m.sum() >= 20 else s_all
                band[bins[pool] == b] = cfg.clip_sigma * max(s, floor)
            new = pool[(np.abs(e) < band) & (np.abs(r) < 2 * cfg.height_tol_m)]
            if new.size < cfg.min_plane_points:
                idx = new
                break
            idx = new
        if idx.size < cfg.min_plane_points:
            continue
        taken[idx] = True
        members.append(idx)
    return PlaneSet(members, up, math.degrees(math.acos(min(1.0, float(up @ u0)))))


def _plane_accumulate(points: np.ndarray, members: Sequence[np.ndarray], up: np.ndarray,
                      normals: np.ndarray | None, cfg: StatsConfig, optical: bool,
                      scale: float) -> dict[str, Any]:
    """Per-range-bin plane statistics of given plane members (refit on `points`)."""
    edges = np.asarray(cfg.range_bins_m, dtype=np.float64)
    nb = len(edges) - 1
    e_bins: list[list[np.ndarray]] = [[] for _ in range(nb)]
    r_bins: list[list[np.ndarray]] = [[] for _ in range(nb)]
    a_bins: list[list[np.ndarray]] = [[] for _ in range(nb)]
    dens: list[list[float]] = [[] for _ in range(nb)]
    planes_out = []
    corr = _clip_corr(cfg.clip_sigma)
    for idx in members:
        idx = np.asarray(idx)
        if idx.size < 10:
            continue
        p = points[idx]
        rg = _ranges(p, optical)
        n, d = _fit_plane(p, up)
        if abs(d) < 1e-6:
            continue
        inc = abs(d) / np.maximum(rg, 1e-9)
        keep_inc = inc >= cfg.min_incidence
        b = _bin_index(rg, edges)
        kept = np.zeros(idx.size, bool)
        for _ in range(2):  # refit on the clipped points
            r = p @ n - d
            e = r * rg / abs(d)
            kept[:] = False
            for bb in np.unique(b[b >= 0]):
                sel = np.flatnonzero((b == bb) & keep_inc)
                if sel.size < 10:
                    continue
                _, k = _clipped_sigma(e[sel], cfg.clip_sigma)
                kept[sel[k]] = True
            if kept.sum() < 10:
                break
            n, d = _fit_plane(p[kept], up)
        r = p @ n - d
        e = r * rg / abs(d)
        for bb in np.unique(b[kept]):
            sel = kept & (b == bb)
            e_bins[bb].append(e[sel])
            r_bins[bb].append(r[sel])
        if normals is not None:
            nn = normals[idx]
            okn = np.isfinite(nn).all(axis=1) & (b >= 0)
            ang = np.degrees(np.arccos(np.clip(np.abs(nn[okn] @ n), -1.0, 1.0)))
            bo = b[okn]
            for bb in np.unique(bo):
                a_bins[bb].append(ang[bo == bb])
        # density: points per m^2 over the interior cells of a grid in the plane
        a1 = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
        a1 /= np.linalg.norm(a1)
        a2 = np.cross(n, a1)
        cell = cfg.density_cell_m
        ij = np.floor(np.stack([p @ a1, p @ a2], axis=1) / cell).astype(np.int64)
        keys, inv, cnt = np.unique(ij, axis=0, return_inverse=True, return_counts=True)
        inv = inv.reshape(-1)
        present = {tuple(k) for k in keys.tolist()}
        interior = np.array([all((k[0] + di, k[1] + dj) in present
                                 for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)))
                             for k in keys.tolist()], dtype=bool) if len(keys) else np.zeros(0, bool)
        if interior.any():
            mean_rg = np.bincount(inv, weights=rg, minlength=len(keys)) / cnt
            cb = _bin_index(mean_rg, edges)
            for k in np.flatnonzero(interior & (cb >= 0)):
                dens[cb[k]].append(cnt[k] * scale / cell ** 2)
        planes_out.append({"normal": n.round(5).tolist(), "offset_m": round(d, 4),
                           "tilt_deg": round(math.degrees(math.acos(min(1.0, abs(float(n @ up))))), 3),
                           "num_points": int(idx.size),
                           "median_range_m": round(float(np.median(rg)), 3),
                           "residual_rms_m": float(np.sqrt(np.mean(r[kept] ** 2)) / corr)
                           if kept.any() else None})
    out: dict[str, Any] = {"planes": planes_out}
    # sums of squares and counts, so that frames merge exactly
    out["plane_count"] = [int(sum(len(x) for x in e_bins[b])) for b in range(nb)]
    # Gaussian-consistent: the clipped values' sum of squares divided by the clipped variance
    # of a unit normal
    out["plane_e_ss"] = [float(sum(float(np.sum(x ** 2)) for x in e_bins[b])) / corr ** 2
                         for b in range(nb)]
    out["plane_r_ss"] = [float(sum(float(np.sum(x ** 2)) for x in r_bins[b])) / corr ** 2
                         for b in range(nb)]
    out["normal_err_count"] = [int(sum(len(x) for x in a_bins[b])) for b in range(nb)]
    out["normal_err_deg"] = [float(np.median(np.concatenate(a_bins[b]))) if a_bins[b] else None
                             for b in range(nb)]
    out["density_cells"] = [len(dens[b]) for b in range(nb)]
    out["density_pts_m2"] = [float(np.median(dens[b])) if dens[b] else None for b in range(nb)]
    return out


# ---------------------------------------------------------------------------------------------
# Organized (depth image) statistics


def _organized(depth: np.ndarray, cfg: StatsConfig) -> dict[str, Any]:
    from scipy import ndimage

    z = np.asarray(depth, dtype=np.float64)
    z = np.where(np.isfinite(z) & (z > 0), z, 0.0)
    valid = z > 0
    H, W = z.shape
    edges = np.asarray(cfg.range_bins_m, dtype=np.float64)
    nb = len(edges) - 1
    out: dict[str, Any] = {"shape": [H, W], "total_px": int(z.size), "valid_px": int(valid.sum())}
    # holes: invalid pixels inside the valid mask closed by a disk (two distance transforms);
    # binned by the depth of the nearest valid pixel
    r = float(cfg.hole_close_px)
    if valid.any():
        dist, (iy, ix) = ndimage.distance_transform_edt(~valid, return_indices=True)
        dilated = dist <= r
        closed = (ndimage.distance_transform_edt(dilated) > r) | valid
        z_near = z[iy, ix]
    else:
        closed = valid.copy()
        z_near = z
    holes = closed & ~valid
    _, nh = ndimage.label(holes)
    out["closed_px"] = int(closed.sum())
    out["hole_px"] = int(holes.sum())
    out["num_holes"] = int(nh)
    zb_near = _bin_index(z_near[closed], edges)
    hb = holes[closed]
    out["closed_count"] = np.bincount(zb_near[zb_near >= 0], minlength=nb).astype(int).tolist()
    out["hole_count"] = np.bincount(zb_near[(zb_near >= 0) & hb], minlength=nb).astype(int).tolist()
    # every invalid pixel, binned by the depth of the nearest valid pixel
    zb_all = _bin_index(z_near.ravel(), edges)
    inv = ~valid.ravel()
    out["px_count"] = np.bincount(zb_all[zb_all >= 0], minlength=nb).astype(int).tolist()
    out["invalid_count"] = np.bincount(zb_all[(zb_all >= 0) & inv],
                                       minlength=nb).astype(int).tolist()
    # local noise: second differences of 1/z along rows and columns
    w = np.zeros_like(z)
    np.divide(1.0, z, out=w, where=valid)
    xs, zs = [], []
    for axis in (0, 1):
        if z.shape[axis] < 3:
            continue
        sl = lambda a, b: (slice(a, z.shape[0] - b), slice(None)) if axis == 0 else \
            (slice(None), slice(a, z.shape[1] - b))  # noqa: E731
        ok = valid[sl(0, 2)] & valid[sl(1, 1)] & valid[sl(2, 0)]
        s2 = w[sl(0, 2)] - 2 * w[sl(1, 1)] + w[sl(2, 0)]
        zc = z[sl(1, 1)]
        xs.append((s2 * zc ** 2 / _SQRT6)[ok])
        zs.append(zc[ok])
    x = np.concatenate(xs) if xs else np.zeros(0)
    zc = np.concatenate(zs) if zs else np.zeros(0)
    b = _bin_index(zc, edges)
    cnt, ss = [], []
    corr = _clip_corr(cfg.clip_sigma)
    for bb in range(nb):
        xb = x[b == bb]
        if xb.size < 10:
            cnt.append(int(xb.size))
            ss.append(0.0)
            continue
        s, keep = _clipped_sigma(xb, cfg.clip_sigma)
        cnt.append(int(keep.sum()))
        # stored as a sum of squares of the kept values, Gaussian-corrected
        ss.append(float(np.sum((xb[keep] - np.mean(xb[keep])) ** 2)) / corr ** 2)
    out["local_count"] = cnt
    out["local_ss"] = ss
    # a jump must also exceed `edge_noise_k` times this frame's local noise at that range
    sig = np.array([math.sqrt(q / c) if c >= 10 else 0.0 for q, c in zip(ss, cnt)])
    if (sig > 0).any():
        good = np.flatnonzero(sig > 0)
        sig = np.interp(np.arange(nb), good, sig[good])  # fill empty bins from neighbours
    zb = _bin_index(z.ravel(), edges).reshape(z.shape)
    sig_img = np.where(zb >= 0, sig[np.maximum(zb, 0)], sig[-1] if zb.size else 0.0)
    # edges and flying pixels along rows and columns (5-pixel windows)
    edge = np.zeros_like(valid)
    fly = np.zeros_like(valid)
    for axis in (0, 1):
        n = z.shape[axis]
        if n < 5:
            continue

        def sl(a: int, b: int):
            return (slice(a, z.shape[0] - b), slice(None)) if axis == 0 else \
                (slice(None), slice(a, z.shape[1] - b))

        L2, L1, C, R1, R2 = (z[sl(k, 4 - k)] for k in range(5))
        ok = (L2 > 0) & (L1 > 0) & (C > 0) & (R1 > 0) & (R2 > 0)
        T = np.maximum(np.maximum(cfg.edge_jump_m, cfg.edge_jump_rel * C),
                       cfg.edge_noise_k * sig_img[sl(2, 2)])
        jump = ok & (np.abs(R1 - L1) > T)
        lo = np.minimum(L1, R1)
        hi = np.maximum(L1, R1)
        gap = hi - lo
        between = (C > lo + 0.1 * gap) & (C < hi - 0.1 * gap)
        off = (np.abs(C - (2 * L1 - L2)) > 0.5 * T) & (np.abs(C - (2 * R1 - R2)) > 0.5 * T)
        edge[sl(2, 2)] |= jump
        fly[sl(2, 2)] |= jump & between & off
    out["edge_px"] = int(edge.sum())
    out["flying_px"] = int(fly.sum())
    return out


# ---------------------------------------------------------------------------------------------
# Front door


def _check_points(points) -> np.ndarray:
    pts = check_points(points)
    pts = pts[np.isfinite(pts).all(axis=1) & (pts != 0).any(axis=1)]
    if len(pts) == 0:
        raise ValueError("points: the cloud has no valid (finite, non-zero) point")
    return pts


def cloud_stats(points=None, up=None, organized=None, intr=None,
                rng: np.random.Generator | None = None, cfg: StatsConfig | None = None, *,
                optical: bool = True, plane_pixels: Sequence[np.ndarray] | None = None,
                with_normals: bool = True) -> dict[str, Any]:
    """Sim-to-real statistics of one frame (see the module docstring for each statistic).

    points: (N, 3) metres; in the camera optical frame (x right, y down, z forward) when
        `optical` (range = z), else any frame with the sensor at the origin (range = ray
        length). None: back-projected from `organized` with `intr`.
    up: (3,) gravity-up in the points' frame; None: estimated (optical frames only).
    organized: (H, W) z-depth image in metres (0 / NaN = invalid) for the image statistics
        (holes, local noise, edges, flying pixels); None skips them.
    intr: simstairs.sensor.camera.Intrinsics of `organized` (needed when points is None).
    rng: numpy Generator for the subsampling (None: default_rng(0)).
    plane_pixels: precomputed plane members as flat pixel indices of `organized` (with
        points None): skips the plane search (used by the calibration on known scenes).
    with_normals: False skips the normal statistics (faster).
    Returns a JSON-ready dict (None for empty bins).
    """
    cfg = StatsConfig() if cfg is None else cfg
    if not isinstance(cfg, StatsConfig):
        raise ValueError(f"cfg must be a StatsConfig, got {type(cfg).__name__}")
    if rng is None:
        rng = np.random.default_rng(0)
    elif not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator or None, got {type(rng).__name__}")
    depth = None
    if organized is not None:
        depth = np.asarray(organized, dtype=np.float64)
        if depth.ndim != 2:
            raise ValueError(f"organized must be an (H, W) depth image, got shape {depth.shape}")
        if intr is not None and depth.shape != intr.shape:
            raise ValueError(f"organized has shape {depth.shape}, intr expects {intr.shape}")
    pix = None
    if points is None:
        if depth is None or intr is None:
            raise ValueError("points is None: give organized= (depth image) and intr= "
                             "(simstairs.sensor.camera.Intrinsics) to back-project it")
        zz = np.where(np.isfinite(depth) & (depth > 0), depth, 0.0)
        pix = np.flatnonzero(zz.ravel() > 0)
        if pix.size == 0:
            raise ValueError("organized: the depth image has no valid pixel")
        pts = intr.backproject(zz).reshape(-1, 3)[pix]
        optical = True
    else:
        if plane_pixels is not None:
            raise ValueError("plane_pixels needs points=None (points from the depth image)")
        pts = _check_points(points)
    if up is not None:
        u = np.asarray(up, dtype=np.float64).reshape(-1)
        if u.shape != (3,) or not np.isfinite(u).all() or np.linalg.norm(u) < 1e-9:
            raise ValueError(f"up must be a finite non-zero 3-vector, got {up!r}")
        u = u / np.linalg.norm(u)
    elif not optical:
        raise ValueError("up is None: it can only be estimated for camera optical frames; "
                         "give up=")
    else:
        u = None
    edges = np.asarray(cfg.range_bins_m, dtype=np.float64)
    n_total = len(pts)
    rg_all = _ranges(pts, optical)
    range_counts = np.bincount(np.maximum(_bin_index(rg_all, edges), 0),
                               weights=(_bin_index(rg_all, edges) >= 0).astype(float),
                               minlength=len(edges) - 1)
    stats: dict[str, Any] = {"range_bins_m": edges.tolist(), "min_bin_count": cfg.min_bin_count,
                             "optical": bool(optical), "n_points": int(n_total),
                             "range_counts": [int(c) for c in range_counts],
                             "frames": 1}
    angle_edges = np.arange(0.0, 180.0 + 1e-9, cfg.angle_bin_deg)
    if angle_edges[-1] < 180.0:
        angle_edges = np.append(angle_edges, 180.0)
    stats["normal_angle_edges_deg"] = angle_edges.tolist()
    if plane_pixels is not None:
        # known plane members: pixels still valid after the noise
        pos = np.full(depth.size, -1, dtype=np.int64)
        pos[pix] = np.arange(pix.size)
        members = [pos[np.asarray(m)][pos[np.asarray(m)] >= 0] for m in plane_pixels]
        if u is None:
            raise ValueError("plane_pixels needs up=")
        acc = _plane_accumulate(pts, members, u, None, cfg, optical, 1.0)
        stats.update(up_used=u.tolist(), up_refine_deg=0.0, n_points_used=int(n_total),
                     normal_angle_counts=None)
    else:
        if cfg.max_points and n_total > cfg.max_points:
            sub = np.sort(rng.choice(n_total, size=cfg.max_points, replace=False))
        else:
            sub = np.arange(n_total)
        ps = pts[sub]
        nrm = _normals(ps, cfg)
        if u is None:
            u = _estimate_up(ps, nrm, rng)
        planes = find_planes(ps, nrm, u, cfg, optical)
        acc = _plane_accumulate(ps, planes.members, planes.up, nrm if with_normals else None,
                                cfg, optical, n_total / len(ps))
        stats.update(up_used=planes.up.tolist(), up_refine_deg=round(planes.up_refine_deg, 3),
                     n_points_used=int(len(ps)))
        if with_normals:
            okn = np.isfinite(nrm).all(axis=1)
            ang = np.degrees(np.arccos(np.clip(nrm[okn] @ planes.up, -1.0, 1.0)))
            stats["normal_angle_counts"] = np.histogram(ang, bins=angle_edges)[0].tolist()
        else:
            stats["normal_angle_counts"] = None
    stats.update(acc)
    stats["organized"] = None if depth is None else _organized(depth, cfg)
    return _finalize(stats)


def depth_stats(depth_m: np.ndarray, intr, up=None, rng: np.random.Generator | None = None,
                cfg: StatsConfig | None = None, **kw) -> dict[str, Any]:
    """`cloud_stats` of a z-depth image (metres, 0 = invalid) back-projected with `intr`."""
    return cloud_stats(None, up=up, organized=depth_m, intr=intr, rng=rng, cfg=cfg, **kw)


def _finalize(s: dict[str, Any]) -> dict[str, Any]:
    """Derived values (RMS per bin, fractions) from the counts and sums of `s`, in place."""
    m = int(s["min_bin_count"])
    sqrt = math.sqrt
    s["plane_noise_m"] = [sqrt(ss / c) if c >= m else None
                          for ss, c in zip(s["plane_e_ss"], s["plane_count"])]
    s["plane_residual_m"] = [sqrt(ss / c) if c >= m else None
                             for ss, c in zip(s["plane_r_ss"], s["plane_count"])]
    s["normal_err_deg"] = [v if (v is not None and c >= m) else None
                           for v, c in zip(s["normal_err_deg"], s["normal_err_count"])]
    s["density_pts_m2"] = [v if (v is not None and c >= 3) else None
                           for v, c in zip(s["density_pts_m2"], s["density_cells"])]
    o = s.get("organized")
    if o is not None:
        o["local_noise_m"] = [sqrt(ss / c) if c >= m else None
                              for ss, c in zip(o["local_ss"], o["local_count"])]
        o["hole_fraction_by_range"] = [h / c if c >= 10 * m else None
                                       for h, c in zip(o["hole_count"], o["closed_count"])]
        o["invalid_fraction_by_range"] = [h / c if c >= 10 * m else None
                                          for h, c in zip(o["invalid_count"], o["px_count"])]
        o["invalid_fraction"] = 1.0 - o["valid_px"] / max(1, o["total_px"])
        o["hole_fraction"] = o["hole_px"] / max(1, o["closed_px"])
        o["mean_hole_px"] = o["hole_px"] / o["num_holes"] if o["num_holes"] else 0.0
        o["edge_fraction"] = o["edge_px"] / max(1, o["valid_px"])
        o["flying_fraction"] = o["flying_px"] / max(1, o["valid_px"])
        o["flying_per_edge"] = o["flying_px"] / o["edge_px"] if o["edge_px"] else 0.0
    return s


def merge_stats(stats: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Combine per-frame statistics (same bins): counts and sums add; medians (normal error,
    density) combine as count-weighted means of the frames' medians."""
    stats = list(stats)
    if not stats:
        raise ValueError("merge_stats: no statistics to merge")
    if len(stats) == 1:
        return dict(stats[0])
    e0 = stats[0]["range_bins_m"]
    for s in stats[1:]:
        if s["range_bins_m"] != e0:
            raise ValueError("merge_stats: statistics with different range_bins_m")
    nb = len(e0) - 1
    out: dict[str, Any] = {"range_bins_m": e0, "min_bin_count": stats[0]["min_bin_count"],
                           "optical": all(s["optical"] for s in stats),
                           "frames": sum(int(s.get("frames", 1)) for s in stats),
                           "normal_angle_edges_deg": stats[0]["normal_angle_edges_deg"]}
    for k in ("n_points", "n_points_used"):
        out[k] = int(sum(s[k] for s in stats))
    for k in ("range_counts", "plane_count", "normal_err_count", "density_cells"):
        out[k] = [int(sum(s[k][b] for s in stats)) for b in range(nb)]
    for k in ("plane_e_ss", "plane_r_ss"):
        out[k] = [float(sum(s[k][b] for s in stats)) for b in range(nb)]
    for k, ck in (("normal_err_deg", "normal_err_count"), ("density_pts_m2", "density_cells")):
        vals = []
        for b in range(nb):
            pairs = [(s[k][b], s[ck][b]) for s in stats if s[k][b] is not None and s[ck][b] > 0]
            w = sum(c for _, c in pairs)
            vals.append(sum(v * c for v, c in pairs) / w if w else None)
        out[k] = vals
    nac = [s["normal_angle_counts"] for s in stats if s.get("normal_angle_counts") is not None]
    out["normal_angle_counts"] = np.sum(nac, axis=0).astype(int).tolist() if nac else None
    out["planes"] = [p for s in stats for p in s.get("planes", [])]
    out["up_used"] = stats[0].get("up_used")
    out["up_refine_deg"] = max(float(s.get("up_refine_deg", 0.0)) for s in stats)
    orgs = [s["organized"] for s in stats if s.get("organized") is not None]
    if orgs:
        o: dict[str, Any] = {"shape": orgs[0]["shape"]}
        for k in ("total_px", "valid_px", "closed_px", "hole_px", "num_holes", "edge_px",
                  "flying_px"):
            o[k] = int(sum(x[k] for x in orgs))
        for k in ("local_count", "closed_count", "hole_count", "px_count", "invalid_count"):
            o[k] = [int(sum(x[k][b] for x in orgs)) for b in range(nb)]
        o["local_ss"] = [float(sum(x["local_ss"][b] for x in orgs)) for b in range(nb)]
        out["organized"] = o
    else:
        out["organized"] = None
    return _finalize(out)
