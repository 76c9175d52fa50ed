"""Learning-free stair-tread segmentation: `segment_baseline(points) -> labels`.

A classical plane-segmentation baseline in the spirit of the paper's benchmark
(Westfechtel et al.: normals -> planes -> horizontal planes -> height order):

1. Normals: PCA of the k nearest neighbours (Open3D), oriented towards the camera.
2. Up axis: the caller's (an IMU's gravity-up, `up`), or estimated as the most populated
   camera-facing normal direction within 75 deg of the camera's -y (`estimate_up`), then
   refined to the least-squares normal shared by all horizontal planes found.
3. Horizontal planes: points whose normal is near up are clustered by height (1-D
   histogram peaks; or iterative Open3D RANSAC), one RANSAC + least-squares plane each.
4. Every point joins the plane it lies on (distance band scaled by the plane's noise,
   normal not vertical, inside the plane's horizontal footprint).
5. Which planes are steps, and their order (`_order`):
   * ascent axis f: the pooled minor horizontal axis of the tread-sized planes (a tread is
     wider than deep), signed away from the camera; each plane's extent along f is
     measured from the camera's foot point (robust 2-98 % quantiles).
   * a plane deeper than `max_tread_depth_m` is a floor or landing, never a step; a plane
     whose far edge lies within `under_camera_m` of the camera's foot is under the robot;
   * the stand surface (the floor for an ascending robot, the top landing for a descending
     one, the robot's own tread on the stair) is the floor/landing or under-the-robot plane
     nearest to the steps, in front of the first tread-sized plane; when none is seen the
     nearest tread-sized plane is step 1;
   * direction: up when the first step lies above the stand surface (else, without a
     stand surface, from the sign of height against distance along f);
   * rise r: the median consecutive height gap in [min_rise_m, max_rise_m]; walking away
     from the reference surface, each plane's step number grows by round(gap / r); planes
     off that grid (more than rise_frac_tol of a rise) are not steps (tables, boxes);
     floors/landings inside the flight (mid landings) use up a number but keep label 0,
     like the ground-truth labels do.

Limits: a floor seen only as a strip shallower
than max_tread_depth_m in front of the first riser, or a top landing cut to a tread-sized
strip by the image border or the depth range, is taken for a step; with neither the stand
surface nor step 1 in view the nearest visible tread is called step 1 (the truth may call
it 2); a lone horizontal plane with no second surface one rise away is not a staircase; the
ascent axis assumes the visible part of the treads is wider than deep; turning flights
(L-turns) are numbered by height, which holds as long as heights keep increasing.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .config import BaselineConfig, as_config
from .planes import (CAM_UP, Plane, assign_points, estimate_normals, estimate_up,
                     extract_planes, horizontal_basis, pooled_up, voxel_downsample)

__all__ = ["Surface", "BaselineResult", "segment_baseline", "segment_baseline_result"]

ROLES = ("step", "stand", "landing", "rejected")


@dataclass(frozen=True, eq=False)
class Surface:
    """One horizontal plane found in the cloud and what the segmenter made of it.

    role: "step" (label = step >= 1), "stand" (the surface the robot stands on), "landing"
      (a floor or landing that is not the stand surface; it may use up a step number,
      step >= 1, with label 0), or "rejected" (why in `why`).
    step: assigned step number (0 when none). height_m: plane centre along up, m (negative
    below the camera). normal: (3,) unit, up. center: (3,) m. num_points: points assigned.
    s_lo_m, s_hi_m: robust near/far extent along the ascent axis from the camera's foot
    point, m (NaN when no axis). depth_m = s_hi_m - s_lo_m.
    """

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
    rise_m: the rise used for numbering, or None. surfaces: every horizontal plane found,
    by increasing height. timing_s: wall time per stage and "total".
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

def _validate(points, up, rng) -> tuple[np.ndarray, np.ndarray | None, np.random.Generator]:
    try:
        pts = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"points must be a numeric (N, 3) array; got "
                         f"{type(points).__name__}: {exc}") from None
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must have shape (N, 3); got shape {pts.shape}")
    if pts.shape[0] == 0:
        raise ValueError("points must hold at least one point; got an empty cloud, shape "
                         f"{pts.shape}")
    bad = ~np.isfinite(pts).all(axis=1)
    if bad.any():
        rows = np.flatnonzero(bad)
        raise ValueError(f"points must be finite; got {rows.size} rows with NaN/inf "
                         f"(first at row {int(rows[0])}: {pts[rows[0]].tolist()})")
    u = None
    if up is not None:
        try:
            u = np.asarray(up, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"up must be a (3,) vector or None; got {up!r}") from None
        if u.shape != (3,):
            raise ValueError(f"up must have shape (3,); got shape {u.shape}")
        norm = float(np.linalg.norm(u))
        if not math.isfinite(norm) or norm < 1e-9:
            raise ValueError(f"up must be a finite non-zero 3-vector; got {u.tolist()}")
        u = u / norm
    if rng is None:
        rng = np.random.default_rng(0)
    elif not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator or None; got "
                         f"{type(rng).__name__}")
    return pts, u, rng


# ----------------------------------------------------------------------------- ordering

@dataclass
class _Desc:
    """Internal: a plane's footprint measures and verdict."""

    plane: Plane
    count: int
    minor_axis: np.ndarray | None = None  # (2,) horizontal minor axis (basis coordinates)
    minor_extent: float = math.nan
    elongation: float = math.nan          # major / minor robust extent
    s_lo: float = math.nan
    s_hi: float = math.nan
    s_mid: float = math.nan
    bottom: bool = False                  # reaches the bottom image border
    role: str = "rejected"
    step: int = 0
    why: str = ""

    @property
    def depth(self) -> float:
        return self.s_hi - self.s_lo

    @property
    def height(self) -> float:
        return self.plane.height_m


def _robust_range(x: np.ndarray) -> tuple[float, float]:
    lo, hi = np.quantile(x, [0.02, 0.98])
    return float(lo), float(hi)


def _ascent_axis(descs: list[_Desc], ab_all: list[np.ndarray],
                 cfg: BaselineConfig) -> np.ndarray | None:
    """(2,) horizontal ascent axis (basis coordinates), signed away from the camera's foot
    point, from the tread-sized planes' minor axes; None without a tread-sized plane.

    Each elongated tread-sized plane votes for its minor axis; the axis backed by the most
    planes (ties: more points) wins, so one wall top or rail (elongated along the ascent)
    cannot outvote several treads. The result is the minor eigenvector of the pooled
    scatter of the agreeing planes. Planes elongated across it are marked rejected.
    """
    tread_sized = [d for d in descs if d.minor_axis is not None
                   and d.minor_extent <= cfg.max_tread_depth_m]
    if not tread_sized:
        return None
    voters = [d for d in tread_sized if d.elongation >= cfg.min_elongation] or tread_sized
    cos_a = math.cos(math.radians(cfg.axis_agree_deg))
    best, best_key = None, (-1, -1)
    for d in voters:
        agree = [e for e in voters if abs(float(e.minor_axis @ d.minor_axis)) >= cos_a]
        key = (len(agree), sum(e.count for e in agree))
        if key > best_key:
            best, best_key = d, key
    agree = [e for e in voters if abs(float(e.minor_axis @ best.minor_axis)) >= cos_a]
    pooled = np.zeros((2, 2))
    toward = np.zeros(2)
    for d in agree:
        ab = ab_all[descs.index(d)]
        x = ab - ab.mean(axis=0)
        pooled += x.T @ x
        toward += ab.sum(axis=0)
    _, vecs = np.linalg.eigh(pooled)
    f2 = vecs[:, 0]
    if f2 @ toward < 0:
        f2 = -f2
    for d in tread_sized:
        if d.elongation >= cfg.min_elongation and abs(float(d.minor_axis @ f2)) < cos_a:
            d.why = "elongated along the ascent axis (wall top, rail, ...): not a tread"
            d.minor_extent = math.inf  # excluded from the step candidates below
    return f2


def _best_chain(cands: list[_Desc], tol: float) -> set[int]:
    """ids of the candidate steps forming the heaviest chain with strictly increasing step
    number and non-decreasing (within tol) distance along the ascent axis."""
    cands = sorted(cands, key=lambda d: (d.step, d.s_mid))
    n = len(cands)
    score = [float(d.count) for d in cands]
    prev = [-1] * n
    for i in range(n):
        for j in range(i):
            if cands[j].step < cands[i].step and cands[j].s_mid <= cands[i].s_mid + tol \
                    and score[j] + cands[i].count > score[i]:
                score[i], prev[i] = score[j] + cands[i].count, j
    if n == 0:
        return set()
    i = int(np.argmax(score))
    out = set()
    while i >= 0:
        out.add(id(cands[i]))
        i = prev[i]
    return out


def _stand_surface(live: list[_Desc], big: set, under: set, ab_all: list[np.ndarray],
                   descs: list[_Desc], f2: np.ndarray, cfg: BaselineConfig) -> _Desc | None:
    """The surface the robot stands on, or None when it is not in view.

    The robot stands at s = 0 on a surface that ends where the first step begins (the
    floor at riser 1, the top landing at its nosing, its own tread at the next riser or
    nosing). Candidates are the planes ahead of the camera's foot (median s >= 0), nearest
    first by their near edge; a candidate is the stand surface when
      * it extends towards the robot: a floor/landing (deeper than max_tread_depth_m),
        under the robot (far edge within under_camera_m), or cut by the bottom image border;
      * the nearest tread-sized plane beyond it (the would-be step 1) lies 1..2 rises
        (min_rise_m .. 2 max_rise_m) above or below it;
      * inside the stair's lateral corridor (the lateral span of the tread-sized planes) it
        ends where that step begins (within order_tol_m): this rejects the floor seen
        beside or below a stair the robot stands on, and the bottom floor of a descent;
      * a tread-sized candidate that is neither under the robot nor deeper (by order_tol_m)
        than the step beyond it may be a step cut by the image border: it is taken for
        step 1, not the stand surface (a shallow strip of a real stand surface is then
        mislabelled; see the limits in the module docstring).
    A big candidate that fails is skipped (e.g. the floor beside the stair); the first
    tread-sized candidate that fails ends the search (it is step 1).
    """
    perp = np.array([-f2[1], f2[0]])
    sized = [d for d in live if id(d) not in big]
    cands = sorted((d for d in live if d.s_mid >= 0), key=lambda d: d.s_lo)
    for c in cands:
        beyond = [d for d in sized if d is not c and id(d) not in under and d.s_mid > c.s_lo]
        if not beyond:
            return None
        nxt = min(beyond, key=lambda d: d.s_mid)
        is_big = id(c) in big
        ok = is_big or id(c) in under or c.bottom
        gap = abs(nxt.height - c.height)
        ok = ok and cfg.min_rise_m <= gap <= 2 * cfg.max_rise_m
        if ok:
            lat = [ab_all[descs.index(d)] @ perp for d in sized if d is not c]
            lo = min(float(np.quantile(x, 0.02)) for x in lat)
            hi = max(float(np.quantile(x, 0.98)) for x in lat)
            ab = ab_all[descs.index(c)]
            inside = ab[(ab @ perp >= lo) & (ab @ perp <= hi)]
            ok = inside.shape[0] >= max(3, cfg.min_plane_points // 2) and \
                float(np.quantile(inside @ f2, 0.98)) <= nxt.s_lo + cfg.order_tol_m
        if ok and not is_big and id(c) not in under:
            ok = c.depth > nxt.depth + cfg.order_tol_m
        if ok:
            return c
        if not is_big:
            return None
    return None


def _order(points: np.ndarray, owner: np.ndarray, planes: list[Plane], up: np.ndarray,
           cfg: BaselineConfig) -> tuple[list[_Desc], np.ndarray | None, str, float | None]:
    """Roles and step numbers of the planes (see the module docstring).
    Returns (descs, ascent_dir or None, direction, rise or None)."""
    basis = horizontal_basis(up)
    counts = np.bincount(owner[owner >= 0], minlength=len(planes))
    descs = [_Desc(p, int(c)) for p, c in zip(planes, counts)]
    members = [np.flatnonzero(owner == j) for j in range(len(planes))]
    ab_all = [points[m] @ basis.T for m in members]
    # the bottom image border: the steepest ray of the cloud (optical frame: y down, z fwd)
    z = np.maximum(points[:, 2], 1e-6)
    ray = np.arctan2(points[:, 1], z)
    bottom_ray = float(ray.max())
    margin = math.radians(cfg.border_margin_deg)

    live = []
    for d, ab, m in zip(descs, ab_all, members):
        if d.count < cfg.min_plane_points:
            d.why = f"{d.count} points < min_plane_points"
            continue
        x = ab - ab.mean(axis=0)
        _, vecs = np.linalg.eigh(x.T @ x)
        lo, hi = _robust_range(x @ vecs[:, 0])
        lo2, hi2 = _robust_range(x @ vecs[:, 1])
        d.minor_axis, d.minor_extent = vecs[:, 0], hi - lo
        d.elongation = (hi2 - lo2) / max(hi - lo, 1e-3)
        d.bottom = bool(ray[m].max() >= bottom_ray - margin)
        live.append(d)
    f2 = _ascent_axis(live, ab_all, cfg) if live else None
    if f2 is None:
        for d in live:
            d.why = "no tread-sized plane in the cloud"
        return descs, None, "unknown", None
    f3 = f2 @ basis
    for d in live:
        s = ab_all[descs.index(d)] @ f2
        d.s_lo, d.s_hi = _robust_range(s)
        d.s_mid = float(np.median(s))

    live = [d for d in live if math.isfinite(d.minor_extent)]  # wall tops etc. are out
    big = {id(d) for d in live if d.depth > cfg.max_tread_depth_m}
    under = {id(d) for d in live if d.s_hi < cfg.under_camera_m}
    sized = [d for d in live if id(d) not in big]  # tread-sized
    if not any(id(d) not in under for d in sized):
        for d in live:
            d.why = d.why or "no tread-sized plane ahead of the robot"
        return descs, f3, "unknown", None
    stand = _stand_surface(live, big, under, ab_all, descs, f2, cfg)
    ahead = [d for d in sized if d is not stand and id(d) not in under and d.s_mid >= 0]
    if stand is not None:
        ahead = [d for d in ahead if d.s_mid > stand.s_lo]
    if not ahead:
        for d in live:
            d.why = d.why or "no tread-sized plane ahead of the robot"
        return descs, f3, "unknown", None
    first = min(ahead, key=lambda d: d.s_mid)
    if stand is not None:
        sign = 1.0 if first.height > stand.height else -1.0
        ref, k_ref = stand, 0
        stand.role = "stand"
    elif len(ahead) >= 2:
        s = np.array([d.s_mid for d in ahead])
        h = np.array([d.height for d in ahead])
        sign = 1.0 if float((s - s.mean()) @ (h - h.mean())) >= 0 else -1.0
        ref, k_ref = first, 1
    else:
        first.why = "a lone tread-sized plane: no second surface to measure a rise from"
        return descs, f3, "unknown", None
    treads = [d for d in sized if d is not ref]

    seq = [d for d in live if d is not ref and d is not stand and (id(d) in big or d in treads)]
    for d in seq:
        d.why = d.why or "on the wrong side of the reference surface"
    seq = sorted((d for d in seq if sign * (d.height - ref.height) > 0),
                 key=lambda d: sign * (d.height - ref.height))
    heights = [sign * (d.height - ref.height) for d in seq]
    gaps = np.diff(np.r_[0.0, heights])
    ok = gaps[(gaps >= cfg.min_rise_m) & (gaps <= cfg.max_rise_m)]
    if ok.size == 0:
        for d in seq:
            d.why = (f"no height gap within [{cfg.min_rise_m}, {cfg.max_rise_m}] m: "
                     "not a staircase")
        if ref is not stand:
            ref.why = "no second surface one rise away: not a staircase"
        return descs, f3, "unknown", None
    rise = float(np.median(ok))

    if ref is not stand:
        ref.step = 1
    k_prev, u_prev = k_ref, 0.0
    for d, u in zip(seq, heights):
        q = (u - u_prev) / rise
        nk = int(round(q))
        if nk < 1:
            d.why = "less than a rise above the previous surface"
            continue
        if abs(q - nk) > cfg.rise_frac_tol:
            d.why = f"{q:.2f} rises from the previous surface: off the step grid"
            continue
        k_prev, u_prev = k_prev + nk, u
        d.step = k_prev
    cands = [d for d in [ref] + seq if d.step >= 1 and id(d) not in big]
    chain = _best_chain(cands, cfg.order_tol_m)
    for d in cands:
        if id(d) in chain:
            d.role, d.why = "step", ""
        else:
            d.step, d.why = 0, "out of order along the ascent axis (box, table, ...)"
    for d in seq:
        if id(d) in big and d.step >= 1:
            d.role, d.why = "landing", "floor/landing: deeper than max_tread_depth_m"
    direction = "up" if sign > 0 else "down"
    return descs, f3, direction, rise


# ----------------------------------------------------------------------------- entry points

def segment_baseline_result(points, *, up=None, cfg: BaselineConfig | None = None,
                            rng: np.random.Generator | None = None) -> BaselineResult:
    """`segment_baseline` with its intermediate results (planes, roles, up, timing).

    Same arguments as `segment_baseline`; returns a BaselineResult.
    """
    t0 = time.perf_counter()
    cfg = as_config(cfg)
    pts, up_given, rng = _validate(points, up, rng)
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
        u0, _ = estimate_up(normals, cfg, rng)
        source = "estimated"
        planes = extract_planes(work, normals, u0, cfg, rng)
        u = u0
        if planes:
            # refine: the normal all horizontal planes share, then extract again with it
            u = pooled_up(planes, u0)
            planes = extract_planes(work, normals, u, cfg, rng)
    timing["planes"] = time.perf_counter() - t

    t = time.perf_counter()
    owner = assign_points(work, normals, u, planes, cfg)
    timing["assign"] = time.perf_counter() - t

    t = time.perf_counter()
    descs, f3, direction, rise = _order(work, owner, planes, u, cfg)
    plane_label = np.array([d.step if d.role == "step" else 0 for d in descs] + [0],
                           dtype=np.int16)
    labels = plane_label[owner]  # owner -1 -> the trailing 0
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
        role=d.role, step=d.step, height_m=d.plane.height_m, normal=d.plane.normal.copy(),
        center=d.plane.center.copy(), num_points=d.count, s_lo_m=d.s_lo, s_hi_m=d.s_hi,
        depth_m=d.depth, why=d.why) for d in descs)
    timing["total"] = time.perf_counter() - t0
    return BaselineResult(labels=labels.astype(np.int16), up=np.asarray(u, dtype=np.float64),
                          up_source=source, ascent_dir=f3, direction=direction,
                          rise_m=rise, surfaces=surfaces, timing_s=timing)


def segment_baseline(points, *, up=None, cfg: BaselineConfig | None = None,
                     rng: np.random.Generator | None = None) -> np.ndarray:
    """Label stair treads in a point cloud without learning.

    points: (N, 3) float, metres, camera optical frame by default (x right, y down,
      z forward; the sensor at the origin). With `up` given any frame works whose origin is
      the sensor (the origin defines "nearest" and the camera's foot point).
    up: optional (3,) gravity-up vector in the points' frame (e.g. an IMU's; samples store
      `up_cam`). None: estimated from the cloud (the dominant camera-facing normal within
      `cfg.up_prior_deg` of -y, refined by the horizontal planes).
    cfg: BaselineConfig (None: defaults) or a mapping of its fields.
    rng: Generator for the random choices (RANSAC samples, up candidates); None uses
      np.random.default_rng(0), so results are reproducible without touching global state.

    Returns (N,) int16 labels: 0 = non-step (floor, landings, risers, walls, clutter),
    k >= 1 = step order, 1 = the nearest step the robot would step onto, for ascending and
    descending stairs alike; the convention `simstairs.modeling.model_stairs` consumes.
    A cloud without stairs gives all zeros. Raises ValueError (naming the argument) for
    points that are not a non-empty finite (N, 3) array, a bad `up`, `cfg` or `rng`.
    The method and its limits: see the module docstring.
    """
    return segment_baseline_result(points, up=up, cfg=cfg, rng=rng).labels
