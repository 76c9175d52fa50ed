"""Measurement correction (paper Eq. 7/8): the rotation R with P_correct = R P.

The corrected frame follows the camera optical convention for a camera squarely facing an
ideal stair: -y is the stair's up axis (tread normal), +z the horizontal direction from
step 1 towards step 2 (the ascent direction for ascending stairs, the descent direction
for descending ones), x = y cross z (right-handed). R's rows are those three axes expressed
in the input frame, so R maps input-frame vectors into the corrected frame.

Up axis u: from the tread planes (`stair_up`) or the caller's gravity vector.
Forward axis f, in order of preference:
  * riser normal (`find_riser`): the paper's alignment of the nearest riser normal with -z.
    Risers are not labelled, so they are searched among label-0 points: for risers in
    front of tread 1 and between consecutive treads, candidates are label-0 points whose
    height along u lies strictly inside the band between the two tread heights (shrunk by
    a margin), whose forward coordinate lies between the two tread centres, and whose
    lateral coordinate lies within the treads' width. A RANSAC plane on the candidates is
    accepted when it is near-vertical and faces along the ascent direction estimated from
    the centres (side walls and stringers are vertical but face sideways).
  * PCA of the tread centres: the first principal axis of the centres is the stair's slope
    line; its component orthogonal to u is the going direction (the paper's "PCA" path for
    stairs without risers).
  * single tread: the in-plane minor principal axis of its inliers (a tread is wider than
    deep), signed away from the frame origin (the camera).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from simstairs.geometry.quantile import median, percentile
from simstairs.geometry.vec import CAM_UP, cross3

from .planes import PlaneFit, fit_plane

__all__ = ["RiserFit", "stair_up", "centre_forward", "tread_forward", "find_riser",
           "frame_from_up_forward", "minimal_rotation"]


# the riser search (`find_riser`)
RISER_MARGIN_FRAC = 0.15       # of the rise, off each end of the band between two treads
RISER_LATERAL_MARGIN_M = 0.05  # beyond the treads' lateral extent
RISER_MAX_TILT_DEG = 15.0      # of the riser's normal from horizontal
RISER_MAX_YAW_DEG = 40.0       # of the riser's normal from the ascent direction
RISER_MIN_INLIER_RATIO = 0.5   # of the candidates the riser plane explains
RISER_MAX_CANDIDATES = 3       # risers tried, nearest first


@dataclass(frozen=True, eq=False)
class RiserFit:
    """A riser plane found among label-0 points.

    normal: (3,) unit, horizontal-ish, facing the start of the stair (against the forward
    direction), input frame. center: (3,) inlier mean. between: (p, n) tread indices the
    riser lies between (p = 0: in front of the first tread). num_candidates, num_inliers.
    """

    normal: np.ndarray
    center: np.ndarray
    between: tuple[int, int]
    num_candidates: int
    num_inliers: int


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def stair_up(normals: np.ndarray, scatters: np.ndarray, consensus_deg: float,
             weights: np.ndarray | None = None) -> np.ndarray:
    """Stair up axis from tread planes (rows ordered nearest tread first).

    normals: (K, 3) unit normals already oriented up; scatters: (K, 3, 3) inlier scatter
    matrices. One normal for the consistent treads:
    those within `consensus_deg` of the tread normal with the most support (the summed
    `weights`, else scatter traces, of the treads within consensus_deg of it; the nearest
    tread wins ties), so that one or two tilted near "treads" (a ramp, a bench, a patch of
    wall) cannot pull the rest. With `weights` (plane_space "disparity": normals fitted in
    disparity, weights their point counts) the result is their weighted mean direction;
    without, the smallest eigenvector of the sum of their scatter matrices (each about its
    own centre), which weights each tread by how much plane it shows. Returns (3,) unit
    vector with the orientation of normals[0].
    """
    n0 = normals[0]
    if normals.shape[0] == 1:
        return n0.copy()
    cos_min = np.cos(np.radians(consensus_deg))
    agree = normals @ normals.T >= cos_min
    w = (np.asarray(weights, dtype=np.float64) if weights is not None
         else np.trace(scatters, axis1=1, axis2=2))
    support = agree.astype(np.float64) @ w
    keep = agree[int(np.argmax(support))]  # argmax: the first (nearest) of equal supports
    if weights is not None:
        u = (normals[keep] * w[keep, None]).sum(axis=0)
        u /= np.linalg.norm(u)
    else:
        _, vecs = np.linalg.eigh(scatters[keep].sum(axis=0))
        u = vecs[:, 0]
    return u if u @ n0 > 0 else -u


def _horizontal(v: np.ndarray, u: np.ndarray, min_norm: float = 0.1) -> np.ndarray | None:
    """Unit component of v orthogonal to u, or None when v is (almost) parallel to u."""
    h = v - (v @ u) * u
    n = np.linalg.norm(h)
    return None if n < min_norm * np.linalg.norm(v) else h / n


def centre_forward(centres: np.ndarray, u: np.ndarray) -> np.ndarray | None:
    """Forward axis from PCA of (K >= 2, 3) tread centres ordered by step index.

    The first principal axis, signed from the first to the last centre and projected
    orthogonal to u. None for K < 2 or a degenerate (vertical) axis.
    """
    if centres.shape[0] < 2:
        return None
    x = centres - centres.mean(axis=0)
    _, _, vt = np.linalg.svd(x, full_matrices=False)
    axis = vt[0]
    if axis @ (centres[-1] - centres[0]) < 0:
        axis = -axis
    return _horizontal(axis, u)


def shape_forward(tread_points: list[np.ndarray], u: np.ndarray) -> np.ndarray | None:
    """Forward axis (3,) unit, sign arbitrary, from the treads' shapes: the minor axis of
    the summed scatter of each tread's horizontal footprint about its own mean, divided by
    its point count so that every tread weighs the same (treads are shallow along the
    flight, wide across it; unlike the line through their centres this does not turn when
    only part of each tread is labelled). tread_points: per tread (M_i, 3) points; u: (3,)
    unit up. None without a horizontal basis or for an isotropic scatter."""
    e1 = _horizontal(np.array([1.0, 0.0, 0.0]), u)
    if e1 is None:
        e1 = _horizontal(np.array([0.0, 1.0, 0.0]), u)
    if e1 is None:
        return None
    e2 = cross3(u, e1)
    S = np.zeros((2, 2))
    for p in tread_points:
        if p.shape[0] < 2:
            continue
        xy = np.c_[p @ e1, p @ e2]
        xy = xy - xy.mean(axis=0)
        S += xy.T @ xy / p.shape[0]
    vals, vecs = np.linalg.eigh(S)  # ascending: column 0 is the minor axis
    if vals[1] <= 1.05 * vals[0]:
        return None
    return vecs[0, 0] * e1 + vecs[1, 0] * e2


EDGE_BIN_M = 0.04       # lateral bins along a nosing edge
EDGE_MIN_SPAN_M = 0.25  # an edge shorter than this across the flight gives no direction
EDGE_MAX_MAD_M = 0.015  # a nosing is straight: its bins' median deviation from the line


BORDER_TAN = 0.01  # a point this near (tan of the angle, ~0.6 deg) the image's edge is on it


def image_border(pts: np.ndarray) -> np.ndarray:
    """(4,) the inner box (x/z min, max, y/z min, max; tan of the angles off the optical
    axis) of a camera-frame cloud (N, 3, z > 0) within which a point is not on the image's
    border: the cloud's extremes moved in by BORDER_TAN."""
    tx, ty = pts[:, 0] / pts[:, 2], pts[:, 1] / pts[:, 2]
    return np.array([tx.min() + BORDER_TAN, tx.max() - BORDER_TAN,
                     ty.min() + BORDER_TAN, ty.max() - BORDER_TAN])


def at_border(p: np.ndarray, border: np.ndarray) -> np.ndarray:
    """(M,) bool: camera-frame points p (M, 3) on the image's border (outside the inner box
    `border` of `image_border`)."""
    tx, ty = p[:, 0] / p[:, 2], p[:, 1] / p[:, 2]
    return (tx <= border[0]) | (tx >= border[1]) | (ty <= border[2]) | (ty >= border[3])


def nosing_line(p: np.ndarray, u: np.ndarray, f: np.ndarray, nosing_low: bool,
                border: np.ndarray | None = None):
    """(slope ds/dl of one tread's nosing edge in the (l = u x f, f) plane, lateral span m)
    or None: per EDGE_BIN_M bin across the flight the 5th (nosing_low) or 95th percentile
    of the points along f, a Theil-Sen line through them, kept when it spans at least
    EDGE_MIN_SPAN_M and the bins lie within EDGE_MAX_MAD_M (median) of it. With `border`
    (camera-frame points: `image_border`), a bin whose edge point is on the border
    (`at_border`) is left out: there the image cuts the tread, not its nosing."""
    lat = cross3(u, f)
    a, s = p @ lat, p @ f
    if a.size < 50:
        return None
    lo, hi = percentile(a, [2.0, 98.0])
    nb = int((hi - lo) / EDGE_BIN_M)
    if nb < 5:
        return None
    b = np.clip(((a - lo) / EDGE_BIN_M).astype(np.int64), 0, nb - 1)
    order = np.lexsort((s, b))  # by bin, then along f
    bs, ss = b[order], s[order]
    counts = np.bincount(bs, minlength=nb)
    start = np.r_[0, np.cumsum(counts)[:-1]]
    full = np.flatnonzero(counts >= 3)
    # each bin's 5th / 95th percentile along f (nearest rank), and its outermost point
    q = 0.05 if nosing_low else 0.95
    rank = start[full] + np.floor(q * (counts[full] - 1)).astype(np.int64)
    outer = start[full] if nosing_low else start[full] + counts[full] - 1
    keep = np.ones(full.size, dtype=bool)
    if border is not None:
        keep = ~at_border(p[order[outer]], border)
    xs = list(lo + (full[keep] + 0.5) * EDGE_BIN_M)
    ys = list(ss[rank[keep]])
    if len(xs) < 5:
        return None
    xs, ys = np.array(xs), np.array(ys)
    i, j = np.triu_indices(xs.size, 1)
    slope = float(median((ys[j] - ys[i]) / (xs[j] - xs[i])))
    res = ys - slope * xs
    mad = float(median(np.abs(res - median(res))))
    span = float(xs[-1] - xs[0])
    if span < EDGE_MIN_SPAN_M or mad > EDGE_MAX_MAD_M:
        return None
    return slope, span


def edge_forward(tread_points: list[np.ndarray], u: np.ndarray, f0: np.ndarray,
                 nosing_low: bool, iters: int = 2, border: np.ndarray | None = None):
    """Forward axis (3,) unit, signed as f0, perpendicular to the treads' nosing edges, with
    the mean bin residual of the last pass, or None. A nosing is a straight line across the
    flight on a full or a partly seen tread, at any yaw; the lines through the edges seen
    (`nosing_line`, nosing on the low-f side when `nosing_low`) turn f0 by their
    span-weighted mean slope, `iters` times. tread_points: per tread (M, 3); u: unit up;
    f0: (3,) horizontal start axis; border: as `nosing_line`'s."""
    f = f0 / np.linalg.norm(f0)
    found = False
    for _ in range(iters):
        fits = [e for e in (nosing_line(p, u, f, nosing_low, border) for p in tread_points)
                if e]
        if not fits:
            break
        found = True
        sl = np.array([e[0] for e in fits])
        w = np.array([e[1] for e in fits])
        slope = float(np.sum(sl * w) / np.sum(w))
        lat = cross3(u, f)
        edge = lat + slope * f  # the nosing's direction; forward is perpendicular to it
        fn = cross3(edge, u)
        fn /= np.linalg.norm(fn)
        f = fn if fn @ f >= 0 else -fn
    return f if found else None


def tread_forward(points: np.ndarray, center: np.ndarray, u: np.ndarray) -> np.ndarray | None:
    """Forward axis from one tread's inliers (N, 3): the minor in-plane principal axis
    (treads are wider than deep), signed so that it points away from the origin."""
    x = points - center
    x = x - np.outer(x @ u, u)
    _, vecs = np.linalg.eigh(x.T @ x)
    # Eigenvalues ascending: [~0 (normal), minor in-plane, major in-plane].
    f = _horizontal(vecs[:, 1], u)
    if f is None:
        return None
    return f if f @ center >= 0 else -f


def frame_from_up_forward(u: np.ndarray, f: np.ndarray) -> np.ndarray:
    """R (3, 3) whose rows are the corrected x, y, z axes in the input frame: y = -u,
    z = f made orthogonal to u (u has priority: it sets the heights), x = y cross z."""
    u = _unit(u)
    z = _unit(f - (f @ u) * u)
    y = -u
    x = cross3(y, z)
    return np.stack([x, y, z])


def minimal_rotation(u: np.ndarray, target: np.ndarray = CAM_UP) -> np.ndarray:
    """Smallest rotation R with R u = target (both unit), by Rodrigues' formula."""
    u = _unit(u)
    t = _unit(target)
    axis = cross3(u, t)
    s = np.linalg.norm(axis)
    c = float(u @ t)
    if s < 1e-12:
        if c > 0:
            return np.eye(3)
        # Opposite vectors: rotate by pi about any axis orthogonal to u.
        perp = _unit(cross3(u, [1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 1.0, 0.0]))
        return 2.0 * np.outer(perp, perp) - np.eye(3)
    k = axis / s
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + s * kx + (1 - c) * (kx @ kx)


def find_riser(points0: np.ndarray, tread_centres: np.ndarray, tread_indices: np.ndarray,
               tread_lateral: np.ndarray, u: np.ndarray, f: np.ndarray, *, cfg,
               rng: np.random.Generator) -> RiserFit | None:
    """Search the nearest visible riser among label-0 points.

    points0: (M, 3) label-0 points. tread_centres: (K >= 2, 3) ordered by step index;
    tread_indices: (K,) step indices; tread_lateral: (K, 2) min/max of each tread's inliers
    along the lateral axis cross(u, f). u: stair up; f: forward from the centres (unit,
    orthogonal to u). cfg: ModelingConfig (riser_* fields, plane fit settings).
    Candidates, nearest first: the riser in front of tread 1, then those between
    consecutive treads whose indices differ by 1; at most RISER_MAX_CANDIDATES. Candidate
    points lie inside the height band between the two treads shrunk by RISER_MARGIN_FRAC of
    the rise at each end and within the treads' lateral extent widened by
    RISER_LATERAL_MARGIN_M; a plane is a riser when it explains RISER_MIN_INLIER_RATIO of
    them, is within RISER_MAX_TILT_DEG of vertical and within RISER_MAX_YAW_DEG of facing
    along f (a side wall or stringer is vertical too).
    """
    k = tread_centres.shape[0]
    if k < 2 or points0.shape[0] < cfg.min_points:
        return None
    lat_axis = cross3(u, f)
    h0, s0, l0 = points0 @ u, points0 @ f, points0 @ lat_axis
    hc, sc = tread_centres @ u, tread_centres @ f
    n12 = float(tread_indices[1] - tread_indices[0])
    rise = (hc[1] - hc[0]) / n12  # signed: > 0 ascending
    going = (sc[1] - sc[0]) / n12

    # (index pair, height band, forward band, lateral band)
    cands = [((0, int(tread_indices[0])), (hc[0] - rise, hc[0]), (sc[0] - going, sc[0]),
              tuple(tread_lateral[0]))]
    for i in range(k - 1):
        if tread_indices[i + 1] - tread_indices[i] == 1:
            lat = (min(tread_lateral[i, 0], tread_lateral[i + 1, 0]),
                   max(tread_lateral[i, 1], tread_lateral[i + 1, 1]))
            cands.append(((int(tread_indices[i]), int(tread_indices[i + 1])),
                          (hc[i], hc[i + 1]), (sc[i], sc[i + 1]), lat))

    max_tilt = np.sin(np.radians(RISER_MAX_TILT_DEG))
    min_facing = np.cos(np.radians(RISER_MAX_YAW_DEG))
    for between, hb, sb, lb in cands[: RISER_MAX_CANDIDATES]:
        h_lo, h_hi = min(hb), max(hb)
        margin = RISER_MARGIN_FRAC * (h_hi - h_lo)
        s_lo, s_hi = min(sb), max(sb)
        mask = ((h0 > h_lo + margin) & (h0 < h_hi - margin)
                & (s0 > s_lo) & (s0 < s_hi)
                & (l0 > lb[0] - RISER_LATERAL_MARGIN_M)
                & (l0 < lb[1] + RISER_LATERAL_MARGIN_M))
        ncand = int(mask.sum())
        if ncand < cfg.min_points:
            continue
        fit: PlaneFit | None = fit_plane(points0[mask], dist_m=cfg.plane_dist_m,
                                         iters=cfg.ransac_iters, rng=rng,
                                         method=cfg.plane_method,

                                         # "auto" is model_stairs' to resolve; called
                                         # directly, the frame is unknown: euclidean
                                         space=("euclidean" if cfg.plane_space == "auto"
                                                else cfg.plane_space))
        if fit is None or fit.num_inliers < cfg.min_points:
            continue
        if fit.num_inliers < RISER_MIN_INLIER_RATIO * ncand:
            continue
        n = fit.normal if fit.normal @ f < 0 else -fit.normal  # face the stair's start
        if abs(n @ u) > max_tilt or -(n @ f) < min_facing:
            continue
        return RiserFit(normal=n, center=fit.center, between=between,
                        num_candidates=ncand, num_inliers=fit.num_inliers)
    return None
