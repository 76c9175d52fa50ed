"""Which horizontal surfaces are steps, and their order from the robot.

Input: the points assigned to each horizontal plane (`baselines.planes.assign_points`), split into
connected components (`split_components`). `order_surfaces` merges the components of one
plane that cover the same stretch of the ascent axis into surfaces (a tread cut by rails
or posts is one surface; a box top at a tread's height elsewhere is another surface of the
same height level) and gives every surface a role and a step number.

Rules (frames: the camera optical frame, up given; s = horizontal coordinate along the
ascent axis measured from the camera's foot point, robust 2-98 % quantile extents):

* Ascent axis f: each elongated tread-sized surface (minor horizontal extent at most
  StairPriors.tread_depth_max_m, major/minor >= MIN_ELONGATION) votes for its minor axis (a tread is
  wider than deep); the axis with the most votes (ties: most points) wins, refined as the
  minor eigenvector of the agreeing surfaces' pooled scatter and signed away from the
  camera. Narrow surfaces (at most MAX_WALL_TOP_M wide, at least 1.5 times that long)
  elongated across it (wall tops, rails) are rejected; in a camera frame so is any
  surface above the camera (an underside seen through open risers).
* A surface deeper than StairPriors.tread_depth_max_m along f is a floor or landing; so is every
  surface of its height level. A surface whose far edge is within UNDER_CAMERA_M of the
  camera's foot is under the robot.
* Stand surface (the floor of an ascent, the top landing of a descent, the robot's own
  tread on the stair): see `_stand_surface`. It is step 0. With the camera's height known
  (`cam_height_m`, leg kinematics), when `_stand_surface` finds none, or a tread-sized one
  a rise or more (StairPriors.rise_m[0]) off the robot's level (step 1 cut by the image
  border), the surfaces within CAM_HEIGHT_TOL_M of that level are the stand surface, and
  with none in view the steps are numbered from that level (step 0, out of view).
* Direction: up when the first step (the nearest tread-sized surface ahead) is above the
  stand surface; without a stand surface the nearest one is step 1 and the direction is
  the order of height along s over the tread-sized surfaces (Kendall's tau, pairs weighted by
  their points).
* Rise r: the rise in StairPriors.rise_m that puts the most height levels (signed
  along the direction, from the reference) on a grid of whole rises with the fewest empty
  slots (`rise.rise_on_grid`); none: no staircase. A level u above the reference is round(u / r)
  steps from it; levels more than `RISE_FRAC_TOL` of a rise off the grid, or less than half
  a rise away, are not steps. Floor / landing levels use up
  their number (the truth labels skip mid landings the same way) but are labelled 0.
* Steps must recede from the camera as their number grows, by at most StairPriors.tread_depth_max_m
  a step (unless a landing lies between): the heaviest chain (by points) of candidates
  with increasing number and s so ordered (within ORDER_TOL_M) is kept,
  plus same-level surfaces overlapping a kept one along s; the rest (boxes, tables) are
  rejected.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from simstairs.geometry import PRIORS
from simstairs.geometry.footprint import horizontal_basis

from .rise import CAM_HEIGHT_TOL_M, RISE_FRAC_TOL, rise_on_grid

if TYPE_CHECKING:
    from simstairs.baselines.planes import Plane

__all__ = ["SurfaceDesc", "image_down", "split_components", "order_surfaces", "ORDER_TOL_M"]

# The stage's internal numbers, each in one place.
# A plane's points are split into surfaces connected in the image: cells of COMPONENT_CELL_RAD
# in the tangent plane (x / z, y / z; 0.03 is about 13 px of a D455 at 848 px), so a box top
# at a tread's height is a surface of its own while a tread stays whole at any range; the
# same on a horizontal grid of COMPONENT_CELL_M (m) for clouds not in a camera optical frame.
COMPONENT_CELL_RAD = 0.03
COMPONENT_CELL_M = 0.1
# a surface whose far edge lies less than this ahead of the camera's foot along the ascent
# axis is under the robot (the surface it stands on), m
UNDER_CAMERA_M = 0.25
# a surface reaches the bottom image border when its steepest ray is within this of the
# cloud's steepest ray ("down" being -up projected on the image; optical frames only), deg
BORDER_MARGIN_DEG = 2.0
# a tread-sized surface votes for the ascent axis (its horizontal minor axis) only when its
# major extent is at least this times its minor extent
MIN_ELONGATION = 1.5
# minor axes within this agree, deg; an elongated surface at most MAX_WALL_TOP_M wide and at
# least 1.5 MAX_WALL_TOP_M long whose minor axis is further than this from the ascent axis
# (a wall top, rail or stringer top along the stair) is not a step (walls are ~0.1 m thick)
AXIS_AGREE_DEG = 30.0
MAX_WALL_TOP_M = 0.2
# steps recede from the camera along the ascent axis as their number grows, give or take
# this much (m; the heaviest such chain is kept)
ORDER_TOL_M = 0.1


@dataclass(eq=False)
class SurfaceDesc:
    """A connected horizontal surface and what the ordering made of it (mutable, internal).

    plane: the height level's plane; level: its index. idx: (M,) point indices. ab: (M, 2)
    horizontal coordinates (rows of `horizontal_basis(up)`), m. Footprint measures (m):
    minor_axis (2,) / minor_extent / elongation of the horizontal footprint; s_lo, s_hi,
    s_mid: robust near / far edge and median along the ascent axis from the camera's foot.
    Flags: bottom (reaches the bottom image border), across (wall top / rail / underside:
    out), big (deeper than StairPriors.tread_depth_max_m), level_big (some surface of its level is),
    under (under the robot). role: "step", "stand", "landing" or "rejected"; step: number
    (0 none); why: reason for the role.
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
    across: bool = False                  # elongated across the ascent axis: not a tread
    big: bool = False
    level_big: bool = False
    under: bool = False
    role: str = "rejected"
    step: int = 0
    why: str = ""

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
                     up: np.ndarray, min_points: int) -> list[SurfaceDesc]:
    """Split each plane's points (owner == j) into connected components, of any size.

    In a camera frame (`image_down`) connectivity is taken in the image (the tangent plane
    x / z, y / z), where a frame's points are evenly dense at any range: cells of
    COMPONENT_CELL_RAD. In any other frame, on a horizontal grid of COMPONENT_CELL_M.
    Points are grouped into 8-connected components of occupied cells; levels with fewer
    than min_points points are left out. `order_surfaces` later merges components
    of one level that cover the same stretch of the ascent axis (a tread cut into pieces
    by rails, posts or noise) and drops what stays small.
    """
    from scipy import ndimage

    basis = horizontal_basis(up)
    out: list[SurfaceDesc] = []
    order = np.argsort(owner, kind="stable")
    levels, starts, counts = np.unique(owner[order], return_index=True, return_counts=True)
    if image_down(points, up) is not None:
        cell = COMPONENT_CELL_RAD
        # points (nearly) beside or behind the sensor are clipped to the image's rim
        plane_xy = np.clip(points[:, :2] / np.maximum(points[:, 2:3], 1e-6), -5.0, 5.0)
    else:
        cell = COMPONENT_CELL_M
        plane_xy = points @ basis.T
    for j, start, cnt in zip(levels.tolist(), starts.tolist(), counts.tolist()):
        if j < 0 or cnt < min_points:
            continue
        idx = order[start:start + cnt]
        span = np.ptp(plane_xy[idx], axis=0)
        c = max(cell, float(np.sqrt(span[0] * span[1] / 4e6)))  # at most ~4M grid cells
        ij = np.floor(plane_xy[idx] / c).astype(np.int64)
        ij -= ij.min(axis=0)
        grid = np.zeros(tuple(ij.max(axis=0) + 1), dtype=bool)
        grid[ij[:, 0], ij[:, 1]] = True
        comp, _ = ndimage.label(grid, structure=np.ones((3, 3), dtype=bool))
        lab = comp[ij[:, 0], ij[:, 1]]
        srt = np.argsort(lab, kind="stable")
        _, cstart, ccount = np.unique(lab[srt], return_index=True, return_counts=True)
        for c0, cn in sorted(zip(cstart.tolist(), ccount.tolist()), key=lambda t: -t[1]):
            sel = idx[srt[c0:c0 + cn]]
            out.append(SurfaceDesc(plane=planes[j], level=j, idx=sel, ab=points[sel] @ basis.T))
    return out


def _measure(d: SurfaceDesc, f2: np.ndarray | None) -> None:
    """Footprint measures of d (minor axis, extents; along f2 when given)."""
    x = d.ab - d.ab.mean(axis=0)
    _, vecs = np.linalg.eigh(x.T @ x)
    lo, hi = _robust_range(x @ vecs[:, 0])
    lo2, hi2 = _robust_range(x @ vecs[:, 1])
    d.minor_axis, d.minor_extent = vecs[:, 0], hi - lo
    d.elongation = (hi2 - lo2) / max(hi - lo, 1e-3)
    if f2 is not None:
        s = d.ab @ f2
        d.s_lo, d.s_hi = _robust_range(s)
        d.s_mid = float(np.median(s))
        d.big = d.depth > PRIORS.tread_depth_max_m
        d.under = d.s_hi < UNDER_CAMERA_M


def _merge_along_axis(comps: list[SurfaceDesc], f2: np.ndarray,
                      min_points: int) -> list[SurfaceDesc]:
    """Merge the components of each level whose stretches along the ascent axis overlap
    (within ORDER_TOL_M): pieces of one tread, or of one floor, become one surface; a box
    top at a tread's height elsewhere along the axis stays apart. Surfaces with fewer
    than min_points points are dropped."""
    out = []
    by_level: dict[int, list[SurfaceDesc]] = {}
    for d in comps:
        by_level.setdefault(d.level, []).append(d)
    for level, ds in by_level.items():
        spans = []
        for d in ds:
            s = d.ab @ f2
            lo, hi = (float(s.min()), float(s.max())) if d.count < 10 else _robust_range(s)
            spans.append((lo, hi, d))
        spans.sort(key=lambda t: t[0])
        groups: list[list] = []
        for lo, hi, d in spans:
            if groups and lo <= groups[-1][1] + ORDER_TOL_M:
                groups[-1][1] = max(groups[-1][1], hi)
                groups[-1][2].append(d)
            else:
                groups.append([lo, hi, [d]])
        for _, _, members in groups:
            n = sum(m.count for m in members)
            if n < min_points:
                continue
            idx = np.concatenate([m.idx for m in members])
            ab = np.concatenate([m.ab for m in members])
            out.append(SurfaceDesc(plane=members[0].plane, level=level, idx=idx, ab=ab))
    return out


def _ascent_axis(descs: list[SurfaceDesc]) -> np.ndarray | None:
    """(2,) ascent axis in basis coordinates (see the module docstring), or None."""
    tread_sized = [d for d in descs if d.minor_extent <= PRIORS.tread_depth_max_m
                   and not d.across]
    if not tread_sized:
        return None
    voters = [d for d in tread_sized if d.elongation >= MIN_ELONGATION] or tread_sized
    cos_a = math.cos(math.radians(AXIS_AGREE_DEG))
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
        if d.elongation >= MIN_ELONGATION and abs(float(d.minor_axis @ f2)) < cos_a \
                and d.minor_extent <= MAX_WALL_TOP_M \
                and d.elongation * d.minor_extent >= 1.5 * MAX_WALL_TOP_M:
            d.why = "elongated along the ascent axis (wall top, rail, ...): not a tread"
            d.across = True
    return f2


def _stand_surface(live: list[SurfaceDesc], f2: np.ndarray, min_points: int
                   ) -> tuple[SurfaceDesc | None, SurfaceDesc | None]:
    """(the surface the robot stands on, step 1), or (None, None) when it is not in view.

    The robot stands at s = 0 on a surface that reaches the first step (the floor reaches
    riser 1, the top landing its nosing, the robot's own tread the next riser or nosing).
    Candidates: surfaces not behind the camera's foot (far edge s >= 0, median s >=
    -UNDER_CAMERA_M / 2: the tread behind an on-stair robot is out), nearest near edge
    first. A candidate is the stand surface when
      * it extends towards the robot: a floor/landing level, under the robot, or cut by
        the bottom image border;
      * a tread-sized surface beyond it lies 1-2 rises (StairPriors.rise_m[0] .. 2 x its [1]) above
        or below it; the nearest such is the would-be step 1 (a wall top or rail a metre
        above is not);
      * inside the stair's lateral corridor (the lateral span of the tread-sized surfaces
        ahead) it has points in front of that step (at least min_points / 2): this
        rejects the floor seen beside or below a stair the robot stands on, and the floor
        at the bottom of a descent (hidden under the stair in front of the first step);
      * a tread-sized candidate neither under the robot nor part of a floor/landing level
        (so: cut by the image border) may be step 1 with the robot's own tread out of view.
        It is the stand surface when it is deeper (by ORDER_TOL_M) than the step beyond,
        or when it ends further ahead than a step 1 could: the camera of a robot standing
        on a tread is above about the tread's middle, so step 1 ends within 1.5 goings
        (+ ORDER_TOL_M) of the camera's foot (going = far edge to far edge of the two).
        Otherwise, and always when a floor/landing one rise further on the robot's side
        reaches as near (the robot's level, seen beside the stair), it is step 1.
    A floor/landing candidate that fails is skipped (the floor beside the stair); the first
    other candidate that fails ends the search (it is step 1).
    """
    perp = np.array([-f2[1], f2[0]])
    sized = [d for d in live if not d.big and not d.level_big and not d.under]
    near = [d for d in live if d.s_hi >= 0 and d.s_mid >= -0.5 * UNDER_CAMERA_M]
    for c in sorted(near, key=lambda d: d.s_lo):
        floorish = c.big or c.level_big
        beyond = [d for d in sized if d.level != c.level and d.s_mid > c.s_lo]
        if not beyond:
            return None, None
        step1 = [d for d in beyond
                 if PRIORS.rise_m[0] <= abs(d.height - c.height) <= 2 * PRIORS.rise_m[1]]
        if not step1:  # nothing one or two rises away: not the stand surface
            if floorish:
                continue
            return None, None
        nxt = min(step1, key=lambda d: d.s_mid)
        ok = floorish or c.under or c.bottom
        if ok:
            cl, cs = c.ab @ perp, c.ab @ f2
            front = np.zeros(cl.size, dtype=bool)
            for d in beyond:  # in front of some tread-sized surface, inside its lateral span
                x = d.ab @ perp
                front |= (cl >= np.quantile(x, 0.02)) & (cl <= np.quantile(x, 0.98)) & \
                    (cs <= d.s_lo + ORDER_TOL_M)
            ok = int(front.sum()) >= max(3, min_points // 2)
        if ok and not floorish and not c.under:
            going = nxt.s_hi - c.s_hi  # far edge to far edge: one going either way
            side = np.sign(c.height - nxt.height)  # where the robot's level would be
            # a floor/landing one rise further on the robot's side whose near edge is where
            # the same image border would cut it (the border ray reaches a surface deeper
            # below the camera further out: s scales with the depth below the camera)
            below = any(d.big and d.level != c.level
                        and PRIORS.rise_m[0] <= side * (d.height - c.height) <= PRIORS.rise_m[1]
                        and d.s_lo <= c.s_lo * d.height / min(c.height, -1e-3)
                        + ORDER_TOL_M for d in live)
            ok = not below and (c.depth > nxt.depth + ORDER_TOL_M
                                or c.s_hi > 1.5 * going + ORDER_TOL_M)
        if ok:
            return c, nxt
        if not floorish:
            return None, None
    return None, None


def _best_chain(cands: list[SurfaceDesc], landings: list[float]) -> set[int]:
    """ids of the candidates forming the heaviest chain (by points) with strictly
    increasing step number and s_mid growing by 0 .. StairPriors.tread_depth_max_m per step (within
    ORDER_TOL_M; no upper bound across a landing: `landings` are their heights)."""
    cands = sorted(cands, key=lambda d: (d.step, d.s_mid))
    n = len(cands)
    if n == 0:
        return set()
    tol = ORDER_TOL_M

    def linked(a: SurfaceDesc, b: SurfaceDesc) -> bool:
        if a.step >= b.step or a.s_mid > b.s_mid + tol:
            return False
        lo, hi = sorted((a.height, b.height))
        if any(lo < h < hi for h in landings):
            return True
        return b.s_mid - a.s_mid <= (b.step - a.step) * PRIORS.tread_depth_max_m + tol

    score = [float(d.count) for d in cands]
    prev = [-1] * n
    for i in range(n):
        for j in range(i):
            if score[j] + cands[i].count > score[i] and linked(cands[j], cands[i]):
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


def order_surfaces(points: np.ndarray, comps: list[SurfaceDesc], up: np.ndarray,
                   min_points: int, cam_height_m: float | None = None
                   ) -> tuple[list[SurfaceDesc], np.ndarray | None, str, float | None]:
    """Merge the components (`split_components`) into surfaces and set the role / step /
    why of each (see the module docstring).

    points: (N, 3); in a camera optical frame (`image_down`) the bottom image border is
    the cloud's steepest ray, otherwise the border cue is off. cam_height_m: the camera's
    height (m) above the surface the robot stands on (leg kinematics; the camera at the
    origin), or None: it finds or corrects the stand surface (module docstring). Returns
    (surfaces, ascent_dir (3,) or None, direction "up" / "down" / "unknown", rise_m or None).
    """
    basis = horizontal_basis(up)
    large = [d for d in comps if d.count >= min_points]
    for d in large:
        _measure(d, None)
    f2 = _ascent_axis(large) if large else None
    if f2 is None:
        _reject(large, "no tread-sized surface in the cloud")
        return large, None, "unknown", None
    descs = _merge_along_axis(comps, f2, min_points)
    for d in descs:
        _measure(d, f2)
    f2 = _ascent_axis(descs)  # again on whole surfaces; marks wall tops
    if f2 is None:
        _reject(descs, "no tread-sized surface in the cloud")
        return descs, None, "unknown", None
    f3 = f2 @ basis
    down = image_down(points, up)
    margin = math.radians(BORDER_MARGIN_DEG)
    if down is not None:
        # the bottom image border: the image edge (+-x or +-y of the image plane) nearest
        # to "down" (with roll, the y edge of a level camera), at the cloud's extreme ray
        axis = int(np.argmax(np.abs(down)))
        sgn = 1.0 if down[axis] > 0 else -1.0
        ray = np.arctan(sgn * points[:, axis] / np.maximum(points[:, 2], 1e-6))
        bottom_ray = float(ray.max())
    for d in descs:
        _measure(d, f2)
        d.bottom = down is not None and bool(ray[d.idx].max() >= bottom_ray - margin)
    big_levels = {d.level for d in descs if d.big}
    for d in descs:
        d.level_big = d.level in big_levels
    if down is not None:  # camera frame: the camera is at height 0
        for d in descs:
            if d.height >= 0:
                d.across = True  # not a candidate for anything
                d.why = "above the camera: the underside of a surface (open risers)"
    live = [d for d in descs if not d.across]

    stand, step1 = _stand_surface(live, f2, min_points)
    if cam_height_m is not None and (
            stand is None or (not (stand.big or stand.level_big)
                              and abs(stand.height + cam_height_m) >= PRIORS.rise_m[0])):
        # none found, or a tread-sized one a rise or more off the robot's level: step 1,
        # cut by the image border
        at = [d for d in live if abs(d.height + cam_height_m) <= CAM_HEIGHT_TOL_M]
        stand = min(at, key=lambda d: d.s_lo) if at else None
        step1 = None
    ahead = [d for d in live if not d.big and not d.level_big and not d.under
             and d.s_mid >= 0 and (stand is None or d.level != stand.level)]
    if not ahead:
        _reject(descs, "no tread-sized surface ahead of the robot")
        return descs, f3, "unknown", None
    first = step1 if step1 is not None else min(ahead, key=lambda d: d.s_mid)
    if stand is None and cam_height_m is not None:
        # the robot's level is known (leg kinematics), out of view
        sign = 1.0 if first.height > -cam_height_m else -1.0
        ref_level, k_ref, h_ref = None, 0, -float(cam_height_m)
    elif stand is not None:
        sign = 1.0 if first.height > stand.height else -1.0
        ref_level, k_ref, h_ref = stand.level, 0, stand.height
        for d in live:
            if d.level == stand.level:
                d.role, d.why = "stand", "the surface the robot stands on"
    elif len({d.level for d in ahead}) >= 2:
        # the order of heights along s, each pair of surfaces weighted by their points
        # (Kendall's tau): one stray surface cannot turn it, as it can a covariance
        s = np.array([d.s_mid for d in ahead])
        h = np.array([d.height for d in ahead])
        w = np.array([d.count for d in ahead], dtype=np.float64)
        concord = np.sign(s[:, None] - s[None, :]) * np.sign(h[:, None] - h[None, :])
        sign = 1.0 if float(w @ concord @ w) >= 0 else -1.0
        ref_level, k_ref, h_ref = first.level, 1, first.height
    else:
        _reject(descs, "a lone tread-sized level: no second surface to measure a rise from")
        return descs, f3, "unknown", None

    # height levels away from the reference, in the walking direction
    lv_height = {d.level: sign * (d.height - h_ref) for d in live}
    others = sorted((lv for lv, u in lv_height.items() if lv != ref_level and u > 0),
                    key=lambda lv: lv_height[lv])
    us = [lv_height[lv] for lv in others]
    rise = rise_on_grid(np.array(us))
    if rise is None:
        for d in live:
            d.role = "rejected" if d.role != "stand" else d.role
        _reject(descs, f"no height gap within [{PRIORS.rise_m[0]}, {PRIORS.rise_m[1]}] m: "
                       "not a staircase")
        return descs, f3, "unknown", None
    u_arr = np.array(us)
    n_r = np.round(u_arr / rise)
    step_of = {ref_level: k_ref}
    why_level: dict[int, str] = {}
    for lv, u, nr in zip(others, us, n_r.tolist()):
        q = u / rise
        if nr < 1:
            why_level[lv] = "less than a rise from the reference surface"
        elif abs(q - nr) > RISE_FRAC_TOL:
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
            d.role = "landing"
            d.why = "floor/landing level (deeper than StairPriors.tread_depth_max_m)"
        elif d.under:
            d.step, d.why = 0, "under the robot"
        else:
            cands.append(d)
    chain = _best_chain(cands, [d.height for d in live if d.level_big])
    kept = [d for d in cands if id(d) in chain]
    for d in cands:
        sibling = any(e.level == d.level and e.s_lo - ORDER_TOL_M <= d.s_mid
                      <= e.s_hi + ORDER_TOL_M for e in kept)
        if id(d) in chain or sibling:
            d.role, d.why = "step", ""
        else:
            d.step, d.why = 0, "out of order along the ascent axis (box, table, ...)"
    _reject(descs, "not a step")
    return descs, f3, ("up" if sign > 0 else "down"), rise
