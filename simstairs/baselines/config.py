"""Structured config of the learning-free tread segmenter (schema and single source of defaults).

`BaselineConfig` is a plain dataclass of primitives, usable as a Hydra/OmegaConf structured
config (`OmegaConf.structured(BaselineConfig)`); `conf/baseline/default.yaml` mirrors these
defaults as a named preset.
"""

from __future__ import annotations

from dataclasses import dataclass

from simstairs.geometry import PRIORS

from simstairs.validation import check_ints, check_numbers, coerce_config

__all__ = ["BaselineConfig", "PLANE_METHODS", "NORMAL_BACKENDS", "as_config", "validate_config"]

PLANE_METHODS = ("height", "ransac")
NORMAL_BACKENDS = ("auto", "open3d", "scipy")


@dataclass
class BaselineConfig:
    """Parameters of `simstairs.baselines.segment_baseline` (metres; degrees where `_deg`).

    Names in lower case are the config's fields; those in CAPITALS are module constants of
    `simstairs.baselines.config` (the numbers the stages use internally, each in one place).

    Points and normals
      voxel_size_m: voxel down-sampling before normals and plane extraction (every input
        point still gets a label: it inherits its voxel's); 0 disables it. The default 0
        keeps full resolution (a 10k-point frame is already sparse at range).
      normal_knn: neighbours per point for the PCA normal.
      normal_radius_m: ... and only neighbours within this radius (Open3D hybrid search);
        fewer than 3 neighbours leave the normal undefined (the point is no tread candidate).
      normal_backend: "open3d" (`estimate_normals`, KD-tree in C++), "scipy" (cKDTree +
        batched numpy eigen-solve), or "auto" (Open3D when importable).

    Up axis (only used when the caller passes up=None)
      UP_PRIOR_DEG: up is searched among normals within this angle of the camera's up axis
        (-y of the optical frame): a robot camera pitches at most ~60 deg down and rolls a
        few degrees, so the true up lies inside a 75 deg cone about -y.
      UP_MAX_ROLL_DEG: ... and rolled at most this far about the optical axis (the angle of
        up's image-plane part from -y): a side wall seen by a camera pitched steeply down
        faces it from inside the cone, but at a roll no standing robot has.
      UP_SUPPORT_DEG: a candidate up direction is supported by the point normals within
        this angle of it; the best supported candidate wins (ties: the closer to -y).
      UP_CANDIDATES: how many point normals (randomly drawn from the cone) are tried.

    Tread candidates and planes
      plane_method: "height" (default): candidates (normal within `MAX_NORMAL_TILT_DEG` of
        up) are clustered by height along up with a 1-D histogram (peaks at least
        `min_peak_sep_m` apart, points within `height_tol_m` of a peak: a one-point
        RANSAC in height). "ransac": Open3D `segment_plane` run iteratively on the
        candidates (largest plane first, at most `MAX_PLANES`; a winner tilted by more
        than `MAX_PLANE_TILT_DEG`, typically the slope plane through all nosings, is split
        back into its heights). Either way each plane is then fitted with its normal fixed
        to up: its height is the mean of the cluster points within `dist_m`.
      MAX_NORMAL_TILT_DEG: a point is a tread candidate when its normal is within this
        angle of up (estimated normals on a D455 cloud scatter by 10-20 deg at range).
      height_bin_m: histogram bin of the height clustering.
      height_tol_m: candidates within this of a height peak belong to its cluster.
      min_peak_sep_m: two height peaks closer than this are one surface (the weaker peak
        is suppressed); must stay below the least rise (StairPriors.rise_m).
      dist_m: inlier threshold of the plane fits (point-to-plane distance; also Open3D
        RANSAC's).
      ransac_iters: RANSAC hypotheses per plane ("ransac" method).
      MAX_PLANES: most planes the "ransac" method extracts.
      min_plane_points: a plane with fewer inliers (or a final label with fewer points) is
        dropped.
      MAX_PLANE_TILT_DEG: "ransac" method: a RANSAC plane is horizontal (kept as one
        level) when its normal is within this angle of up.

    Assigning points to a plane (the labels)
      ASSIGN_SIGMA, ASSIGN_MIN_M: a point belongs to a plane when its distance to the plane
        is within max(ASSIGN_MIN_M, ASSIGN_SIGMA * the robust (MAD) spread of the plane's
        candidates) (a noise-scaled band: tight on clean data, so little of the risers and
        slab sides below a tread's edges gets in), ...
      ASSIGN_MAX_FRAC: ... capped at this fraction of the height gap to the nearest other
        plane (bands of two planes never overlap) ...
      ASSIGN_MAX_TILT_DEG: ... when its normal is within this angle of up (or undefined;
        looser than MAX_NORMAL_TILT_DEG so edge points count, strict enough to keep riser
        and wall points out) ...
      FOOTPRINT_CELL_M: ... and when it falls in the plane's horizontal footprint: the grid
        cells of this size holding the plane's inliers, dilated by one cell.

    Which surfaces are steps, and their order: `simstairs.ordering.surfaces` (its numbers
    are documented there); then
      complete_steps: look for missed steps where the staircase found so far predicts them
        (gaps inside the flight and beyond its last step; `complete.complete_steps`): far
        treads on a noisy cloud often have too few points with a usable normal to form a
        plane of their own.
    """

    voxel_size_m: float = 0.0
    normal_knn: int = 10
    normal_radius_m: float = 0.1
    normal_backend: str = "auto"
    plane_method: str = "height"
    height_bin_m: float = 0.005
    height_tol_m: float = 0.03
    min_peak_sep_m: float = 0.04
    dist_m: float = 0.015
    ransac_iters: int = 100
    min_plane_points: int = 30
    complete_steps: bool = True

    def __post_init__(self) -> None:
        validate_config(self)


# the segmenter's internal numbers (documented in BaselineConfig's docstring)
UP_PRIOR_DEG = 75.0
UP_MAX_ROLL_DEG = 30.0
UP_SUPPORT_DEG = 10.0
UP_CANDIDATES = 200
MAX_NORMAL_TILT_DEG = 25.0
MAX_PLANES = 15
MAX_PLANE_TILT_DEG = 10.0
ASSIGN_SIGMA = 2.5
ASSIGN_MIN_M = 0.006
ASSIGN_MAX_FRAC = 0.45
ASSIGN_MAX_TILT_DEG = 60.0
FOOTPRINT_CELL_M = 0.05


def _bad(name: str, value: object, why: str) -> ValueError:
    return ValueError(f"BaselineConfig.{name} {why}; got {value!r}")


def validate_config(cfg: BaselineConfig) -> None:
    """Raise ValueError naming the field and value when `cfg` holds an invalid setting."""
    for name, allowed in (("plane_method", PLANE_METHODS), ("normal_backend", NORMAL_BACKENDS)):
        value = getattr(cfg, name)
        if value not in allowed:
            raise _bad(name, value, f"must be one of {allowed}")
    check_ints(cfg, ("normal_knn", "ransac_iters", "min_plane_points"), owner="BaselineConfig")
    if cfg.normal_knn < 3:
        raise _bad("normal_knn", cfg.normal_knn, "must be >= 3 (a plane needs 3 points)")
    check_numbers(cfg, ("normal_radius_m", "height_bin_m", "height_tol_m", "min_peak_sep_m",
                        "dist_m"), gt=0, owner="BaselineConfig")
    check_numbers(cfg, ("voxel_size_m",), ge=0, owner="BaselineConfig")
    if not isinstance(cfg.complete_steps, bool):
        raise _bad("complete_steps", cfg.complete_steps, "must be a bool")
    if cfg.min_peak_sep_m >= PRIORS.rise_m[0]:
        raise _bad("min_peak_sep_m", cfg.min_peak_sep_m,
                   f"must be below the least rise (StairPriors.rise_m[0] = {PRIORS.rise_m[0]}), "
                   f"or steps would merge")


def as_config(cfg: object) -> BaselineConfig:
    """Accept a BaselineConfig, None (defaults) or any mapping (e.g. an OmegaConf DictConfig)."""
    return coerce_config(BaselineConfig, cfg, validate_config)
