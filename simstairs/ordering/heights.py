"""Step order from geometry, for segmenters that only say which points are tread.

A PointNet++ trained with `model.order=height` predicts tread (any k >= 1) vs non-step; the
order of the treads, a global property of the view, is then read off the heights here
instead of being learnt (`order_by_height`). numpy and scipy.
"""

from __future__ import annotations

import numpy as np

from simstairs.geometry import CAM_UP, PRIORS
from simstairs.geometry.footprint import components, flat_surface_depth, horizontal, minor_extent
from simstairs.validation import check_cam_height, unit_vector

from .rise import CAM_HEIGHT_TOL_M, rise_on_grid, step_numbers

__all__ = ["height_levels", "order_by_height", "stand_height"]


def height_levels(h: np.ndarray, *, bin_m: float = 0.01, sigma_m: float = 0.015,
                  min_sep_m: float = 0.06, min_points: int = 30,
                  tol_m: float = 0.05) -> list[np.ndarray]:
    """Split heights into levels at the modes of their smoothed histogram.

    h: (M,) metres. The histogram (bins `bin_m`) is smoothed by a Gaussian of `sigma_m`;
    its local maxima, strongest first, no two closer than `min_sep_m`, holding at least
    `min_points` points within min_sep_m / 2, are the levels; a point goes to the nearest
    level (cut half-way between neighbours) when it is within `tol_m` of it, so sparse
    far treads below min_points are left out rather than merged into the last level.
    Unlike a gap rule this separates far treads whose noisy height spreads (2-3 cm at 3 m
    with the D455) touch. Returns index arrays in increasing height (empty list: no
    level)."""
    m = h.size
    if m == 0:
        return []
    lo = float(h.min()) - 4 * sigma_m
    nb = int(np.ceil((float(h.max()) + 4 * sigma_m - lo) / bin_m)) + 1
    counts = np.bincount(((h - lo) / bin_m).astype(np.int64), minlength=nb).astype(np.float64)
    r = int(np.ceil(3 * sigma_m / bin_m))
    x = np.arange(-r, r + 1) * bin_m
    kern = np.exp(-0.5 * (x / sigma_m) ** 2)
    sm = np.convolve(counts, kern / kern.sum(), mode="same")
    left, right = np.r_[-np.inf, sm[:-1]], np.r_[sm[1:], -np.inf]
    peaks = np.flatnonzero((sm >= left) & (sm > right) & (sm > 0))
    centres = lo + (peaks[np.argsort(-sm[peaks], kind="stable")] + 0.5) * bin_m
    hs = np.sort(h)
    kept: list[float] = []
    for c in centres.tolist():
        support = np.searchsorted(hs, c + min_sep_m / 2) - np.searchsorted(hs, c - min_sep_m / 2)
        if support >= min_points and all(abs(c - k) >= min_sep_m for k in kept):
            kept.append(c)
    if not kept:
        return []
    lev = np.sort(np.array(kept))
    cuts = 0.5 * (lev[1:] + lev[:-1])
    piece = np.searchsorted(cuts, h)
    near = np.abs(h - lev[piece]) <= tol_m
    return [np.flatnonzero((piece == j) & near) for j in range(lev.size)]


def _fill_gaps(pieces, deep_levels, h, xy, u, sub, cell_m, flight_tol, max_depth_m, min_points,
               h_all, xy_all, idx_all, max_surface_m):
    """Levels kept (pieces, increasing height, >= 2) plus the treads recovered from the
    levels dropped as too deep (deep_levels): a tread's level also takes the tread-called
    points elsewhere at its height (clutter, a wall's foot, a far side face), which makes it
    deeper than any tread. Of such a level, the horizontal component
    (`footprint.components`, cells of `cell_m`) that holds >= min_points, is no deeper than
    max_depth_m and lies nearest to where the flight puts a tread of its height
    (least-squares line of the kept levels' centres against height), within flight_tol x
    their spacing per rise, becomes a level (the rest of it stays 0), when the level lies
    - in a gap of the kept levels of >= 1.6 rises (`rise_on_grid`), >= 0.6 rises from both
      ends of it (a missed tread, not a level splitting a rise), or
    - 0.6-1.4 rises beyond the lowest or highest kept level, and its flat surface
      (`footprint.flat_surface_depth`) is no deeper than max_surface_m (0: no check; a
      floor or landing beyond the flight is).
    h (M,), xy (M, 2), sub (M, 3): heights, horizontal coordinates, points of the tread
    points; h_all, xy_all: of all points, idx_all maps tread points to them."""
    gh = np.array([np.median(h[p]) for p in pieces])
    gaps = np.diff(gh)
    rise = rise_on_grid(gh[1:] - gh[0])
    if rise is None:
        return pieces
    gc = np.array([np.median(xy[p], axis=0) for p in pieces])
    coef, *_ = np.linalg.lstsq(np.c_[np.ones_like(gh), gh], gc, rcond=None)
    rises = np.maximum(1, np.rint(gaps / rise))
    spacing = float(np.median(np.linalg.norm(np.diff(gc, axis=0), axis=1) / rises))
    out = list(pieces)
    for p in deep_levels:
        hp = float(np.median(h[p]))
        j = int(np.searchsorted(gh, hp))
        end = not 0 < j < gh.size
        if end:
            if not 0.6 * rise <= min(abs(hp - gh[0]), abs(hp - gh[-1])) <= 1.4 * rise:
                continue
        elif gaps[j - 1] < 1.6 * rise or min(hp - gh[j - 1], gh[j] - hp) < 0.6 * rise:
            continue
        best, best_dist = None, np.inf
        for c in components(xy[p], cell_m):
            q = p[c]
            if q.size < min_points or minor_extent(sub[q], u) > max_depth_m:
                continue
            dist = float(np.linalg.norm(np.median(xy[q], axis=0)
                                        - (coef[0] + coef[1] * np.median(h[q]))))
            if dist < best_dist:
                best, best_dist = q, dist
        if best is not None and best_dist <= flight_tol * spacing:
            if end and max_surface_m > 0 \
                    and flat_surface_depth(h_all, xy_all, idx_all[best]) > max_surface_m:
                continue
            out.append(best)
    return sorted(out, key=lambda p: float(np.median(h[p])))


def stand_height(points: np.ndarray, up: np.ndarray, frac: float = 0.05, k: int = 10,
                 max_tilt_deg: float = 20.0, min_points: int = 30) -> float | None:
    """Height (m, along unit `up`) of the surface the robot stands on, or None: among the
    `frac` of the points nearest the camera's foot (horizontally), the median height of
    those whose local plane (PCA of `k` neighbours) is within `max_tilt_deg` of level;
    None with fewer than `min_points` such points (no level ground near the robot: risers
    and nosings only). The floor of an ascent, the landing of a descent, the robot's own
    tread on a stair."""
    from scipy.spatial import cKDTree

    if len(points) < max(k, min_points):
        return None
    h = points @ up
    d = np.linalg.norm(points - np.outer(h, up), axis=1)
    m = max(min_points, int(frac * len(points)))
    near = np.argpartition(d, min(m, len(points)) - 1)[:m]
    # The k neighbours of a near point lie within its k-th neighbour distance, so
    # horizontally within d_max + that distance of the foot: a tree over the points up to
    # `margin` beyond the near ones finds the same neighbours whenever every k-th
    # neighbour distance is within the margin (checked; else the whole cloud's tree).
    margin = 0.25
    cand = np.flatnonzero(d <= float(d[near].max()) + margin)
    dist, nb = cKDTree(points[cand]).query(points[near], k=k)
    if cand.size >= k and float(dist[:, -1].max()) <= margin:
        nb = cand[nb]
    else:
        _, nb = cKDTree(points).query(points[near], k=k)
    x = points[nb]
    x = x - x.mean(axis=1, keepdims=True)
    _, vecs = np.linalg.eigh(x.transpose(0, 2, 1) @ x)  # batched matmul: ~5x einsum's speed
    level = np.abs(vecs[:, :, 0] @ up) >= np.cos(np.radians(max_tilt_deg))
    if level.sum() < min_points:
        return None
    return float(np.median(h[near][level]))


MIN_RISE_M = PRIORS.rise_m[0]  # no stair rises less


def _level_share(h_all: np.ndarray, h_level: np.ndarray, hm: float,
                 band_m: float = 0.03) -> float:
    """Share of all points within `band_m` of a level's median height `hm` that are the
    level's own (tread-called) points. h_all: (N,) heights of the cloud; h_level: (M,) the
    level's."""
    in_band = int(np.count_nonzero(np.abs(h_all - hm) < band_m))
    return float(np.count_nonzero(np.abs(h_level - hm) < band_m)) / max(in_band, 1)


def _going_axis(xy_levels: list[np.ndarray]) -> np.ndarray | None:
    """Unit horizontal axis (2,) along which the treads are shallow: the minor eigenvector
    of the summed scatter of each level's footprint about its own mean (a tread is longer
    across the stair than along it; summing over levels lets the large treads decide).
    None for a degenerate (isotropic) scatter."""
    S = sum((q - q.mean(axis=0)).T @ (q - q.mean(axis=0)) for q in xy_levels)
    vals, vecs = np.linalg.eigh(S)
    return None if vals[1] <= 1.05 * vals[0] else vecs[:, 0]


def _drop_far_ends(cxy: np.ndarray, numbers: np.ndarray, max_run_m: float) -> np.ndarray:
    """(K,) bool keep-mask over levels in step order: the first / last level is dropped when
    its horizontal centre distance to its neighbour (cxy (K, 2) m) per step number exceeds
    `max_run_m`. Of two levels that far apart both go: which is the stair is not known,
    and keeping the larger was measured worse (more misplaced first treads)."""
    run = np.linalg.norm(np.diff(cxy, axis=0), axis=1) / np.maximum(np.diff(numbers), 1)
    keep = np.ones(cxy.shape[0], dtype=bool)
    keep[0] = run[0] <= max_run_m
    keep[-1] = run[-1] <= max_run_m
    return keep


def order_by_height(points: np.ndarray, tread_mask: np.ndarray, up: np.ndarray | None = None,
                    *, sigma_m: float = 0.015, min_sep_m: float = 0.06,
                    min_points: int = 30, stand_tol_m: float = 0.03, stand_frac: float = 0.05,
                    max_tread_depth_m: float = PRIORS.tread_depth_max_m,
                    max_surface_depth_m: float = PRIORS.tread_depth_max_m,
                    stand_max_share: float = 0.75, own_margin_m: float | None = 0.05,
                    own_lateral_m: float = 0.5, stand_split: bool = True,
                    max_run_m: float = 1.2, cam_height_m: float | None = None,
                    cam_height_tol_m: float = CAM_HEIGHT_TOL_M, level_cell_m: float = 0.1,
                    flight_tol: float = 0.5, ahead_only: bool = True) -> np.ndarray:
    """(N,) int16 paper labels (0 non-step, k >= 1 step order) for the tread points.

    points: (N, 3) metres, a frame with the camera at its origin and z its optical axis
    (the camera optical frame, or that frame rotated about its origin to gravity-up);
    tread_mask: (N,) bool, the points a segmenter called tread; up: (3,) gravity up in that
    frame (default (0, -1, 0), the optical frame's up).

    1. Height levels: `height_levels` of h = p . up over the tread points (histogram modes
       `min_sep_m` apart, smoothing `sigma_m`); a level is one tread, except
       - a level within `stand_tol_m` of the stand height: `stand_height` (frac
         `stand_frac`) of the points not called tread, or, when the caller knows the
         camera's height above the surface the robot stands on (`cam_height_m`, a legged
         robot's leg kinematics) and that estimate is missing or more than
         `cam_height_tol_m` from -cam_height_m, -cam_height_m (an IMU up a degree off
         raises a floor 3 m away by 5 cm: the estimate, from the ground nearest the foot,
         is the better height when it agrees). It also serves the stand split below. That
         level is the stand surface, step 0 (0 turns this off), unless (for an estimated
         stand height without cam_height_m only) the level holds at least
         `stand_max_share` of all points within 3 cm of its height (`_level_share`): a
         floor the robot stands on extends far beyond what is called tread; a tread 1
         whose few missed points are all the level ground near the robot (floor under it
         out of view) is mostly called tread;
       - a level deeper than `max_tread_depth_m` (minor horizontal extent): a floor or a
         landing (0 turns this off), except the tread it may hold beside the clutter that
         made it deep: with `level_cell_m` > 0, `_fill_gaps` takes back a horizontal
         component of it (cells of level_cell_m) that fills a gap of the flight or extends
         it by one rise where the other levels' centres put a tread (within `flight_tol` x
         their spacing per rise);
       - the lowest or highest level when its flat surface, all points at its height
         joined to it, is deeper than `max_surface_depth_m` (`footprint.surface_depth`): a floor
         or landing whose near strip was called tread (0 turns this off; 0.6 m: goings
         <= 0.40 m plus a nosing, top landings >= 0.8 m).
       These are what a segmenter most often calls tread wrongly (flat, level ground).
    2. Direction: ascending when the levels rise as they recede from the camera (sign of
       the point-weighted covariance of level height and distance from the camera along
       the going axis, `_going_axis`, when all level centres lie on one side of the
       camera along it; else, or with no such axis, along the camera's horizontal
       forward: a camera beside the flight part way along it still relies on the latter),
       descending otherwise.
       The robot's own tread (on a stair): the one level whose footprint (2-98 % extent)
       along the going axis (`_going_axis`), widened by `own_margin_m` (None turns this
       off), holds the camera's foot, which also lies within `own_lateral_m` of its extent
       across the stair (a camera beside the flight stands on none of it). It is step 0,
       as are the levels on its far side (below it when ascending, above when descending:
       behind the robot, the truth's step 0 too); with levels on one side of it only, that
       side sets the direction. Without such a level (the robot's tread not called tread,
       or out of view; also with own_margin_m=None), `stand_split`: with levels more than
       `stand_tol_m` above and below `stand_height` and the camera's foot within the
       levels' span along the going axis, the robot stands within the flight; only the
       levels ahead of it (the direction's side), more than stand_tol_m from the stand
       height, stay. Otherwise, with `ahead_only` and a known `cam_height_m`, only the
       levels ahead of the stand height stay (above it ascending, below it descending):
       what the net calls tread on the other side (the floor below an ascent, a wall top
       or a rail above a descent) is not a step the robot is approaching (from an
       estimated stand height instead it lost treads, so it needs the known one).
       With no stand height at all (none estimated, none known), an ascent's lowest level
       is a step only when at least `min_points` points lie more than MIN_RISE_M / 2
       below it (its riser, or the ground seen past an open riser): the floor in front
       of a flight, called tread, has nothing below it.
    3. Step 1 is the lowest level when ascending, the highest when descending; a level
       u above (below) it is 1 + round(u / r) (`rise.step_numbers`), r the rise that puts
       the most levels on a grid of whole rises from step 1 (`rise.rise_on_grid`, in
       StairPriors.rise_m), so a missed tread or a mid landing uses up a number, as the
       truth labels do; a level off that grid (a clutter patch half-way up a rise) is not
       a step.
    4. The first or last level is dropped when its horizontal centre distance to its
       neighbour per number exceeds `max_run_m` (0 turns this off): no stair has such
       a run (goings <= 0.4 m; a mid landing, <= 1.6 m deep in the generator, uses up a
       number); such a level is a flat top of something else, and it wrecks the depth.
    Fewer than `min_points` tread points: all 0.
    """
    pts = np.asarray(points, dtype=np.float64)
    mask = np.asarray(tread_mask, dtype=bool)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must have shape (N, 3), got {pts.shape}")
    if mask.shape != (pts.shape[0],):
        raise ValueError(f"tread_mask must have shape ({pts.shape[0]},), got {mask.shape}")
    u = CAM_UP if up is None else unit_vector(up)
    check_cam_height(cam_height_m)
    for name, value in (("level_cell_m", level_cell_m), ("flight_tol", flight_tol)):
        if not (np.isfinite(value) and value >= 0):
            raise ValueError(f"{name} must be >= 0 (0 turns gap filling off); got {value!r}")
    if not (np.isfinite(cam_height_tol_m) and cam_height_tol_m > 0):
        raise ValueError(f"cam_height_tol_m must be > 0 (m); got {cam_height_tol_m!r}")
    labels = np.zeros(pts.shape[0], dtype=np.int16)
    idx = np.flatnonzero(mask)
    if idx.size < min_points:
        return labels
    sub = pts[idx]
    h_all = pts @ u
    h = h_all[idx]
    pieces = [p for p in height_levels(h, sigma_m=sigma_m, min_sep_m=min_sep_m,
                                       min_points=min_points) if p.size]
    xy_all = horizontal(pts, u)
    h0 = None
    if stand_tol_m > 0:
        # not from all points: close to a stair, the nearest level points are tread 1's
        h0 = stand_height(pts[~mask], u, stand_frac)
        # the estimate from the level ground nearest the foot, if it confirms the known
        # height (nearer the foot an up off by a degree biases it less); else the known
        if cam_height_m is not None and (h0 is None
                                         or abs(h0 + cam_height_m) > cam_height_tol_m):
            h0 = -float(cam_height_m)
        if h0 is not None:
            def stands_on(p: np.ndarray) -> bool:
                hm = float(np.median(h[p]))
                # a known height needs no share check (it guards an estimate taken from
                # tread 1's missed points)
                return (abs(hm - h0) <= stand_tol_m
                        and (cam_height_m is not None
                             or _level_share(h_all, h[p], hm) < stand_max_share))

            pieces = [p for p in pieces if not stands_on(p)]
    deep_levels: list[np.ndarray] = []
    if max_tread_depth_m > 0:
        deep = [minor_extent(sub[p], u) > max_tread_depth_m for p in pieces]
        deep_levels = [p for p, d in zip(pieces, deep) if d]
        pieces = [p for p, d in zip(pieces, deep) if not d]
    if max_surface_depth_m > 0 and pieces:
        # only the lowest and the highest level can be the floor a flight starts from or
        # ends on (a landing between treads is caught by max_tread_depth_m)
        ends = {0, len(pieces) - 1}
        pieces = [p for j, p in enumerate(pieces)
                  if j not in ends
                  or flat_surface_depth(h_all, xy_all, idx[p]) <= max_surface_depth_m]
    if level_cell_m > 0 and deep_levels and len(pieces) >= 2:
        pieces = _fill_gaps(pieces, deep_levels, h, xy_all[idx], u, sub, level_cell_m,
                            flight_tol, max_tread_depth_m, min_points, h_all, xy_all, idx,
                            max_surface_depth_m)
    if len(pieces) <= 1:
        return _one_or_none(labels, idx, pieces)
    fwd = np.array([0.0, 0.0, 1.0]) - u[2] * u  # the optical axis, horizontal
    fwd = fwd / max(float(np.linalg.norm(fwd)), 1e-9)  # (looking straight down: any axis)
    level_h = np.array([np.median(h[p]) for p in pieces])  # increasing (split order)
    level_s = np.array([np.median(sub[p] @ fwd) for p in pieces])
    w = np.array([p.size for p in pieces], dtype=np.float64)
    dh, ds = level_h - np.average(level_h, weights=w), level_s - np.average(level_s, weights=w)
    ascending = float(np.sum(w * dh * ds)) >= 0.0
    xy = xy_all[idx]
    a = _going_axis([xy[p] for p in pieces])
    keep = None  # the levels ahead of a robot standing within the flight
    if a is not None:
        # each level's 2 / 50 / 98 % along the going axis; the camera's foot is at 0
        q = np.array([np.percentile(xy[p] @ a, [2.0, 50.0, 98.0]) for p in pieces])
        ext, cs = q[:, [0, 2]], q[:, 1]
        if (cs > 0).all() or (cs < 0).all():
            # the camera off the flight: the levels recede from it along the going axis,
            # whichever way it looks (the optical axis fails on views across the stair)
            sa = cs * np.sign(cs[0])
            ascending = float(np.sum(w * dh * (sa - np.average(sa, weights=w)))) >= 0.0
        own = []
        if own_margin_m is not None:
            b = np.array([-a[1], a[0]])  # across the stair
            lat = np.array([np.percentile(xy[p] @ b, [2.0, 98.0]) for p in pieces])
            own = np.flatnonzero((ext[:, 0] - own_margin_m <= 0.0)
                                 & (ext[:, 1] + own_margin_m >= 0.0)
                                 & (lat[:, 0] - own_lateral_m <= 0.0)
                                 & (lat[:, 1] + own_lateral_m >= 0.0))
        if len(own) == 1:
            above, below = level_h > level_h[own[0]], level_h < level_h[own[0]]
            if above.any() != below.any():
                ascending = bool(above.any())
            keep = above if ascending else below
        elif stand_split and h0 is not None and ext[:, 0].min() <= 0.0 <= ext[:, 1].max():
            above, below = level_h > h0 + stand_tol_m, level_h < h0 - stand_tol_m
            if above.any() and below.any():
                keep = above if ascending else below
    if keep is None and ahead_only and cam_height_m is not None and h0 is not None:
        # the stand height is known (h0 is set unless stand_tol_m = 0): a step ahead of
        # the robot is above it (ascending) or below it (descending); a level on the other
        # side is something else
        ahead = level_h > h0 + stand_tol_m if ascending else level_h < h0 - stand_tol_m
        if not ahead.all():
            keep = ahead
    if keep is None and ascending and h0 is None:
        # nothing known of the ground: a step has its riser, or the ground seen past an
        # open riser, below it; the floor in front of a flight has nothing below it
        under = int((h_all < level_h[0] - 0.5 * MIN_RISE_M).sum())
        if under < min_points:
            keep = np.arange(len(pieces)) > 0
    if keep is not None:
        pieces, level_h = [p for p, k in zip(pieces, keep) if k], level_h[keep]
        if len(pieces) <= 1:
            return _one_or_none(labels, idx, pieces)
    order = np.arange(len(pieces)) if ascending else np.arange(len(pieces))[::-1]
    numbers, order = _on_grid(level_h, order)
    if order.size > 1 and max_run_m > 0:
        keep = _drop_far_ends(np.array([np.median(xy[pieces[j]], axis=0) for j in order]),
                              numbers, max_run_m)
        if not keep.all():
            numbers, order = _on_grid(level_h, order[keep])
    if order.size <= 1:
        return _one_or_none(labels, idx, [pieces[j] for j in order])
    for number, j in zip(numbers.astype(np.int64), order):
        labels[idx[pieces[j]]] = min(int(number), np.iinfo(np.int16).max)
    return labels


def _on_grid(level_h: np.ndarray, order: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(step numbers, level indices) of the levels `order` (in step order) that
    `rise.step_numbers` puts on the step grid; level_h (K,) m, all levels' heights."""
    numbers, _ = step_numbers(level_h[order])
    return numbers[numbers > 0], order[numbers > 0]


def _one_or_none(labels: np.ndarray, idx: np.ndarray, pieces: list[np.ndarray]) -> np.ndarray:
    """labels with the single remaining level (if any) numbered 1."""
    if pieces:
        labels[idx[pieces[0]]] = 1
    return labels
