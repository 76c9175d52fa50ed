"""Which horizontal surfaces are steps, and their order from the robot.

Input: the points assigned to each horizontal plane (`planes.assign_points`). Each plane is
split into horizontally connected components ("surfaces": a tread and a box top at the same
height are two surfaces of one height level). Output: a role and a step number per surface.

Rules (frames: the camera optical frame, up given; s = horizontal coordinate along the
ascent axis measured from the camera's foot point, robust 2-98 % quantile extents):

* Ascent axis f: each elongated tread-sized surface (minor horizontal extent at most
  max_tread_depth_m, major/minor >= min_elongation) votes for its minor axis (a tread is
  wider than deep); the axis with the most votes (ties: most points) wins, refined as the
  minor eigenvector of the agreeing surfaces' pooled scatter and signed away from the
  camera. Elongated surfaces across it (wall tops, rails) are rejected.
* A surface deeper than max_tread_depth_m along f is a floor or landing; so is every
  surface of its height level. A surface whose far edge is within under_camera_m of the
  camera's foot is under the robot.
* Stand surface (the floor of an ascent, the top landing of a descent, the robot's own
  tread on the stair): see `_stand_surface`. It is step 0.
* Direction: up when the first step (the nearest tread-sized surface ahead) is above the
  stand surface; without a stand surface the nearest one is step 1 and the direction is
  the sign of height against s over the tread-sized surfaces.
* Rise r: median of the consecutive level gaps (walking away from the reference in the
  direction) inside [min_rise_m, max_rise_m]; none: no staircase. Each level's step number
  grows by round(gap / r) from the previous accepted level; levels more than rise_frac_tol
  of a rise off that grid, or less than a rise above the previous, are not steps. Floor /
  landing levels use up their number (the truth labels skip mid landings the same way)
  but are labelled 0.
* Steps must recede from the camera as their number grows: the heaviest chain (by points)
  of candidates with increasing number and non-decreasing s (within order_tol_m) is kept,
  plus same-level surfaces overlapping a kept one along s; the rest (boxes, tables) are
  rejected.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .config import BaselineConfig
from .planes import Plane, horizontal_basis

__all__ = ["SurfaceDesc", "split_components", "order_surfaces"]


@dataclass(eq=False)
class SurfaceDesc:
    """A connected horizontal surface and what the ordering made of it (mutable, internal).

    plane: the height level's plane; level: its index. idx: (M,) point indices. ab: (M, 2)
    horizontal coordinates (rows of `horizontal_basis(up)`), m. role: "step", "stand",
    "landing" or "rejected"; step: number (0 none); why: reason for the role.
    """

    plane: Plane
    level: int
    idx: np.ndarray
    ab: np.ndarray
    minor_axis: np.ndarray | None = None
    minor_extent: float = math.nan
    elongation: float = math.nan
    s_lo: float = math.nan
    s_hi: float = math.nan
    s_mid: float = math.nan
    bottom: bool = False
    big: bool = False
    level_big: bool = False
    under: bool = False
    role: str = "rejected"
    step: int = 0
    why: str = ""
    extra: dict = field(default_factory=dict)

    @property
    def count(self) -> int:
        return int(self.idx.size)

    @property
    def depth(self) -> float:
        return self.s_hi - self.s_lo

    @property
    def height(self) -> float:
        return self.plane.height_m


def _robust_range(x: np.ndarray) -> tuple[float, float]:
    lo, hi = np.quantile(x, [0.02, 0.98])
    return float(lo), float(hi)


def image_down(points: np.ndarray, up: np.ndarray) -> np.ndarray | None:
    """Unit (2,) image direction of "down" (-up projected on the image plane, in x / z,
    y / z coordinates) when `points` look like a camera optical frame (sensor at the
    origin, z the optical axis): at least 95 % of the points in front (z > 0) and up not
    along z (a camera pitched by less than ~64 deg). None otherwise (e.g. a z-up map), in
    which case the image-based cues are not used."""
    if np.count_nonzero(points[:, 2] > 1e-3) < 0.95 * points.shape[0]:
        return None
    d = -up[:2]
    n = float(np.linalg.norm(d))
    if abs(float(up[2])) > 0.9 or n < 1e-6:
        return None
    return d / n


def split_components(points: np.ndarray, owner: np.ndarray, planes: list[Plane],
                     up: np.ndarray, cfg: BaselineConfig) -> list[SurfaceDesc]:
    """Split each plane's points (owner == j) into connected surfaces.

    In a camera frame (`image_down`) connectivity is taken in the image (the tangent plane
    x / z, y / z), where a frame's points are evenly dense at any range: cells of
    component_cell_rad. In any other frame, on a horizontal grid of component_cell_m.
    Points are grouped into 8-connected components of occupied cells. Components of at
    least min_plane_points points become surfaces; a smaller fragment joins the nearest one
    when it comes within 3 cells of it, otherwise its points stay unlabelled. A level made
    of fragments only (a sparse, partly occluded far tread) is one surface. Returns the
    surfaces, ordered by level, then size.
    """
    from scipy import ndimage

    basis = horizontal_basis(up)
    out: list[SurfaceDesc] = []
    order = np.argsort(owner, kind="stable")
    levels, starts, counts = np.unique(owner[order], return_index=True, return_counts=True)
    if image_down(points, up) is not None:
        cell = cfg.component_cell_rad
        plane_xy = points[:, :2] / np.maximum(points[:, 2:3], 1e-6)
    else:
        cell = cfg.component_cell_m
        plane_xy = points @ basis.T
    for j, start, cnt in zip(levels.tolist(), starts.tolist(), counts.tolist()):
        if j < 0 or cnt < cfg.min_plane_points:
            continue
        idx = order[start:start + cnt]
        ij = np.floor(plane_xy[idx] / cell).astype(np.int64)
        ij -= ij.min(axis=0)
        grid = np.zeros(tuple(ij.max(axis=0) + 1), dtype=bool)
        grid[ij[:, 0], ij[:, 1]] = True
        comp, n = ndimage.label(grid, structure=np.ones((3, 3), dtype=bool))
        lab = comp[ij[:, 0], ij[:, 1]]
        sizes = np.bincount(lab, minlength=n + 1)
        large = np.array([c for c in np.argsort(-sizes, kind="stable")
                          if c > 0 and sizes[c] >= cfg.min_plane_points], dtype=np.int64)
        if large.size == 0:  # only fragments (a sparse, partly occluded far tread): whole
            out.append(SurfaceDesc(plane=planes[j], level=j, idx=idx,
                                   ab=points[idx] @ basis.T))
            continue
        target = np.full(n + 1, -1, dtype=np.int64)
        target[large] = large
        small = np.setdiff1d(np.arange(1, n + 1), large)
        if small.size:
            # distance (in cells) from each fragment's cells to the nearest large-component
            # cell, via a distance transform of the large components' mask
            mask = np.isin(comp, large)
            dist, (ii, jj) = ndimage.distance_transform_edt(~mask, return_indices=True)
            for c in small.tolist():
                sel = lab == c
                ci, cj = ij[sel, 0], ij[sel, 1]
                k = int(np.argmin(dist[ci, cj]))
                if dist[ci[k], cj[k]] <= 3.0:
                    target[c] = comp[ii[ci[k], cj[k]], jj[ci[k], cj[k]]]
        joined = target[lab]
        for c in large.tolist():
            sel = np.flatnonzero(joined == c)
            out.append(SurfaceDesc(plane=planes[j], level=j, idx=idx[sel],
                                   ab=points[idx[sel]] @ basis.T))
    return out


def _ascent_axis(descs: list[SurfaceDesc], cfg: BaselineConfig) -> np.ndarray | None:
    """(2,) ascent axis in basis coordinates (see the module docstring), or None."""
    tread_sized = [d for d in descs if d.minor_extent <= cfg.max_tread_depth_m]
    if not tread_sized:
        return None
    voters = [d for d in tread_sized if d.elongation >= cfg.min_elongation] or tread_sized
    cos_a = math.cos(math.radians(cfg.axis_agree_deg))
    best, best_key = voters[0], (-1, -1)
    for d in voters:
        agree = [e for e in voters if abs(float(e.minor_axis @ d.minor_axis)) >= cos_a]
        key = (len(agree), sum(e.count for e in agree))
        if key > best_key:
            best, best_key = d, key
    agree = [e for e in voters if abs(float(e.minor_axis @ best.minor_axis)) >= cos_a]
    pooled = np.zeros((2, 2))
    toward = np.zeros(2)
    for d in agree:
        x = d.ab - d.ab.mean(axis=0)
        pooled += x.T @ x
        toward += d.ab.sum(axis=0)
    _, vecs = np.linalg.eigh(pooled)
    f2 = vecs[:, 0]
    if f2 @ toward < 0:
        f2 = -f2
    for d in tread_sized:
        if d.elongation >= cfg.min_elongation and abs(float(d.minor_axis @ f2)) < cos_a:
            d.why = "elongated along the ascent axis (wall top, rail, ...): not a tread"
            d.minor_extent = math.inf
    return f2


def _stand_surface(live: list[SurfaceDesc], f2: np.ndarray,
                   cfg: BaselineConfig) -> SurfaceDesc | None:
    """The surface the robot stands on, or None when it is not in view.

    The robot stands at s = 0 on a surface that reaches the first step (the floor reaches
    riser 1, the top landing its nosing, the robot's own tread the next riser or nosing).
    Candidates: surfaces ahead of the camera's foot (median s >= 0), nearest near edge
    first. A candidate is the stand surface when
      * it extends towards the robot: a floor/landing level, under the robot, or cut by
        the bottom image border;
      * the nearest tread-sized surface beyond it (the would-be step 1) is 1-2 rises
        (min_rise_m .. 2 max_rise_m) above or below it;
      * inside the stair's lateral corridor (the lateral span of the tread-sized surfaces
        ahead) it has points in front of that step (at least min_plane_points / 2): this
        rejects the floor seen beside or below a stair the robot stands on, and the floor
        at the bottom of a descent (hidden under the stair in front of the first step);
      * a tread-sized candidate neither under the robot nor part of a floor/landing level
        must be deeper (by order_tol_m) than the step beyond it: otherwise it may be a step
        cut by the image border and is taken for step 1.
    A floor/landing candidate that fails is skipped (the floor beside the stair); the first
    other candidate that fails ends the search (it is step 1).
    """
    perp = np.array([-f2[1], f2[0]])
    sized = [d for d in live if not d.big and not d.level_big and not d.under]
    for c in sorted((d for d in live if d.s_mid >= 0), key=lambda d: d.s_lo):
        beyond = [d for d in sized if d.level != c.level and d.s_mid > c.s_lo]
        if not beyond:
            return None
        nxt = min(beyond, key=lambda d: d.s_mid)
        floorish = c.big or c.level_big
        ok = (floorish or c.under or c.bottom) and \
            cfg.min_rise_m <= abs(nxt.height - c.height) <= 2 * cfg.max_rise_m
        if ok:
            cl, cs = c.ab @ perp, c.ab @ f2
            front = np.zeros(cl.size, dtype=bool)
            for d in beyond:  # in front of some tread-sized surface, inside its lateral span
                x = d.ab @ perp
                front |= (cl >= np.quantile(x, 0.02)) & (cl <= np.quantile(x, 0.98)) & \
                    (cs <= d.s_lo + cfg.order_tol_m)
            ok = int(front.sum()) >= max(3, cfg.min_plane_points // 2)
        if ok and not floorish and not c.under:
            ok = c.depth > nxt.depth + cfg.order_tol_m
        if ok:
            return c
        if not floorish:
            return None
    return None


def _best_chain(cands: list[SurfaceDesc], tol: float) -> set[int]:
    """ids of the candidates forming the heaviest chain (by points) with strictly
    increasing step number and non-decreasing s_mid (within tol)."""
    cands = sorted(cands, key=lambda d: (d.step, d.s_mid))
    n = len(cands)
    if n == 0:
        return set()
    score = [float(d.count) for d in cands]
    prev = [-1] * n
    for i in range(n):
        for j in range(i):
            if cands[j].step < cands[i].step and cands[j].s_mid <= cands[i].s_mid + tol \
                    and score[j] + cands[i].count > score[i]:
                score[i], prev[i] = score[j] + cands[i].count, j
    i = int(np.argmax(score))
    out = set()
    while i >= 0:
        out.add(id(cands[i]))
        i = prev[i]
    return out


def _reject(descs, why: str) -> None:
    for d in descs:
        if d.role == "rejected":
            d.why = d.why or why


def order_surfaces(points: np.ndarray, descs: list[SurfaceDesc], up: np.ndarray,
                   cfg: BaselineConfig) -> tuple[np.ndarray | None, str, float | None]:
    """Set role / step / why of every surface in `descs` (see the module docstring).

    points: (N, 3); in a camera optical frame (`image_down`) the bottom image border is
    the cloud's steepest ray, otherwise the border cue is off. Returns (ascent_dir (3,) or None, direction "up" / "down" / "unknown",
    rise_m or None).
    """
    basis = horizontal_basis(up)
    down = image_down(points, up)
    if down is not None:  # the bottom image border: the cloud's steepest ray
        ray = np.arctan((points[:, :2] / np.maximum(points[:, 2:3], 1e-6)) @ down)
        bottom_ray = float(ray.max())
    margin = math.radians(cfg.border_margin_deg)
    for d in descs:
        x = d.ab - d.ab.mean(axis=0)
        _, vecs = np.linalg.eigh(x.T @ x)
        lo, hi = _robust_range(x @ vecs[:, 0])
        lo2, hi2 = _robust_range(x @ vecs[:, 1])
        d.minor_axis, d.minor_extent = vecs[:, 0], hi - lo
        d.elongation = (hi2 - lo2) / max(hi - lo, 1e-3)
        d.bottom = down is not None and bool(ray[d.idx].max() >= bottom_ray - margin)
    f2 = _ascent_axis(descs, cfg) if descs else None
    if f2 is None:
        _reject(descs, "no tread-sized surface in the cloud")
        return None, "unknown", None
    f3 = f2 @ basis
    for d in descs:
        s = d.ab @ f2
        d.s_lo, d.s_hi = _robust_range(s)
        d.s_mid = float(np.median(s))
        d.big = d.depth > cfg.max_tread_depth_m
        d.under = d.s_hi < cfg.under_camera_m
    big_levels = {d.level for d in descs if d.big}
    for d in descs:
        d.level_big = d.level in big_levels
    live = [d for d in descs if math.isfinite(d.minor_extent)]

    stand = _stand_surface(live, f2, cfg)
    ahead = [d for d in live if not d.big and not d.level_big and not d.under
             and d.s_mid >= 0 and (stand is None or d.level != stand.level)]
    if not ahead:
        _reject(descs, "no tread-sized surface ahead of the robot")
        return f3, "unknown", None
    first = min(ahead, key=lambda d: d.s_mid)
    if stand is not None:
        sign = 1.0 if first.height > stand.height else -1.0
        ref_level, k_ref, h_ref = stand.level, 0, stand.height
        for d in live:
            if d.level == stand.level:
                d.role, d.why = "stand", "the surface the robot stands on"
    elif len({d.level for d in ahead}) >= 2:
        s = np.array([d.s_mid for d in ahead])
        h = np.array([d.height for d in ahead])
        sign = 1.0 if float((s - s.mean()) @ (h - h.mean())) >= 0 else -1.0
        ref_level, k_ref, h_ref = first.level, 1, first.height
    else:
        _reject(descs, "a lone tread-sized level: no second surface to measure a rise from")
        return f3, "unknown", None

    # height levels away from the reference, in the walking direction
    lv_height = {d.level: sign * (d.height - h_ref) for d in live}
    others = sorted((lv for lv, u in lv_height.items() if lv != ref_level and u > 0),
                    key=lambda lv: lv_height[lv])
    us = [lv_height[lv] for lv in others]
    gaps = np.diff(np.r_[0.0, us])
    ok = gaps[(gaps >= cfg.min_rise_m) & (gaps <= cfg.max_rise_m)]
    if ok.size == 0:
        for d in live:
            d.role = "rejected" if d.role != "stand" else d.role
        _reject(descs, f"no height gap within [{cfg.min_rise_m}, {cfg.max_rise_m}] m: "
                       "not a staircase")
        return f3, "unknown", None
    rise = float(np.median(ok))
    # whole rises from the reference: k = k_ref + round(u / rise), the rise refitted by
    # least squares over the accepted levels (so it fits the whole flight, not one gap)
    u_arr = np.array(us)
    for _ in range(2):
        n_r = np.round(u_arr / rise)
        on = (n_r >= 1) & (np.abs(u_arr / rise - n_r) <= cfg.rise_frac_tol)
        if not on.any():
            break
        rise = float(u_arr[on] @ n_r[on] / (n_r[on] @ n_r[on]))
    n_r = np.round(u_arr / rise)
    step_of = {ref_level: k_ref}
    why_level: dict[int, str] = {}
    for lv, u, nr in zip(others, us, n_r.tolist()):
        q = u / rise
        if nr < 1:
            why_level[lv] = "less than a rise from the reference surface"
        elif abs(q - nr) > cfg.rise_frac_tol:
            why_level[lv] = f"{q:.2f} rises from the reference surface: off the step grid"
        else:
            step_of[lv] = k_ref + int(nr)

    cands = []
    for d in live:
        if d.role == "stand":
            continue
        if d.level not in step_of:
            d.why = why_level.get(d.level, "on the wrong side of the reference surface")
            continue
        d.step = step_of[d.level]
        if d.level_big:
            d.role, d.why = "landing", "floor/landing level (deeper than max_tread_depth_m)"
        elif d.under:
            d.step, d.why = 0, "under the robot"
        else:
            cands.append(d)
    chain = _best_chain(cands, cfg.order_tol_m)
    kept = [d for d in cands if id(d) in chain]
    for d in cands:
        sibling = any(e.level == d.level and e.s_lo - cfg.order_tol_m <= d.s_mid
                      <= e.s_hi + cfg.order_tol_m for e in kept)
        if id(d) in chain or sibling:
            d.role, d.why = "step", ""
        else:
            d.step, d.why = 0, "out of order along the ascent axis (box, table, ...)"
    _reject(descs, "not a step")
    return f3, ("up" if sign > 0 else "down"), rise
