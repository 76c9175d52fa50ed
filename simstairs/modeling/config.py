"""Structured config for stair modeling (the schema and single source of defaults).

`ModelingConfig` is a plain dataclass of primitives so Hydra/OmegaConf can use it as a
structured-config schema (`OmegaConf.structured(ModelingConfig)`); YAML presets under
`conf/model/` only override these values. The numbers the stages use internally (RANSAC
stopping, split densities, riser search bands, lattice tolerances) are module constants
beside the code that uses them; the building-code ranges are `simstairs.geometry.StairPriors`.
Measured choices: docs/decisions.md.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from simstairs.validation import check_ints, check_numbers, coerce_config

from .planes import PLANE_SPACES
from .refine import build_refinements, default_refine

PLANE_METHODS = ("numpy", "open3d")
CORRECTIONS = ("auto", "tread_riser", "pca", "gravity", "none")
PLANE_SPACES_CFG = ("auto",) + PLANE_SPACES
ESTIMATORS = ("lattice", "paper")


@dataclass
class ModelingConfig:
    """Parameters of `simstairs.modeling.model_stairs` (metres, degrees where named `_deg`).

    Grouping
      min_points: a label group (or a split piece of one) with fewer points is dropped.
      split_gap_m: a group is split where the histogram of its points' heights along its
        plane normal has an (almost) empty run at least this long (two treads merged under
        one label are a rise, >= ~0.1 m, apart).

    Plane fit
      plane_method: "numpy" (vectorised RANSAC) or "open3d" (`segment_plane`).
      plane_dist_m: RANSAC inlier threshold (point-to-plane distance).
      ransac_iters: most hypotheses per plane (3-point samples); both back ends stop early
        once an all-inlier sample has been drawn with near certainty.
      plane_space: the least-squares refit: "euclidean" (total least squares, any frame),
        "disparity" (least squares of 1/z over the pixel coordinates: the maximum-likelihood
        plane for a stereo camera's points in its own optical frame) or "auto": disparity
        when `model_stairs` is told the points are in the camera frame and all have z > 0.

    Measurement correction (paper Eq. 7/8)
      correction: "auto" (tread + riser normals when a riser is found, else the ascent axis
        from the nosing edges, the treads' shape or the centres), "tread_riser" (without a
        riser only the tread normal is aligned), "pca" (tread normal + the ascent axis, no
        riser), "gravity" (the caller's `up` + that ascent axis), "none" (identity: the
        paper's uncorrected baseline, meaningful in the camera optical frame only).
      normal_consensus_deg: treads whose normal is further than this from the best
        supported tread's are left out of the pooled up axis, and a piece whose plane is
        further than this from the stair's up is refitted to its level.
      up_max_dev_deg: the treads' up further than this from the independent ones (an
        IMU's `up` and, in a depth camera's frame, the floor or landing, combined) is a
        failed tread fit: the independent one is used (0 turns the check off).
      up_sigma_deg: the error (1 sigma) of an IMU's `up`, by which it is combined with the
        treads' up (inverse variance).

    Parameters
      estimator: "lattice" (the global staircase fit, `lattice`: h and d as the spacing of
        the lattice of tread heights, nosing edges, back edges and risers; treads off it
        left out) or "paper" (the median of the paper's Eq. 5/6 over consecutive pairs of
        centres, the labels' indices as they are). The per-pair values of the paper and of
        the edge method are reported either way.
      edge_percentile: percentile (0-50) of a tread's points along the flight that marks an
        edge (its nosing, its back); a few percent is robust to single stray points.

    Refinements
      refine: ordered list of optional steps after the correction, each {name, fields}
        (`simstairs.modeling.refine`: complete, grow); [] is the core alone.
    """

    min_points: int = 30
    split_gap_m: float = 0.05
    plane_method: str = "numpy"
    plane_dist_m: float = 0.01
    ransac_iters: int = 100
    plane_space: str = "auto"
    correction: str = "auto"
    normal_consensus_deg: float = 10.0
    up_max_dev_deg: float = 5.0
    up_sigma_deg: float = 1.0
    estimator: str = "lattice"
    edge_percentile: float = 2.0
    refine: list[dict[str, Any]] = field(default_factory=default_refine)

    def __post_init__(self) -> None:
        validate_config(self)


def validate_config(cfg: ModelingConfig) -> None:
    """Raise ValueError naming the field and value when `cfg` holds an invalid setting."""
    choices = {
        "plane_method": PLANE_METHODS,
        "correction": CORRECTIONS,
        "estimator": ESTIMATORS,
        "plane_space": PLANE_SPACES_CFG,
    }
    for name, allowed in choices.items():
        value = getattr(cfg, name)
        if value not in allowed:
            raise ValueError(f"ModelingConfig.{name} must be one of {allowed}; got {value!r}")
    check_numbers(cfg, ("edge_percentile",), ge=0, le=50)
    check_ints(cfg, ("min_points", "ransac_iters"))
    check_numbers(cfg, ("split_gap_m", "plane_dist_m", "normal_consensus_deg", "up_sigma_deg"),
                  gt=0)
    check_numbers(cfg, ("up_max_dev_deg",), ge=0, lt=90)
    build_refinements(cfg.refine)


def as_config(cfg: object) -> ModelingConfig:
    """Accept a ModelingConfig, None (defaults) or any mapping (e.g. an OmegaConf DictConfig)."""
    return coerce_config(ModelingConfig, cfg, validate_config)
