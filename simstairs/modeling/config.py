"""Structured config for stair modeling (the schema and single source of defaults).

`ModelingConfig` is a plain dataclass of primitives so Hydra/OmegaConf can use it as a
structured-config schema (`OmegaConf.structured(ModelingConfig)`); YAML presets under
`conf/model/` only override these values.
"""

from __future__ import annotations

from dataclasses import dataclass

from simstairs.validation import coerce_config

from .planes import PLANE_SPACES

PLANE_METHODS = ("numpy", "open3d")
CORRECTIONS = ("auto", "tread_riser", "pca", "gravity", "none")
UP_SOURCES = ("pooled", "nearest")
ESTIMATORS = ("lattice", "paper")
TREAD_NORMALS = ("shared", "fit")
PLANE_SPACES_CFG = ("auto",) + PLANE_SPACES


@dataclass
class ModelingConfig:
    """Parameters of `simstairs.modeling.model_stairs` (metres, degrees where named `_deg`).

    Grouping
      min_points: a label group (or a split piece of one) with fewer points is dropped.
      split_gap_m: a group is split where the 1-D histogram of its points' heights along its
        plane normal has an (almost) empty run at least this long with >= min_points points
        on each side (two treads merged under one label are one rise, >= ~0.1 m, apart).
      split_sparse_frac: a histogram bin (width split_gap_m / 4) is dense when it holds more
        than max(2, split_sparse_frac * group size) points; only dense bins form clusters, so
        stray points neither bridge a gap nor make a tread.
      split_min_frac: a height cluster must also hold this fraction of its group to be
        split off as a tread.

    Plane fit
      plane_method: "numpy" (vectorised RANSAC, default: measured faster than Open3D at
        equal robustness, see benchmarks/modeling.py) or "open3d" (`segment_plane`).
      plane_dist_m: RANSAC inlier threshold (point-to-plane distance).
      ransac_iters: most hypotheses per plane (3-point samples). 100 gives a failure
        probability of about 1e-6 at 50 % outliers.
      ransac_confidence: both back ends stop sampling once an all-inlier sample has been
        drawn with this probability given the best inlier fraction so far (clean treads
        need ~10 hypotheses, 20 % outliers ~30).
      ransac_score_points: numpy RANSAC scores hypotheses on at most this many randomly
        chosen points of the group (final inliers always use all points).
      refine_iters: least-squares refits (inliers recomputed each time) after RANSAC.
      plane_space: space of that refit (simstairs.modeling.planes): "euclidean" (total least
        squares, any frame), "disparity" (least squares of 1/z over the pixel coordinates:
        the maximum-likelihood plane for a stereo camera's points in its own optical frame;
        the pooled up axis is then the mean of each tread's disparity fit to its core, the
        points within plane_dist_m of its euclidean refit, which stray riser points rarely
        reach), or "auto": disparity when `model_stairs` is told the points are in the
        camera frame (camera_frame=True, or no `up` given) and all have z > 0, else
        euclidean.
      disparity_trim: disparity refit inliers lie within this many robust sigmas (1.4826 x
        the inliers' median absolute disparity residual) ...
      disparity_band_m: ... and within this distance of the plane (keeps a merged group's
        other tread, a rise away, and most of a riser's points out; 0.05 instead: d455
        test DE 24.9 -> 25.8 mm, FP 30 -> 33 %; seed-300 set DE 26.6 -> 25.4, FP 22 -> 23).

    Measurement correction (paper Eq. 7/8)
      correction: "auto" (tread + riser normals when a riser is found, else PCA of the tread
        centres), "tread_riser" (tread + riser; without a riser only the tread normal is
        aligned, minimal rotation), "pca" (tread normal + PCA of the centres), "gravity"
        (the caller's `up` + riser or PCA ascent direction), "none" (identity: the paper's
        uncorrected baseline, meaningful in the camera optical frame only).
      up_source: the stair's up axis from the tread planes: "pooled" (one normal fitted to
        all consistent treads at once, from the sum of their scatter matrices) or "nearest"
        (the nearest tread's normal only, as the paper).
      normal_consensus_deg: treads whose normal is further than this from the nearest
        tread's are left out of the pooled up estimate.
      up_max_dev_deg: when `up` is given (an IMU's gravity-up, about a degree off) and the
        treads' up axis is further than this from it, the treads' fit failed (far, narrow
        descending strips; an L-turn's flights mixed): the given up is used instead, with a
        note (0 turns this off; the shipped net's d455 test frames, off -> on with all
        else default: HE 8.7 -> 5.9 mm, NE 0.9989 -> 0.9997, DE 18.3 -> 17.1; seed-300 set
        HE 7.3 -> 5.3, DE 12.4 -> 11.6; 3 deg instead gave HE 4.8 / 4.3 before the
        forward axis check, i.e. mostly the IMU's up, which is correction "gravity").
      forward_max_dev_deg: the ascent axis (PCA of the tread centres, also the riser
        search's reference) is replaced by the treads' depth axis (`correction.shape_forward`:
        the minor axis of their summed, per-tread normalised horizontal scatter) when they
        are further apart than this (0 turns this off): a net that labels part of each far
        tread moves the centres across the flight and turns their line (the shipped net's
        d455 sets, off -> on: test DE 18.1 -> 17.1 mm, seed-300 DE 24.0 -> 11.6, FP 14 -> 15
        %; oracle labels DE 17.3 -> 16.5 / 19.7 -> 13.8).
      riser_min_points: fewest label-0 candidate points (and plane inliers) for a riser.
      riser_margin_frac: candidate riser points must lie inside the height band between two
        tread heights shrunk by this fraction of the rise at each end (keeps tread edges,
        floor and nosing pixels out).
      riser_lateral_margin_m: candidates must lie within the treads' lateral extent widened
        by this much.
      riser_max_tilt_deg: a riser plane's normal must be within this of horizontal.
      riser_max_yaw_deg: ... and within this of the ascent direction from the tread centres
        (rejects side walls and stringers, which are vertical too).
      riser_min_inlier_ratio: a riser plane must explain this fraction of its candidates.
      riser_max_candidates: how many risers (nearest first) to try.
      tread_normals: each tread's reported normal (Tread.normal, the navigation list):
        "shared" (the corrected frame's up axis, StairModel.up: the pooled fit of the
        consistent treads, or gravity; treads of one flight are parallel, and a far tread's
        own fit tilts by several degrees with the depth noise at 2-3 m) or "fit" (each
        tread's own plane). Tread.fit_normal always holds the own fit (compare the two to
        spot a tilted surface: "shared" reports even a tread far off the flight's up as
        level; keeping the own fit for treads more than normal_consensus_deg off measured
        worse, seed-300 set NE 0.9988 -> 0.9974, as those are mostly noisy far treads).
        Without a correction (correction "none", or nothing to correct from) the own fit
        is reported.

    Tread completion (simstairs.modeling.completion; after the correction)
      complete_treads: look for the treads the labels missed where the flight puts them: a
        gap in the step indices, and before step 1 when `model_stairs` is given the camera's
        height and the first tread is >= 1.6 rises from the stand surface (the net calls a
        low near step 1 floor). Found treads have label 0. The shipped net's d455 test
        frames, off -> on: FN 13 -> 11 %, CPE 64 -> 55 mm, DE 16.8 -> 17.1, FP unchanged;
        seed-300 set unchanged; the sample's own labels unchanged.
      complete_band_frac, complete_band_max_m: the points within min(frac x rise, max) of
        the predicted height ...
      complete_lateral_margin_m: ... within the treads' lateral extent (5-95 %) widened by
        this, within half a going of the predicted position along the flight; their largest
        connected patch (grow_cell_m cells) must hold >= min_points,
      complete_min_depth_frac: ... reach this fraction of the going along the flight (not a
        riser's strip),
      complete_max_surface_m: ... belong to a flat surface no deeper than this, and
      complete_front_m, complete_front_frac: ... not run on towards the robot at the same
        height (fewer free points over complete_front_m beyond its near edge than
        complete_front_frac x its own density gives): a floor or landing does.

    Tread growing (simstairs.modeling.growing; after the correction, before the parameters)
      grow_treads: extend each tread over the label-0 points of its own plane that connect
        to its inliers across the flight (a net often labels only part of a far tread; the
        shipped net's d455 test frames, off -> on: FP 25 -> 23 %, CPE 59 -> 55 mm; seed-300
        set FP 19 -> 15, CPE 41 -> 30). Without a correction there is no lateral axis, and
        nothing grows.
      grow_band_m: the points must lie within this distance of the tread's plane ...
      grow_cell_m: ... connect to the inliers through occupied grid cells of this size in
        the (lateral, forward) plane (8-connected) ...
      grow_forward_margin_m: ... and lie within the inliers' forward extent (their
        edge_percentile and 100 - edge_percentile percentiles) widened by this much. Growth
        is lateral: forward the plane runs into a side wall's band, the landing, risers.
      grow_min_extension_m: a tread grows only when the joining points widen it by at
        least this much (a tread labelled across gains only its risers' and side faces'
        stray points; with the sample's own labels growing anyway took test FP 1 -> 6 %).

    Parameters (simstairs.modeling.lattice)
      estimator: "lattice" (the global staircase fit: h and d as the spacing of the lattice
        of tread heights, nosing edges and risers, with the integers the fit assigns; treads
        off the lattice are left out) or "paper" (the median of the paper's Eq. 5/6 over
        consecutive pairs of centres, the labels' indices as they are). The per-pair values
        of the paper (centres) and of the edge method are reported either way.
      edge_percentile: percentile (0-50) of a tread's points along the flight that marks its
        nosing (the side facing the lower steps); a few percent is robust to single stray
        points while staying on the edge.
    """

    min_points: int = 30
    split_gap_m: float = 0.05
    split_sparse_frac: float = 0.01
    split_min_frac: float = 0.1
    plane_method: str = "numpy"
    plane_dist_m: float = 0.01
    ransac_iters: int = 100
    ransac_confidence: float = 0.999999
    ransac_score_points: int = 1024
    refine_iters: int = 2
    plane_space: str = "auto"
    disparity_trim: float = 3.0
    disparity_band_m: float = 0.02
    correction: str = "auto"
    up_source: str = "pooled"
    normal_consensus_deg: float = 10.0
    up_max_dev_deg: float = 5.0
    up_sigma_deg: float = 1.0
    forward_max_dev_deg: float = 10.0
    riser_min_points: int = 30
    riser_margin_frac: float = 0.15
    riser_lateral_margin_m: float = 0.05
    riser_max_tilt_deg: float = 15.0
    riser_max_yaw_deg: float = 40.0
    riser_min_inlier_ratio: float = 0.5
    riser_max_candidates: int = 3
    tread_normals: str = "shared"
    complete_treads: bool = True
    complete_band_frac: float = 0.35
    complete_band_max_m: float = 0.05
    complete_min_depth_frac: float = 0.25
    complete_lateral_margin_m: float = 0.1
    complete_max_surface_m: float = 0.6
    complete_front_m: float = 0.25
    complete_front_frac: float = 0.3
    grow_treads: bool = True
    grow_band_m: float = 0.02
    grow_cell_m: float = 0.08
    grow_forward_margin_m: float = 0.0
    grow_min_extension_m: float = 0.15
    estimator: str = "lattice"
    edge_percentile: float = 2.0

    def __post_init__(self) -> None:
        validate_config(self)


def validate_config(cfg: ModelingConfig) -> None:
    """Raise ValueError naming the field and value when `cfg` holds an invalid setting."""
    choices = {
        "plane_method": PLANE_METHODS,
        "correction": CORRECTIONS,
        "up_source": UP_SOURCES,
        "estimator": ESTIMATORS,
        "tread_normals": TREAD_NORMALS,
        "plane_space": PLANE_SPACES_CFG,
    }
    for name, allowed in choices.items():
        value = getattr(cfg, name)
        if value not in allowed:
            raise ValueError(f"ModelingConfig.{name} must be one of {allowed}; got {value!r}")
    if not (isinstance(cfg.edge_percentile, (int, float)) and 0 <= cfg.edge_percentile <= 50):
        raise ValueError(f"ModelingConfig.edge_percentile must be in [0, 50]; got {cfg.edge_percentile!r}")
    positive_int = ("min_points", "ransac_iters", "ransac_score_points", "riser_min_points")
    for name in positive_int:
        value = getattr(cfg, name)
        if not isinstance(value, int) or isinstance(value, bool) or value < 1:
            raise ValueError(f"ModelingConfig.{name} must be an int >= 1; got {value!r}")
    for name in ("refine_iters", "riser_max_candidates"):
        value = getattr(cfg, name)
        if not isinstance(value, int) or isinstance(value, bool) or value < 0:
            raise ValueError(f"ModelingConfig.{name} must be an int >= 0; got {value!r}")
    positive_float = ("split_gap_m", "plane_dist_m", "normal_consensus_deg", "disparity_trim",
                      "disparity_band_m", "riser_max_tilt_deg", "riser_max_yaw_deg",
                      "grow_band_m", "grow_cell_m")
    for name in positive_float:
        value = getattr(cfg, name)
        if not (isinstance(value, (int, float)) and value > 0):
            raise ValueError(f"ModelingConfig.{name} must be > 0; got {value!r}")
    if cfg.disparity_band_m < cfg.plane_dist_m:
        raise ValueError(f"ModelingConfig.disparity_band_m must be >= plane_dist_m "
                         f"({cfg.plane_dist_m!r}); got {cfg.disparity_band_m!r}")
    if not (isinstance(cfg.ransac_confidence, (int, float)) and 0 < cfg.ransac_confidence < 1):
        raise ValueError(
            f"ModelingConfig.ransac_confidence must be in (0, 1); got {cfg.ransac_confidence!r}")
    for name in ("split_sparse_frac", "split_min_frac", "riser_margin_frac",
                 "riser_min_inlier_ratio"):
        value = getattr(cfg, name)
        if not (isinstance(value, (int, float)) and 0 <= value < 1):
            raise ValueError(f"ModelingConfig.{name} must be in [0, 1); got {value!r}")
    for name in ("grow_treads", "complete_treads"):
        if not isinstance(getattr(cfg, name), bool):
            raise ValueError(f"ModelingConfig.{name} must be true or false; got "
                             f"{getattr(cfg, name)!r}")
    for name in ("up_max_dev_deg", "forward_max_dev_deg"):
        dev = getattr(cfg, name)
        if not (isinstance(dev, (int, float)) and not isinstance(dev, bool) and 0 <= dev < 90):
            raise ValueError(f"ModelingConfig.{name} must be in [0, 90); got {dev!r}")
    non_negative = ("riser_lateral_margin_m", "grow_forward_margin_m", "grow_min_extension_m",
                    "complete_band_frac", "complete_band_max_m", "complete_min_depth_frac",
                    "complete_lateral_margin_m", "complete_max_surface_m", "complete_front_m",
                    "complete_front_frac")
    for name in non_negative:
        value = getattr(cfg, name)
        if not (isinstance(value, (int, float)) and not isinstance(value, bool) and value >= 0):
            raise ValueError(f"ModelingConfig.{name} must be >= 0; got {value!r}")


def as_config(cfg: object) -> ModelingConfig:
    """Accept a ModelingConfig, None (defaults) or any mapping (e.g. an OmegaConf DictConfig)."""
    return coerce_config(ModelingConfig, cfg, validate_config)
