"""Stair modeling from labelled points: `model_stairs` -> `StairModel` (design §6).

The core, in order:
  validate -> group by label (tiny groups dropped) -> RANSAC + least-squares plane per group
  (in a camera frame, a plane facing the camera from below the horizon is a riser under the
  tread's label: refitted on the rest or dropped; two height clusters split; a piece deeper
  than any tread is a floor or landing) -> the stair's up (the treads' pooled normal,
  checked against an IMU's up or from the cloud alone against the floor or landing) and
  ascent axis (a riser, the nosing edges, the treads' shape, the centres' line) -> the
  measurement correction R (Eq. 7) -> pieces off the stair's up refitted to their level ->
  the listed refinements (`refine`: completion, growing) -> corrected centres R c (Eq. 8)
  -> the global staircase fit (`lattice`: h, d and each tread's integer) -> the paper's
  per-pair Eq. 5/6 and the edge method's values beside it.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

import numpy as np

from simstairs.geometry import PRIORS
from simstairs.geometry.footprint import cell_labels, horizontal, minor_extent
from simstairs.geometry.quantile import median, percentile
from simstairs.geometry.vec import cross3
from simstairs.validation import check_cam_height, unit_vector

from .config import ModelingConfig, as_config
from .correction import (CAM_UP, EDGE_BIN_M, RiserFit, at_border, centre_forward,
                         edge_forward, find_riser, frame_from_up_forward, image_border,
                         minimal_rotation, nosing_line, shape_forward, stair_up,
                         tread_forward)
from .completion import missing_treads
from .grouping import group_by_label, split_by_height
from .growing import grow_treads
from .lattice import TOL_FRAC as LATTICE_TOL_FRAC, LatticeFit, fit_lattice
from .params import step_parameters
from .flight import FlightShape, flight_shape, straight_runs
from .planes import PlaneFit, disparity_normal, fit_plane, refit_plane
from .refine import build_refinements

__all__ = ["Tread", "StairModel", "model_stairs"]

RISER_SPREAD_M = 0.04  # a riser's points (a vertical face) spread along the flight within this


def _frozen(a) -> np.ndarray:
    arr = np.array(a, dtype=np.float64)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Tread:
    """One modelled tread, in the input frame of `model_stairs`.

    index: step order: the global fit's integer (offset so that the first kept tread keeps
      its label's number), else the label shifted by the split pieces and completion.
      label: the input label the tread's points carried; 0 for a tread found by the
      `complete` refinement.
    center: (3,) m, mean of the plane inliers and the grown points (the `grow` refinement),
      projected onto the tread's own plane.
    normal: (3,) unit, oriented up: the stair's up axis (StairModel.up; the treads of a
    flight are parallel, and a far tread's own fit tilts with the depth noise), or
    fit_normal without a correction. fit_normal: (3,) unit, the
    tread's own plane fit, oriented up. offset: plane normal . p + offset = 0 (m), through
    the centre. num_points: points in the group; num_inliers, inlier_ratio = num_inliers /
    num_points. plane_rms_m: RMS inlier distance to the plane (its own fit).
    extent_m: (2,) m, extent of the inliers and grown points along the corrected forward (z) and
      lateral (x) axes. num_grown: label-0 points the tread grew over (they count in neither
      num_points nor num_inliers).
    """

    index: int
    label: int
    center: np.ndarray
    normal: np.ndarray
    offset: float
    num_points: int
    num_inliers: int
    inlier_ratio: float
    plane_rms_m: float
    extent_m: np.ndarray
    fit_normal: np.ndarray
    num_grown: int = 0


@dataclass(frozen=True, eq=False)
class StairModel:
    """Result of `model_stairs`. Vectors are in the input frame unless named corrected.

    num_treads, treads: ordered by index (nearest step first).
    step_height_m, step_depth_m: overall rise (positive magnitude) and going, m; None when
      undefined (fewer than two treads): the global fit's (`fit`, ModelingConfig.estimator
      "lattice") or the median of the paper's pair values ("paper").
    step_height_se_m, step_depth_se_m: the global fit's standard errors (m) or None.
    step_heights_m, step_depths_m: the paper's Eq. 6 / Eq. 5 per consecutive pair `pairs`
      (p, n) of centres, divided by n - p; heights are signed along `direction` (positive
      when the pair agrees with the overall direction). step_depths_edge_m: the same pairs'
      nosing-edge distance per step (the edge method).
    fit: the LatticeFit (integers, rejected treads, the depth cue), or None ("paper").
    flight: the FlightShape (`simstairs.modeling.flight`): "straight", "turning" (an L- or
      U-turn in view; on a U-turn step_depth_m is the mean of its straight flights' goings,
      `flight.flight_goings_m`) or "curved" (a spiral: step_depth_m is then the going along
      the walkline halfway between the treads' ends), or None without a model.
    direction: "up" (step 2 above step 1), "down", or "unknown" (fewer than two treads).
    correction_method: what was applied: "tread_riser", "tread" (tread normal only),
      "pca", "gravity", "none", or "identity" (nothing to correct from).
    R: (3, 3) rotation, P_correct = R P; rows are the corrected x (right), y (down), z
      (forward: step 1 towards step 2, horizontal) axes in the input frame.
    up: (3,) the up axis the measurement used (= -R[1]).
    riser_normal: (3,) normal of the riser used for the correction, or None.
    centers_corrected: (K, 3) R @ centre for each tread.
    navigation: ((centre, normal), ...) per tread, the paper's navigation list.
    timing_s: wall time per stage (validate, grouping, plane_fit, correction, each listed
      refinement by name, params, total).
    reason: empty when h and d are defined, else why not. notes: non-fatal remarks.
    """

    num_treads: int
    treads: tuple[Tread, ...]
    step_height_m: float | None
    step_depth_m: float | None
    step_heights_m: tuple[float, ...]
    step_depths_m: tuple[float, ...]
    pairs: tuple[tuple[int, int], ...]
    direction: str
    correction_method: str
    R: np.ndarray
    up: np.ndarray
    riser_normal: np.ndarray | None
    centers_corrected: np.ndarray
    navigation: tuple[tuple[np.ndarray, np.ndarray], ...]
    timing_s: dict[str, float] = field(default_factory=dict)
    reason: str = ""
    notes: tuple[str, ...] = ()
    step_depths_edge_m: tuple[float, ...] = ()
    step_height_se_m: float | None = None
    step_depth_se_m: float | None = None
    fit: LatticeFit | None = None
    flight: FlightShape | None = None

    def to_json_dict(self) -> dict:
        """Plain-JSON view (lists, floats, None where undefined; never NaN)."""
        return {
            "num_treads": self.num_treads,
            "step_height_m": _num(self.step_height_m),
            "step_depth_m": _num(self.step_depth_m),
            "step_heights_m": [_num(v) for v in self.step_heights_m],
            "step_depths_m": [_num(v) for v in self.step_depths_m],
            "step_depths_edge_m": [_num(v) for v in self.step_depths_edge_m],
            "step_height_se_m": _num(self.step_height_se_m),
            "step_depth_se_m": _num(self.step_depth_se_m),
            "fit": None if self.fit is None else self.fit.to_json_dict(),
            "flight": None if self.flight is None else self.flight.to_json_dict(),
            "pairs": [list(p) for p in self.pairs],
            "direction": self.direction,
            "treads": [
                {
                    "index": t.index,
                    "label": t.label,
                    "center": _vec(t.center),
                    "normal": _vec(t.normal),
                    "fit_normal": _vec(t.fit_normal),
                    "offset": _num(t.offset),
                    "num_points": t.num_points,
                    "num_inliers": t.num_inliers,
                    "inlier_ratio": _num(t.inlier_ratio),
                    "plane_rms_m": _num(t.plane_rms_m),
                    "extent_m": _vec(t.extent_m),
                    "num_grown": t.num_grown,
                }
                for t in self.treads
            ],
            "correction": {
                "method": self.correction_method,
                "R": [_vec(row) for row in self.R],
                "up": _vec(self.up),
                "riser_normal": None if self.riser_normal is None else _vec(self.riser_normal),
            },
            "timing_s": {k: _num(v) for k, v in self.timing_s.items()},
            "reason": self.reason,
            "notes": list(self.notes),
        }


def _num(v) -> float | None:
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def _vec(v) -> list:
    return [_num(x) for x in np.asarray(v).tolist()]


# ----------------------------------------------------------------------------- validation

def _validate(points, labels, up):
    """Return (points (N, 3) float64, labels (N,) int64, up (3,) unit or None).
    Raises ValueError naming the argument and what was received."""
    try:
        pts = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"points must be a numeric (N, 3) array; got "
                         f"{type(points).__name__}: {exc}") from None
    if pts.size == 0 and pts.ndim in (1, 2) and (pts.ndim == 1 or pts.shape[1] in (0, 3)):
        pts = pts.reshape(0, 3)  # an empty cloud is valid input: handled as "empty cloud"
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must have shape (N, 3); got shape {pts.shape}")
    bad = ~np.isfinite(pts)
    if bad.any():
        rows = np.flatnonzero(bad.any(axis=1))
        raise ValueError(f"points must be finite; got {rows.size} rows with NaN/inf "
                         f"(first at row {int(rows[0])}: {pts[rows[0]].tolist()})")

    lab = np.asarray(labels)
    if lab.ndim != 1:
        raise ValueError(f"labels must have shape (N,); got shape {lab.shape}")
    if lab.shape[0] != pts.shape[0]:
        raise ValueError(f"labels must have one entry per point: points has {pts.shape[0]} rows, "
                         f"labels has shape {lab.shape}")
    if lab.dtype.kind == "b" or lab.dtype.kind not in "iuf":
        raise ValueError(f"labels must be integers; got dtype {lab.dtype}")
    if lab.dtype.kind == "f":
        # Text loaders return floats; accept them only when every value is a whole number.
        frac = ~np.isfinite(lab) | (lab != np.round(lab))
        if frac.any():
            i = int(np.flatnonzero(frac)[0])
            raise ValueError(f"labels must be integers; got non-integer value "
                             f"{lab[i].item()!r} at index {i}")
    if lab.size and lab.min() < 0:
        i = int(np.argmin(lab))
        raise ValueError(f"labels must be >= 0; got {lab[i].item()!r} at index {i}")
    lab = lab.astype(np.int64)

    u = unit_vector(up, "up")
    return pts, lab, u


# ----------------------------------------------------------------------------- modeling

@dataclass(frozen=True, eq=False)
class _Piece:
    """Internal: one tread candidate after fitting (global point indices)."""

    label: int
    index: int
    idx: np.ndarray       # (M,) indices into the cloud of the candidate's points
    fit: PlaneFit         # fitted on points[idx]; fit.inliers index into idx
    normal: np.ndarray    # oriented up
    offset: float


def _orient(fit: PlaneFit, up_ref: np.ndarray) -> tuple[np.ndarray, float]:
    if fit.normal @ up_ref < 0:
        return -fit.normal, -fit.offset
    return fit.normal, fit.offset


def _fit(points: np.ndarray, cfg: ModelingConfig, rng: np.random.Generator) -> PlaneFit | None:
    return fit_plane(points, dist_m=cfg.plane_dist_m, iters=cfg.ransac_iters, rng=rng,
                     method=cfg.plane_method, space=cfg.plane_space)


def _facing_up(fit: PlaneFit) -> float:
    """Camera-frame plane: the -y component of its unit normal on the side facing the
    camera (at the origin). A tread's top is always seen from above, so that normal is the
    stair's up, which a camera pitched down by less than 90 deg sees with a positive -y
    component (cos of the pitch); a riser facing the camera points below the optical
    horizon (-sin of the pitch) for any downward pitch."""
    n = fit.normal if fit.normal @ fit.center < 0 else -fit.normal
    return float(n @ CAM_UP)


FLOOR_MIN_EXTENT_M = 0.3  # narrower level strips (a stringer's top) do not fix the up
FLOOR_SIGMA_DEG = 0.3  # a wide floor or landing's normal, fitted on thousands of points
FACING_UP_MIN = 0.1    # a plane facing up less than this may be a riser: refit the rest
FACING_DOWN_MAX = -0.1  # one facing this far below the horizon is one: no tread


def _fit_groups(pts, groups, up_ref, cfg, rng, notes, camera_frame=False) -> list[_Piece]:
    """Plane per label group (camera frames: a plane not seen from above is a riser under
    the tread's label, refitted on the rest of the group); split groups with several height
    clusters; renumber."""
    fitted = []  # (label, idx, fit, normal, offset, pieces or None)
    for label, gidx in groups:
        gp = pts[gidx]
        fit = _fit(gp, cfg, rng)
        if fit is not None and camera_frame and _facing_up(fit) < FACING_UP_MIN:
            rest = np.setdiff1d(np.arange(gidx.size), fit.inliers)
            refit = _fit(gp[rest], cfg, rng) if rest.size >= cfg.min_points else None
            if refit is not None and _facing_up(refit) >= FACING_UP_MIN:
                notes.append(f"label {label}: its best plane faces the camera sideways (a "
                             f"riser): refitted on its other {rest.size} points")
                gidx, gp, fit = gidx[rest], gp[rest], refit
            elif _facing_up(fit) < FACING_DOWN_MAX:
                notes.append(f"label {label}: dropped: its plane faces the camera from below "
                             f"the horizon (a riser) and no other plane of it is seen from "
                             f"above")
                continue
        if fit is None:
            notes.append(f"label {label}: plane fit failed")
            continue
        normal, offset = _orient(fit, up_ref)
        heights = (gp - fit.center) @ normal
        parts = split_by_height(heights, cfg.split_gap_m, cfg.min_points)
        pieces = None
        if len(parts) > 1:
            pieces = []
            for part in parts:  # ordered by increasing height along this group's normal
                pf = _fit(gp[part], cfg, rng)
                if pf is not None and camera_frame and _facing_up(pf) < FACING_UP_MIN:
                    # what is left of a riser under the label (the rule above, per piece)
                    notes.append(f"label {label}: a piece of {part.size} points left out: "
                                 f"its plane is not seen from above (a riser)")
                elif pf is not None:
                    pn, po = _orient(pf, up_ref)
                    pieces.append((gidx[part], pf, pn, po))
            if len(pieces) < 2:
                pieces = None
            else:
                notes.append(f"label {label}: split into {len(pieces)} treads")
        fitted.append((label, gidx, fit, normal, offset, pieces))

    out: list[_Piece] = []
    shift = 0
    for label, gidx, fit, normal, offset, pieces in fitted:
        if pieces is None:
            out.append(_Piece(label, label + shift, gidx, fit, normal, offset))
            continue
        # Order the pieces like the steps: from the other groups, does height grow with label?
        others = [(lb, f.center) for lb, _, f, _, _, p in fitted if lb != label and p is None]
        if others:
            lbs = np.array([lb for lb, _ in others] + [label], dtype=np.float64)
            hs = np.array([c @ normal for _, c in others] + [pts[gidx].mean(axis=0) @ normal])
            slope = float((lbs - lbs.mean()) @ (hs - hs.mean()))
            ordered = pieces if slope >= 0 else pieces[::-1]
        else:  # nothing to compare with: nearest to the origin (the camera) first
            ordered = sorted(pieces, key=lambda p: float(np.linalg.norm(p[1].center)))
        for j, (pidx, pf, pn, po) in enumerate(ordered):
            out.append(_Piece(label, label + shift + j, pidx, pf, pn, po))
        shift += len(ordered) - 1
    # a surface deeper than any tread, in its own plane, is a floor or a landing
    kept = []
    for p in out:
        depth = minor_extent(pts[p.idx[p.fit.inliers]], p.normal)
        if depth > PRIORS.tread_depth_max_m:
            notes.append(f"label {p.label}: a surface {depth:.2f} m deep (more than a tread's "
                         f"{PRIORS.tread_depth_max_m} m): a floor or landing, left out")
        else:
            kept.append(p)
    # renumber: a piece left out gives back the number its split took
    out, shift = [], 0
    for label in dict.fromkeys(p.label for p in kept):
        mine = [p for p in kept if p.label == label]
        out += [dataclasses.replace(p, index=label + shift + j) for j, p in enumerate(mine)]
        shift += len(mine) - 1
    return out


def _level_refits(pts, pieces, u, cfg, notes) -> list[_Piece]:
    """Pieces whose plane is further than normal_consensus_deg from the stair's up `u` (a
    riser or a wall under the tread's label won the RANSAC) refitted to their densest level
    along u: the points within 2 plane_dist_m of the mode of their heights (1 cm bins), by
    least squares; kept when that plane agrees with u."""
    cos_max = np.cos(np.radians(cfg.normal_consensus_deg))
    out = []
    for p in pieces:
        if abs(p.normal @ u) >= cos_max:
            out.append(p)
            continue
        gp = pts[p.idx]
        h = gp @ u
        lo = float(h.min())
        counts = np.bincount(((h - lo) / 0.01).astype(np.int64))
        mode = lo + (np.argmax(np.convolve(counts, np.ones(3), mode="same")) + 0.5) * 0.01
        seed = np.flatnonzero(np.abs(h - mode) <= 2 * cfg.plane_dist_m)
        fit = refit_plane(gp, seed, cfg.plane_dist_m)
        if fit is None or fit.num_inliers < cfg.min_points or abs(fit.normal @ u) < cos_max:
            out.append(p)
            continue
        normal, offset = _orient(fit, u)
        notes.append(f"label {p.label}: its plane was {np.degrees(np.arccos(min(1.0, abs(p.normal @ u)))):.0f} deg "
                     f"off the stair's up: refitted to its level")
        out.append(dataclasses.replace(p, fit=fit, normal=normal, offset=offset))
    return out


def _free(n: int, pieces: list[_Piece]) -> np.ndarray:
    """(n,) bool: the points of no tread piece."""
    return _free_of(n, [p.idx for p in pieces])


def _complete(pts, pieces, inlier_pts, R, cfg, rc, rng, notes, cam_height_m) -> list[_Piece]:
    """pieces plus the missing treads `missing_treads` finds (label 0), renumbered so that
    a tread found before step 1 is step 1; in index order."""
    free = _free(pts.shape[0], pieces)
    lat = np.concatenate([ip @ R[0] for ip in inlier_pts])
    lo, hi = percentile(lat, [5.0, 95.0])
    margin = rc.lateral_margin_m
    found = missing_treads(pts, free, R, np.array([p.fit.center for p in pieces]),
                           np.array([p.index for p in pieces]), (lo - margin, hi + margin),
                           band_frac=rc.band_frac, band_max_m=rc.band_max_m,
                           min_points=cfg.min_points, cell_m=rc.cell_m,
                           min_depth_frac=rc.min_depth_frac,
                           max_surface_m=PRIORS.tread_depth_max_m,
                           front_m=rc.front_m, front_frac=rc.front_frac,
                           stand_height_m=None if cam_height_m is None else -cam_height_m)
    added = []
    for k, idx in found:
        fit = _fit(pts[idx], cfg, rng)
        if fit is None:
            continue
        normal, offset = _orient(fit, -R[1])
        added.append(_Piece(0, k, idx, fit, normal, offset))
    if not added:
        return pieces
    notes.append(f"completion: treads {[p.index for p in added]} found where the flight "
                 f"puts them (before renumbering)")
    out = sorted(list(pieces) + added, key=lambda p: p.index)
    shift = 1 - out[0].index
    if shift > 0:
        out = [dataclasses.replace(p, index=p.index + shift) for p in out]
    return out


def _no_model(reason: str, up_ref: np.ndarray, timing: dict, t0: float,
              notes: list[str], treads: tuple[Tread, ...] = (),
              R: np.ndarray | None = None, method: str = "identity") -> StairModel:
    R = np.eye(3) if R is None else R
    timing["total"] = time.perf_counter() - t0
    centers = np.array([t.center for t in treads]).reshape(-1, 3)
    return StairModel(
        num_treads=len(treads), treads=treads, step_height_m=None, step_depth_m=None,
        step_heights_m=(), step_depths_m=(), pairs=(), direction="unknown",
        correction_method=method, R=_frozen(R),
        up=_frozen(-R[1] if method != "identity" else up_ref), riser_normal=None,
        centers_corrected=_frozen(centers @ R.T),
        navigation=tuple((t.center, t.normal) for t in treads),
        timing_s=timing, reason=reason, notes=tuple(notes))


def model_stairs(points, labels, *, up=None, cfg: ModelingConfig | None = None,
                 rng: np.random.Generator | None = None,
                 camera_frame: bool | None = None,
                 cam_height_m: float | None = None) -> StairModel:
    """Model a staircase from labelled points.

    points: (N, 3) float, metres. By default the camera optical frame (x right, y down,
      z forward); any frame works when `up` is given.
    labels: (N,) int >= 0: 0 = non-step, k >= 1 = step order (1 = nearest step). Float
      arrays holding whole numbers are accepted (text loaders).
    up: optional (3,) up vector in the points' frame (e.g. gravity-up from an IMU; (0, 0, 1)
      for a z-up world cloud). It orients plane normals (dot(normal, up) > 0) and is the
      vertical axis of correction "gravity". When None, (0, -1, 0) (camera up in the optical
      frame) orients the normals: right for any camera pitched less than 90 deg. Orienting by
      an up axis rather than towards the camera keeps the result independent of the origin.
    cfg: ModelingConfig (None: defaults) or a mapping of its fields.
    rng: Generator for RANSAC sampling; None uses np.random.default_rng(0) so results are
      reproducible (no global random state is touched).
    camera_frame: the points are in the depth camera's optical frame (origin at the camera,
      z = depth), as our samples and depth images are; None: True when `up` is None (the
      frame the docstring assumes then), else False. With cfg.plane_space "auto" it picks
      the disparity plane fit (True) or the euclidean one.

    cam_height_m: the camera's height (m, > 0) above the surface the robot stands on (leg
      kinematics), or None; used with camera_frame (the camera at the origin) by tread
      completion to look for a step 1 the labels missed (`completion`).

    Returns a StairModel (see its docstring). Bad data that still allows an answer (empty
    cloud, no step labels, a single tread) gives a model with `reason` set and h, d None;
    malformed input raises ValueError naming the argument.
    """
    t0 = time.perf_counter()
    cfg = as_config(cfg)
    pts, lab, up_given = _validate(points, labels, up)
    if cfg.correction == "gravity" and up_given is None:
        raise ValueError("up must be given when cfg.correction == 'gravity'; got None")
    if rng is None:
        rng = np.random.default_rng(0)
    elif not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator or None; got {type(rng).__name__}")
    up_ref = CAM_UP if up_given is None else up_given
    notes: list[str] = []
    if camera_frame is not None and not isinstance(camera_frame, (bool, np.bool_)):
        raise ValueError(f"camera_frame must be True, False or None; got {camera_frame!r}")
    if camera_frame is None:
        camera_frame = up_given is None
    check_cam_height(cam_height_m)
    space = cfg.plane_space
    if space == "auto":
        space = "disparity" if camera_frame else "euclidean"
        if camera_frame and pts.shape[0] and not (pts[:, 2] > 0).all():
            space = "euclidean"  # no depth camera returns points at z <= 0
            notes.append("plane_space auto: points with z <= 0, so not a depth camera's "
                         "frame: euclidean plane fits")
    if space == "disparity":
        if not camera_frame:
            raise ValueError("cfg.plane_space 'disparity' needs camera-frame points; got "
                             "camera_frame=False")
        if pts.shape[0] and not (pts[:, 2] > 0).all():
            i = int(np.argmin(pts[:, 2]))
            raise ValueError(f"points must have z > 0 (depth) in the camera frame for "
                             f"plane_space 'disparity'; got z = {pts[i, 2]!r} at row {i}")
    if space != cfg.plane_space:
        cfg = dataclasses.replace(cfg, plane_space=space)
    timing = {"validate": time.perf_counter() - t0}

    if pts.shape[0] == 0:
        return _no_model("empty cloud", up_ref, timing, t0, notes)
    t = time.perf_counter()
    groups, dropped = group_by_label(lab, cfg.min_points)
    timing["grouping"] = time.perf_counter() - t
    if dropped:
        notes.append(f"labels {dropped} dropped: fewer than {cfg.min_points} points")
    if not groups:
        reason = ("no step labels" if not dropped
                  else f"no step label has >= {cfg.min_points} points")
        return _no_model(reason, up_ref, timing, t0, notes)

    t = time.perf_counter()
    pieces = _fit_groups(pts, groups, up_ref, cfg, rng, notes,
                         camera_frame and bool((pts[:, 2] > 0).all()))
    timing["plane_fit"] = time.perf_counter() - t
    if not pieces:
        return _no_model("plane fit failed for every tread group", up_ref, timing, t0, notes)

    t = time.perf_counter()
    border = image_border(pts) if camera_frame and (pts[:, 2] > 0).all() else None
    centres = np.array([p.fit.center for p in pieces])
    normals = np.array([p.normal for p in pieces])
    indices = np.array([p.index for p in pieces], dtype=np.int64)
    inlier_pts = [pts[p.idx[p.fit.inliers]] for p in pieces]
    # disparity fits: the up axis is fitted in disparity on each tread's core points
    up_sets = ([pts[p.idx[p.fit.core_inliers]] for p in pieces]
               if cfg.plane_space == "disparity" else None)
    scatters = np.array([p.fit.scatter for p in pieces])
    before = list(notes)
    R, method, riser = _correction(pts, lab, centres, normals, indices, inlier_pts, scatters,
                                   up_sets, up_given, cfg, rng, notes, border)
    timing["correction"] = time.perf_counter() - t
    args = (pts, lab, pieces, indices, up_ref, cfg, rng, camera_frame, cam_height_m, border,
            timing, t0)
    model = _from_correction(*args, R, method, riser, list(notes))
    use_floor = True
    if any("the floor's normal is used" in n for n in notes):
        # the floor overrode the treads' up: keep it only if its lattice holds as many
        # treads as the treads' own up gives (a plane taken for the floor wrongly tilts
        # every height off the lattice)
        alt_notes = list(before)
        R2, method2, riser2 = _correction(pts, lab, centres, normals, indices, inlier_pts,
                                          scatters, up_sets, up_given, cfg, rng,
                                          alt_notes, border, use_floor=False)
        alt = _from_correction(*args, R2, method2, riser2, alt_notes + [
            "the floor's normal was tried and gave a poorer lattice: the treads' up is used"])
        if _lattice_support(alt) > _lattice_support(model):
            model, use_floor = alt, False
    rank = 1
    while model.fit is not None and model.fit.h_m is not None and model.fit.d_m is None:
        # no going on the lattice along this axis: the next candidate axis, if one gives it
        alt_notes = list(before)
        got = _correction(pts, lab, centres, normals, indices, inlier_pts, scatters, up_sets,
                          up_given, cfg, rng, alt_notes, border, use_floor, axis_rank=rank)
        if got is None:
            break
        alt = _from_correction(*args, *got, alt_notes + [
            f"the ascent axis of rank {rank} was taken: the ones before it put no going "
            f"on the lattice"])
        if (alt.fit is not None and alt.fit.d_m is not None and alt.fit.h_m is not None
                # the same rise (an axis must not make every other tread a missed one)
                and abs(alt.fit.h_m - model.fit.h_m) <= LATTICE_TOL_FRAC * model.fit.h_m):
            model = alt
            break
        rank += 1
    return model


def _lattice_support(m: "StairModel") -> int:
    """Treads the global fit kept (0 without an answer)."""
    return 0 if m.fit is None or m.fit.h_m is None else int(m.fit.height_inlier.sum())


def _from_correction(pts, lab, pieces, indices, up_ref, cfg, rng, camera_frame, cam_height_m,
                     border, timing, t0, R, method, riser, notes) -> "StairModel":
    """model_stairs from the correction R on: level refits, completion, growing, treads,
    the global fit and the parameters."""
    if method not in ("none", "identity"):
        pieces = _level_refits(pts, pieces, -R[1], cfg, notes)
    centres = np.array([p.fit.center for p in pieces])
    inlier_pts = [pts[p.idx[p.fit.inliers]] for p in pieces]

    grown = [np.empty(0, dtype=np.int64)] * len(pieces)
    corrected_ok = method not in ("none", "identity")
    for name, rc in (build_refinements(cfg.refine) if corrected_ok else []):
        t = time.perf_counter()
        if name == "complete" and len(pieces) >= 2:
            completed = _complete(pts, pieces, inlier_pts, R, cfg, rc, rng, notes,
                                  cam_height_m if camera_frame else None)
            if completed is not pieces:  # treads were added (and maybe renumbered)
                pieces = completed
                centres = np.array([p.fit.center for p in pieces])
                indices = np.array([p.index for p in pieces], dtype=np.int64)
                inlier_pts = [pts[p.idx[p.fit.inliers]] for p in pieces]
                grown = [np.empty(0, dtype=np.int64)] * len(pieces)
        elif name == "grow":
            grown = grow_treads(pts, _free(pts.shape[0], pieces),
                                [p.idx[p.fit.inliers] for p in pieces],
                                [(p.normal, p.offset) for p in pieces], R,
                                band_m=rc.band_m, cell_m=rc.cell_m,
                                forward_margin_m=rc.forward_margin_m,
                                min_extension_m=rc.min_extension_m,
                                edge_percentile=cfg.edge_percentile)
            for i, (p, g) in enumerate(zip(pieces, grown)):
                if g.size:
                    ip = np.concatenate([inlier_pts[i], pts[g]])
                    inlier_pts[i] = ip
                    # the grown set's mean, projected onto the tread's plane (as the fit's)
                    c = ip.mean(axis=0)
                    centres[i] = c - (c @ p.normal + p.offset) * p.normal
        timing[name] = timing.get(name, 0.0) + time.perf_counter() - t

    t = time.perf_counter()
    # The corrected frame's up axis (-R[1]) is the pooled tread normal (or gravity); without
    # a correction there is no shared axis to report.
    shared = method not in ("none", "identity")
    u = -R[1]
    treads = []
    for p, ip, c, g in zip(pieces, inlier_pts, centres, grown):
        q = ip @ R.T
        normal, offset = p.normal, float(p.offset)
        if shared:
            normal, offset = u, float(-u @ c)
        treads.append(Tread(
            index=int(p.index), label=int(p.label), center=_frozen(c),
            normal=_frozen(normal), offset=offset, num_points=int(p.idx.size),
            num_inliers=p.fit.num_inliers, inlier_ratio=p.fit.num_inliers / p.idx.size,
            plane_rms_m=p.fit.rms_m,
            extent_m=_frozen([np.ptp(q[:, 2]), np.ptp(q[:, 0])]),
            fit_normal=_frozen(p.normal), num_grown=int(g.size)))
    treads = tuple(treads)
    if len(treads) < 2:
        timing["params"] = time.perf_counter() - t
        return _no_model("single tread: height and depth undefined", up_ref, timing, t0,
                         notes, treads=treads, R=R, method=method)

    corrected = centres @ R.T
    fit, keep = None, np.ones(len(treads), dtype=bool)
    if cfg.estimator == "lattice" and method not in ("none", "identity"):
        # (uncorrected, the frame's y and z mix rise and going: no lattice to fit)
        # a flight that turns or curves puts its nosings on no one axis: the going cannot
        # check the rise there (it read two rises as one on winders)
        shape0 = _flight(inlier_pts, treads, corrected, indices, None, R, border,
                         walkline=False)
        fit = _lattice(pts, _free_of(pts.shape[0], [p.idx[p.fit.inliers] for p in pieces]),
                       inlier_pts, corrected, indices, R, [p.fit.num_inliers for p in pieces],
                       cfg, border, straight=shape0.kind == "straight")
        keep = fit.height_inlier
        if fit.h_m is not None:
            for q, why in fit.rejected:
                notes.append(f"global fit: tread {int(indices[q])} left out: {why}")
            # the lattice integers are the step indices (the first kept tread keeps its own)
            first = int(np.flatnonzero(keep)[0])
            indices = np.where(keep, fit.n - fit.n[first] + indices[first], -1)
            treads = tuple(dataclasses.replace(tr, index=int(i))
                           for tr, i, k in zip(treads, indices, keep) if k)
            corrected, indices = corrected[keep], indices[keep]
            inlier_pts = [ip for ip, k in zip(inlier_pts, keep) if k]
            pieces = [p for p, k in zip(pieces, keep) if k]
        else:
            # every height difference is under the least rise or over four of the largest:
            # the pairs' h and d would be no staircase's (`estimator=paper` reports them)
            timing["params"] = time.perf_counter() - t
            return _no_model(f"no two treads a plausible rise apart (StairPriors.rise_m "
                             f"{PRIORS.rise_m})", up_ref, timing, t0, notes, treads=treads,
                             R=R, method=method)
    pairs, h_pairs, d_pairs, h, d = step_parameters(corrected, indices)
    d_edges = np.diff(_nosings([ip @ R.T for ip in inlier_pts], inlier_pts, h >= 0,
                               cfg.edge_percentile, border)) / np.diff(indices)
    direction = "up" if h > 0 else "down" if h < 0 else "unknown"
    h_se = d_se = None
    if fit is not None and fit.h_m is not None:
        h = math.copysign(fit.h_m, h)
        h_se = fit.h_se_m
        if fit.d_m is not None:
            d, d_se = fit.d_m, fit.d_se_m
        elif PRIORS.going_m[0] <= d <= PRIORS.going_m[1]:
            notes.append("global fit: no nosing or riser on the lattice: depth from the "
                         "centres (Eq. 5)")
        else:
            notes.append(f"global fit: no nosing or riser on the lattice, and the centres "
                         f"give a going of {d:.3f} m, outside StairPriors.going_m: no depth")
            d = None
    shape = _flight(inlier_pts, treads, corrected, indices, d, R, border)
    if shape.kind == "curved":
        # a straight flight's going is no measure of a curved one: the walkline's is
        notes.append(f"curved flight ({shape.why}): the going is along the walkline halfway "
                     f"between the treads' ends, radius {shape.walkline_radius_m:.3f} m")
        d, d_se = shape.walkline_going_m, None
    elif shape.turns_back and fit is not None and fit.h_m is not None:
        shape, d, d_se = _per_flight(pts, pieces, inlier_pts, corrected, indices, R, cfg,
                                     border, shape, d, d_se, notes)
    sign = -1.0 if h < 0 else 1.0
    timing["params"] = time.perf_counter() - t
    timing["total"] = time.perf_counter() - t0
    return StairModel(
        num_treads=len(treads), treads=treads, step_height_m=abs(h), step_depth_m=d,
        step_heights_m=tuple(float(v) for v in sign * h_pairs),
        step_depths_m=tuple(float(v) for v in d_pairs), pairs=tuple(pairs),
        step_depths_edge_m=tuple(float(v) for v in d_edges),
        step_height_se_m=h_se, step_depth_se_m=d_se, fit=fit,
        direction=direction, correction_method=method, R=_frozen(R), up=_frozen(-R[1]),
        riser_normal=None if riser is None else _frozen(riser.normal),
        centers_corrected=_frozen(corrected),
        navigation=tuple((tr.center, tr.normal) for tr in treads),
        timing_s=timing, reason="", notes=tuple(notes), flight=shape)


def _flight(inlier_pts, treads, corrected, indices, going_m, R, border,
            walkline: bool = True) -> FlightShape:
    """`flight_shape` of the treads (inlier points in the input frame, the Treads, corrected
    centres); a tread the image border cuts has the border's shape, not a direction of its
    own. Of two treads, the nosing lines (`nosing_line`, None where not seen) give the
    edges' directions (`flight_shape` reads them for two treads only). The footprints are
    the treads' own points, the first `num_inliers` of each (`grow` appends its points
    after them, and its plane band also takes in the points of a column or wall crossing a
    tread's level, which the walkline's alignment would take for the tread's ends); the
    nosings keep the grown points, which reach a partly labelled tread's edge."""
    whole = np.array([border is None or _border_share(ip, border) < 0.05 for ip in inlier_pts])
    ascending = _ascending(indices, -corrected[:, 1])
    edges = ([nosing_line(ip, -R[1], R[2], ascending, border) for ip in inlier_pts]
             if len(inlier_pts) == 2 else [None] * len(inlier_pts))
    # (x, z) angle of the edge's line -x + slope z (the lateral axis u x f is -x)
    edge_deg = np.array([np.nan if e is None else math.degrees(math.atan2(e[0], -1.0)) % 180.0
                         for e in edges])
    own = [ip[:tr.num_inliers] for ip, tr in zip(inlier_pts, treads)]
    return flight_shape([(ip @ R.T)[:, [0, 2]] for ip in own], corrected[:, [0, 2]],
                        indices, going_m, whole, edge_deg=edge_deg, walkline=walkline)


def _per_flight(pts, pieces, inlier_pts, corrected, indices, R, cfg, border, shape, d, d_se,
                notes):
    """On a flight that turns back, the global fit of each straight piece (`straight_runs`)
    on its own, a piece that runs back in the frame turned half round about the up axis
    (one lattice along one axis cannot hold both flights' nosings). Returns (`shape` with
    their goings in `flight_goings_m`, the going: their inverse-variance mean, the plain
    mean where a piece has no standard error, and its standard error); `shape`, d, d_se
    unchanged with fewer than two pieces that give a going."""
    runs = straight_runs(corrected[:, 2], indices)
    if len(runs) < 2:
        return shape, d, d_se
    free = _free_of(pts.shape[0], [p.idx[p.fit.inliers] for p in pieces])
    half_turn = np.diag([-1.0, 1.0, -1.0])   # x and z (lateral, forward) reversed, up kept
    goings = []
    for sel, back in runs:
        Rf = half_turn @ R if back else R
        f = _lattice(pts, free, [inlier_pts[i] for i in sel], corrected[sel] @ (Rf @ R.T).T,
                     indices[sel], Rf, [pieces[i].fit.num_inliers for i in sel], cfg, border)
        goings.append((f.d_m, f.d_se_m))
    found = [(g, se) for g, se in goings if g is not None]
    if len(found) < 2:
        return shape, d, d_se
    g = np.array([v for v, _ in found])
    if all(se for _, se in found):
        w = 1.0 / np.array([se for _, se in found]) ** 2
        d, d_se = float(w @ g / w.sum()), float(1.0 / math.sqrt(w.sum()))
    else:
        d, d_se = float(g.mean()), None
    notes.append("flight turns back: each straight piece fitted on its own, goings "
                 + ", ".join("-" if v is None else f"{v:.3f}" for v, _ in goings)
                 + f" m; the going their mean, {d:.3f} m")
    return dataclasses.replace(shape, flight_goings_m=tuple(v for v, _ in goings)), d, d_se


def _ascending(indices: np.ndarray, heights: np.ndarray) -> bool:
    """Whether the treads' heights (K,) along the up axis grow with their step indices (K,)
    (the labels' order decides the flight's direction; ties: ascending)."""
    return float((indices - indices.mean()) @ heights) >= 0


def _free_of(n: int, used: list[np.ndarray]) -> np.ndarray:
    """(n,) bool: the points in none of the index arrays `used`."""
    free = np.ones(n, dtype=bool)
    for u in used:
        free[u] = False
    return free


def _nosings(inl_c: list[np.ndarray], inl_cam: list[np.ndarray], ascending: bool,
             edge_pct: float, border: np.ndarray | None) -> np.ndarray:
    """(K,) nosing-edge position of each tread along the corrected +z, NaN where not seen:
    the `edge_pct` percentile of its points' z on the side facing the lower steps (low z
    ascending, high descending; called with `ascending` flipped it gives the back edges).
    With `border` (camera-frame clouds), per EDGE_BIN_M bin across the flight the bin's
    outermost point on that side shows whether the tread ends there at its nosing or at
    the image's border; the cut bins are left out, and a tread cut over more than half its
    bins has no nosing seen (NaN). inl_c, inl_cam: per tread (M, 3) the same
    points in the corrected and in the camera frame."""
    q = edge_pct if ascending else 100.0 - edge_pct
    out = np.full(len(inl_c), np.nan)
    for i, (pc, pm) in enumerate(zip(inl_c, inl_cam)):
        if pc.shape[0] < 3:
            continue
        z = pc[:, 2]
        use = np.ones(z.size, dtype=bool)
        if border is not None:
            b = np.floor((pc[:, 0] - pc[:, 0].min()) / EDGE_BIN_M).astype(np.int64)
            order = np.lexsort((z if ascending else -z, b))  # by bin, nosing side first
            first = order[np.r_[True, np.diff(b[order]) != 0]]
            cut = at_border(pm[first], border)
            if cut.mean() > 0.5:
                continue
            if cut.any():
                use = ~np.isin(b, b[first[cut]])
        out[i] = float(percentile(z[use], q))
    return out


def _densest_face(z: np.ndarray) -> np.ndarray:
    """(M,) bool: the positions z (M,) m along the flight within RISER_SPREAD_M / 2 of their
    densest 2 cm bin (a vertical face across the flight, seen edge-on in z)."""
    counts = np.bincount(((z - z.min()) / 0.02).astype(np.int64))
    mode = z.min() + (np.argmax(counts) + 0.5) * 0.02
    return np.abs(z - mode) <= RISER_SPREAD_M / 2


def _riser_cues(free_c: np.ndarray, sign: float, t0: float, h: float, n_hi: int,
                lateral: tuple[float, float], min_points: int) -> np.ndarray:
    """(R, 2) (signed height, z) of the risers seen among free points (corrected frame,
    (M, 3)): for each level v in 0 .. n_hi, of the points between the levels v - 1 and v,
    a quarter to half a rise above the lower one (a riser's foot: the nosing and the front
    face of a thick tread above overhang its top), within the treads' lateral extent, those
    within RISER_SPREAD_M / 2 of the densest 2 cm bin of z form a riser (a vertical face
    across the flight) when they are at least `min_points` and half of the band's points."""
    up = -free_c[:, 1]  # height along the corrected up axis
    lat = (free_c[:, 0] >= lateral[0]) & (free_c[:, 0] <= lateral[1])
    out = []
    for v in range(0, n_hi + 1):
        below = min(sign * (t0 + (v - 1) * h), sign * (t0 + v * h))
        z = free_c[lat & (up > below + 0.25 * h) & (up < below + 0.5 * h), 2]
        if z.size < min_points:
            continue
        face = z[_densest_face(z)]
        if face.size >= max(min_points, 0.5 * z.size):
            out.append((t0 + (v - 0.5) * h, float(median(face))))
    return np.array(out).reshape(-1, 2)


EDGE_CELL_M = 0.05  # grid of the connectivity test of `_on_plane_beyond`
EDGE_MIN_REACH_M = 0.1  # a labelled edge is a label's cut when the surface goes this far on


def _on_plane_beyond(tread_c: np.ndarray, free_c: np.ndarray, dist_m: float,
                     min_points: int, ascending: bool) -> np.ndarray:
    """Indices into free_c (M, 3, corrected frame) of the unlabelled points that continue
    the surface of a tread (its points tread_c (K, 3), corrected frame) past its labelled
    nosing: on the nosing side of its median along +z (the near side when `ascending`;
    behind a tread its surface may go on as a landing), within the larger of 2 dist_m and
    3 robust sigmas of its level, within its lateral 2-98 % extent, connected to it
    through occupied EDGE_CELL_M cells (x, z), at least min_points of them, and reaching
    EDGE_MIN_REACH_M past the labelled edge; else none. Where a segmenter labelled only
    part of a tread, the label's edge is not the tread's; where the tread ends at its
    nosing, the surface does not go on (the nosing's own faces and the riser's top, in the
    band, reach a few cm)."""
    y = tread_c[:, 1]
    level = float(median(y))
    band = max(2.0 * dist_m, 3.0 * 1.4826 * float(median(np.abs(y - level))))
    xlo, xhi = percentile(tread_c[:, 0], [2.0, 98.0])
    zmid = float(median(tread_c[:, 2]))
    front = free_c[:, 2] < zmid if ascending else free_c[:, 2] > zmid
    cand = np.flatnonzero((np.abs(free_c[:, 1] - level) < band) & front
                          & (free_c[:, 0] >= xlo) & (free_c[:, 0] <= xhi))
    if cand.size == 0:
        return cand
    comp, _ = cell_labels(np.r_[tread_c[:, [0, 2]], free_c[cand][:, [0, 2]]], EDGE_CELL_M)
    k = tread_c.shape[0]
    joined = cand[np.isin(comp[k:], np.unique(comp[:k]))]
    if joined.size < min_points:
        return joined[:0]
    z, zj = tread_c[:, 2], free_c[joined, 2]
    reach = (percentile(z, 2.0) - percentile(zj, 2.0) if ascending
             else percentile(zj, 98.0) - percentile(z, 98.0))
    return joined if reach >= EDGE_MIN_REACH_M else joined[:0]


CORRIDOR_MARGIN_M = 0.05  # a tread's edges: across the other treads' width plus this
ONE_FACE_SPAN = 0.75  # a riser face spanning this share of a lattice gap makes it one rise


def _in_corridor(tread_c: list[np.ndarray], tread_cam: list[np.ndarray], min_points: int
                 ) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Per tread, its points (tread_c: corrected frame, (M, 3); tread_cam: the same points
    in the camera frame) across the flight (x) within the other treads' joint 5-95 % extent
    (+ CORRIDOR_MARGIN_M), in both frames: a stair's edges run across its own width; a
    floor or landing labelled as a tread reaches beside the flight, where its boundary is no
    step's edge. A tread keeps all its points when fewer than min_points (or half of them)
    lie there."""
    ext = [percentile(q[:, 0], [5.0, 95.0]) if q.shape[0] else (np.nan, np.nan)
           for q in tread_c]
    out_c, out_cam = [], []
    for i, (q, qm) in enumerate(zip(tread_c, tread_cam)):
        others = [e for j, e in enumerate(ext) if j != i and np.isfinite(e[0])]
        if others:
            lo = min(e[0] for e in others) - CORRIDOR_MARGIN_M
            hi = max(e[1] for e in others) + CORRIDOR_MARGIN_M
            inside = (q[:, 0] >= lo) & (q[:, 0] <= hi)
            if inside.sum() >= max(min_points, 0.5 * q.shape[0]):
                q, qm = q[inside], qm[inside]
        out_c.append(q)
        out_cam.append(qm)
    return out_c, out_cam


def _lattice(pts, free, inlier_pts, corrected, indices, R, weights, cfg, border,
             straight: bool = True):
    """The global fit (`lattice`) of the treads, with the risers seen between its levels;
    `straight` False (the treads turn): the rise is not checked by a going."""
    # heights signed to grow in step order (labels' order decides the direction)
    sign = 1.0 if _ascending(indices, -corrected[:, 1]) else -1.0
    t = -sign * corrected[:, 1]
    inl_c = [ip @ R.T for ip in inlier_pts]
    free_cam = pts[free]
    free_c = free_cam @ R.T
    ext = [_on_plane_beyond(ic, free_c, cfg.plane_dist_m, cfg.min_points, sign > 0)
           for ic in inl_c]
    # the nosing where each tread's surface ends, not where its label does; both edges
    # where the flight runs (`_in_corridor`)
    surf_c = [np.concatenate([ic, free_c[e]]) for ic, e in zip(inl_c, ext)]
    surf_cam = [np.concatenate([ip, free_cam[e]]) for ip, e in zip(inlier_pts, ext)]
    nos = _nosings(*_in_corridor(surf_c, surf_cam, cfg.min_points), sign > 0,
                   cfg.edge_percentile, border)
    # back edges: seen from the front on an ascent; a descent sees them behind the nosing
    # above, which hides a length that changes from tread to tread
    backs = None
    if sign > 0:
        backs = _nosings(*_in_corridor(inl_c, inlier_pts, cfg.min_points), False,
                         cfg.edge_percentile, border)
    fit = fit_lattice(t, nos, backs=backs, weights=weights, check_going=straight)
    if fit.h_m is None:
        return fit
    keep = fit.height_inlier
    t0 = float(median(t[keep] - fit.n[keep] * fit.h_m))
    lat = np.concatenate([p[:, 0] for p in inl_c])
    lateral = tuple(percentile(lat, [5.0, 95.0]))
    risers = _riser_cues(free_c, sign, t0, fit.h_m, int(fit.n.max()) + 1,
                         lateral, cfg.min_points)
    if len(risers):
        fit = fit_lattice(t, nos, backs=backs, risers=risers, weights=weights,
                          check_going=straight)
    tread_z = np.array([float(median(ic[:, 2])) for ic in inl_c])
    if straight and fit.h_m is not None and _one_face_gap(free_c, sign, t, tread_z, fit,
                                                          lateral, cfg.min_points):
        # a gap of the lattice that one riser face spans is one rise: the going that
        # split it (a winder's outer going, say) does not decide the rise
        best = fit_lattice(t, nos, backs=backs, risers=risers, weights=weights,
                           check_going=False)
        if best.h_m is not None and best.h_m > fit.h_m:
            return best
    return fit


def _one_face_gap(free_c: np.ndarray, sign: float, t: np.ndarray, tread_z: np.ndarray,
                  fit: LatticeFit, lateral: tuple[float, float], min_points: int) -> bool:
    """Whether some pair of consecutive kept treads with an empty lattice position between
    them has one vertical face (a riser) spanning at least ONE_FACE_SPAN of their height
    difference: the free points (corrected frame) between their heights, between their
    median positions along the flight (where a riser between them stands) and within the
    treads' lateral extent, within RISER_SPREAD_M / 2 of the densest 2 cm bin along the
    flight, at least min_points, 5-95 % height span. A missed tread leaves two risers, each
    spanning half the gap or less; a face seen in part spans less and decides nothing. t:
    the treads' signed heights (as `fit_lattice`'s); tread_z: their median positions
    along +z."""
    keep = np.flatnonzero(fit.height_inlier)
    keep = keep[np.argsort(fit.n[keep])]
    tf = -sign * free_c[:, 1]
    lat = (free_c[:, 0] >= lateral[0]) & (free_c[:, 0] <= lateral[1])
    for a, b in zip(keep[:-1], keep[1:]):
        if fit.n[b] - fit.n[a] < 2:
            continue
        lo, hi = sorted((float(t[a]), float(t[b])))
        z_lo, z_hi = sorted((float(tread_z[a]), float(tread_z[b])))
        sel = lat & (tf > lo + 0.01) & (tf < hi - 0.01) & (free_c[:, 2] > z_lo) \
            & (free_c[:, 2] < z_hi)
        z = free_c[sel, 2]
        if z.size < min_points:
            continue
        face = _densest_face(z)
        if face.sum() >= min_points:
            span = np.diff(percentile(tf[sel][face], [5.0, 95.0]))[0]
            if span >= ONE_FACE_SPAN * (hi - lo):
                return True
    return False


def _border_share(p: np.ndarray, border: np.ndarray) -> float:
    """Share of camera-frame points p (M, 3) on the image border (`at_border`)."""
    return float(at_border(p, border).mean())


def _occupancy(xy: np.ndarray, cell_m: float = 0.1) -> float:
    """Share of the 10 cm cells of the 5-95 % box of plane coordinates xy (M, 2) that hold
    a point: a surface fills its box; a slanted plane through the stair's edges (riser
    tops, nosings) holds only strips of it."""
    lo, hi = np.percentile(xy, [5.0, 95.0], axis=0)
    inside = np.all((xy >= lo) & (xy <= hi), axis=1)
    ij = np.floor((xy[inside] - lo) / cell_m).astype(np.int64)
    shape = np.maximum(1, np.ceil((hi - lo) / cell_m).astype(np.int64))
    ij = np.minimum(ij, shape - 1)
    return float(np.unique(ij[:, 0] * shape[1] + ij[:, 1]).size / (shape[0] * shape[1]))


def _level_ground(points0: np.ndarray, u: np.ndarray, centres: np.ndarray, cfg,
                  rng) -> np.ndarray | None:
    """Unit normal (oriented as u) of the floor or landing among the label-0 points
    (M, 3): of the three largest RANSAC planes, the first within 30 deg of the treads' up
    `u`, at least FLOOR_MIN_EXTENT_M wide both ways, filling half its
    box (`_occupancy`), with every tread centre (K, 3) on one side of it, half the least
    rise away (a floor below the flight, a landing above it; a slanted plane through the
    flight's edges has treads on both sides), and below the camera: the camera (the origin)
    at least 0.2 m above it and its foot within 3 m of the patch (the surface the robot
    stands on, or the floor at the foot of a descent; a stringer's top is not); None
    without one. A level surface that size fixes the up far better than narrow treads."""
    rest = np.arange(points0.shape[0])
    for _ in range(3):  # the largest planes first: a wall may come before the floor
        if rest.size < 10 * cfg.min_points:
            return None
        fit = fit_plane(points0[rest], dist_m=2 * cfg.plane_dist_m, iters=cfg.ransac_iters,
                        rng=rng, method=cfg.plane_method, space="euclidean")
        if fit is None or fit.num_inliers < 10 * cfg.min_points:
            return None
        n = fit.normal if fit.normal @ u > 0 else -fit.normal
        inl = points0[rest[fit.inliers]]
        # the largest connected patch of it (10 cm cells): the surface itself, not the
        # strips of other faces the plane cuts
        of, k = cell_labels(horizontal(inl, n), 0.1)
        inl = inl[of == np.argmax(np.bincount(of)[1:]) + 1]
        side = (centres - inl.mean(axis=0)) @ n
        cam_h = float(-inl.mean(axis=0) @ n)  # the camera (origin) above the plane
        foot = -cam_h * n  # its foot on the plane
        near = float(np.min(np.linalg.norm(inl - foot, axis=1))) if cam_h > 0 else np.inf
        if (cam_h >= 0.2 and near <= 3.0 and n @ u >= np.cos(np.radians(30.0))
                and minor_extent(inl, n) >= FLOOR_MIN_EXTENT_M
                and _occupancy(horizontal(inl, n)) >= 0.5
                and (np.all(side > 0.5 * PRIORS.rise_m[0])
                     or np.all(side < -0.5 * PRIORS.rise_m[0]))):
            return n
        rest = np.delete(rest, fit.inliers)
    return None


def _narrow_var(p: np.ndarray, n: np.ndarray) -> float:
    """Variance (m^2) of points p (M, 3) along the narrow axis of their footprint in the
    plane of normal n (the smaller in-plane eigenvalue; L^2 / 12 for a strip L wide)."""
    xy = horizontal(p, n)
    return float(np.linalg.eigvalsh(np.cov(xy.T))[0])


def _checked_up(u, normals, inlier_pts, up_given, points0, centres, cfg, rng,
                notes, use_floor=True, camera_frame=True) -> np.ndarray:
    """The treads' up `u` checked against independent ones: an IMU's `up_given` (error
    up_sigma_deg) and the floor or landing in the cloud (`_level_ground`, FLOOR_SIGMA_DEG;
    it looks for the surface under the camera, so a cloud with an up given is searched
    only in a camera frame, and with an IMU only a floor within up_max_dev_deg of it
    counts), combined by inverse variance
    into one reference. Further than up_max_dev_deg from it, u is a failed tread fit and
    the reference is used (far, narrow descending strips bias every tread's fit alike, and
    a tilt about the flight's lateral axis leaves their heights a lattice). Else u and the
    reference are combined by inverse variance, the treads' variance the larger of their
    normals' inlier-weighted spread about u and their planes' own fit error (h errs by
    d tan of the up's error)."""
    ang = np.arccos(np.clip(normals @ u, -1.0, 1.0))
    w = np.array([len(p) for p in inlier_pts], dtype=np.float64)
    spread = float(np.sqrt(w @ ang ** 2 / w.sum()))
    refs = []  # (unit vector, sigma rad, name)
    if up_given is not None:
        refs.append((up_given, np.radians(cfg.up_sigma_deg), "given up"))
    floor = (_level_ground(points0, u, centres, cfg, rng)
             if use_floor and (camera_frame or up_given is None) else None)
    if floor is not None and (up_given is None or float(floor @ up_given)
                              >= np.cos(np.radians(cfg.up_max_dev_deg))):
        refs.append((floor, np.radians(FLOOR_SIGMA_DEG), "floor's normal"))
    if not refs:
        return u
    inv_ref = sum(1.0 / sg ** 2 for _, sg, _ in refs)
    ref = sum(r / sg ** 2 for r, sg, _ in refs)
    ref = ref / np.linalg.norm(ref)
    name = " and ".join(nm for _, _, nm in refs)
    dev = float(np.degrees(np.arccos(np.clip(u @ ref, -1.0, 1.0))))
    if dev > cfg.up_max_dev_deg:
        notes.append(f"the treads' up is {dev:.1f} deg from the {name} (more than "
                     f"up_max_dev_deg): the {name} is used")
        return ref
    k_eff = w.sum() ** 2 / float(w @ w)
    # the pooled fit's own variance: a plane's normal errs by about rms sqrt(12 / N) / L
    # (L its narrow extent); the spread of the treads' normals when they disagree more
    inv = [len(p) * _narrow_var(p, n) / max(float(np.var(p @ n)), 1e-30)
           for p, n in zip(inlier_pts, normals) if len(p) >= 3]
    var_t = max(spread ** 2 / k_eff, 1.0 / max(sum(inv), 1e-30))
    v = u / max(var_t, 1e-30) + ref * inv_ref
    return v / np.linalg.norm(v)


STACK_MARGIN = 0.3  # an axis whose treads overlap more than the best's + this is not taken


def stack_overlap(tread_points: list[np.ndarray], u: np.ndarray,
                  axes: np.ndarray) -> np.ndarray:
    """(A,) per horizontal axis (rows of axes (A, 3)): the median overlap of the 5-95 %
    extents along it of treads consecutive in height, each as a share of the shallower
    extent; about 0 along a straight flight's ascent axis (each tread starts where the one
    below ends), near 1 across it. tread_points: per tread (M_i, 3); u: (3,) unit up."""
    f = np.atleast_2d(axes) - np.outer(np.atleast_2d(axes) @ u, u)
    f = f / np.linalg.norm(f, axis=1, keepdims=True)
    pts = sorted((p for p in tread_points if p.shape[0] >= 3),
                 key=lambda p: float(p.mean(axis=0) @ u))
    if len(pts) < 2:
        return np.zeros(f.shape[0])
    iv = np.array([np.percentile(p @ f.T, [5.0, 95.0], axis=0) for p in pts])  # (K, 2, A)
    lo, hi = iv[:, 0], iv[:, 1]
    inter = np.minimum(hi[:-1], hi[1:]) - np.maximum(lo[:-1], lo[1:])
    shallow = np.maximum(np.minimum(hi[:-1] - lo[:-1], hi[1:] - lo[1:]), 1e-6)
    return np.median(np.maximum(inter, 0.0) / shallow, axis=0)


def _correction(pts, lab, centres, normals, indices, inlier_pts, scatters, up_sets,
                up_given, cfg, rng, notes, border, use_floor=True,
                axis_rank=0) -> tuple[np.ndarray, str, RiserFit | None] | None:
    """Choose and compute R (see `correction` module docstring). Returns (R, method, riser),
    with the `axis_rank`-th ascent axis candidate (0: the preferred one), or None when
    there are no more candidates."""
    mode = cfg.correction
    if mode == "none":
        return np.eye(3), "none", None
    if mode == "gravity":
        u = up_given
    elif up_sets is not None:  # disparity: each tread's core points, refitted in disparity
        fits = [disparity_normal(p) for p in up_sets]
        normals = np.array([nf if f is None else (f if f @ nf > 0 else -f)
                            for f, nf in zip(fits, normals)])
        u = stair_up(normals, scatters, cfg.normal_consensus_deg,
                     weights=np.array([len(p) for p in up_sets], dtype=np.float64))
    else:
        u = stair_up(normals, scatters, cfg.normal_consensus_deg)
    if mode != "gravity" and cfg.up_max_dev_deg > 0:
        # (a border exists for depth-camera frames only: the camera at the origin)
        u = _checked_up(u, normals, inlier_pts, up_given, pts[lab == 0], centres, cfg, rng,
                        notes, use_floor, camera_frame=border is not None)
    # the ascent axis: the nosing edges' normal, else the shallow axis of the treads the
    # image border does not cut (a cut one is shaped by the border), else the centres'
    # line; a riser found along it then decides (see `correction`)
    f_c = centre_forward(centres, u)
    whole = [ip for ip in inlier_pts if border is None or _border_share(ip, border) < 0.05]
    f_t = shape_forward(whole, u) if whole else None
    if f_t is not None and f_c is not None:
        f_t = f_t if f_t @ f_c >= 0 else -f_t
    nosing_low = _ascending(indices, centres @ u)  # ascending: nosings face the camera side
    f_e = None
    for seed in (f_c, f_t):
        if seed is not None and f_e is None:
            f_e = edge_forward(inlier_pts, u, seed, nosing_low, border=border)
    cands = []  # (cue, axis) in order of preference
    if f_e is not None and f_c is not None:
        cands.append(("nosing_edges", f_e if f_e @ f_c >= 0 else -f_e))
    if f_t is not None and f_c is not None:
        cands.append(("tread_shape", f_t))
    if f_c is not None:
        cands.append(("centres", f_c))
    if cands:
        # the first cue along which the treads are about as well stacked as along the best
        # (`stack_overlap`): a tread's side edge read as its nosing, or the centres of
        # treads the image cuts, can turn the axis by up to 90 deg
        across = cross3(u, cands[0][1])
        span = centres[-1] - centres[0]
        cands.append(("across_first_cue", across if across @ span >= 0 else -across))
        ov = stack_overlap(inlier_pts, u, np.array([f for _, f in cands]))
        stacked = ov <= ov.min() + STACK_MARGIN
        cands = ([c for c, ok in zip(cands, stacked) if ok]
                 + [c for c, ok in zip(cands, stacked) if not ok])
        if axis_rank >= len(cands):
            return None
        axis_from, f_c = cands[axis_rank]
    elif axis_rank > 0:
        return None
    else:
        axis_from = "single_tread"
    riser = None
    if mode != "pca" and f_c is not None:
        lat_axis = cross3(u, f_c)
        lateral = np.array([[(ip @ lat_axis).min(), (ip @ lat_axis).max()] for ip in inlier_pts])
        riser = find_riser(pts[lab == 0], centres, indices, lateral, u, f_c, cfg=cfg, rng=rng)
    if riser is not None:
        axis_from = "riser"
    notes.append(f"ascent axis from the {axis_from.replace('_', ' ')}")
    if riser is not None:
        f = -riser.normal
        method = "gravity" if mode == "gravity" else "tread_riser"
    elif mode == "tread_riser":
        notes.append("no riser found: only the tread normal was aligned")
        return minimal_rotation(u), "tread", None
    else:
        f = f_c if f_c is not None else tread_forward(inlier_pts[0], centres[0], u)
        if f is None:
            notes.append("no ascent direction: only the up axis was aligned")
            return minimal_rotation(u), "tread" if mode != "gravity" else "gravity", None
        method = "gravity" if mode == "gravity" else "pca"
    return frame_from_up_forward(u, f), method, riser
