"""Training-time point-cloud augmentations (paper III.A; docs/design.md §7). numpy only.

A `PointSample` carries a cloud and its per-point arrays; every transform returns a new
sample with all per-point arrays (points, labels, cls, normals) kept aligned. Each transform
is built from a plain config dataclass (the structured-config schema of one list entry) and
applies itself with its probability `prob`:

    name     config          what it does
    rrs      RRSConfig       Randomly Remove Steps: removes all points of some whole treads
    rrns     RRNSConfig      Randomly Remove Non-Steps: removes the riser points or all non-step points
    rbs      RBSConfig       Random Ball Sampler: removes the points inside a sphere
    rgp      RGPConfig       Random Gaussian Perturbation: small per-point jitter
    rrpg     RRPGConfig      Randomly Remove Points within Groups: per-step downsampling
    rotate_up RotateUpConfig rotation about the gravity-up axis (points and normals)
    tilt_up  TiltUpConfig    an IMU's attitude error: the up the net is given is tilted
    scale    ScaleConfig     uniform scaling
    resample ResampleConfig  to a fixed point count (the net's input size)

In YAML (Hydra) a pipeline is a list of dicts, each a `name` plus that transform's fields:

    augment:
      - {name: rrs, prob: 0.5, sigma: 1.0}
      - {name: rgp, sigma_m: 0.003}
      - {name: resample, n_points: 4096}

`build_augmentations(list)` validates every entry against its dataclass (unknown name or
field -> ValueError naming it) and returns a `Compose`. Entries may also be the config
dataclasses themselves. Every random choice uses the `rng` passed to `__call__`, and every
transform draws its `prob` coin first, so a seed reproduces a sample exactly.

Label convention: the paper's labels (0 non-step, k = step order). Removing treads (RRS)
does NOT renumber the remaining ones: a label is the step's physical order from the robot,
which a missing (unseen) tread does not change, and the modelling stage divides centre
differences by the label difference N(n, p) (paper Eq. 5-6) precisely so that it can cope
with missing treads; renumbering would teach the net to count visible treads and give wrong
step heights and depths downstream.

Removal transforms never empty a cloud: a removal that would leave fewer than
`MIN_POINTS` points is skipped (the sample is returned unchanged).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Callable, ClassVar, Iterable, Sequence

import numpy as np

from simstairs.validation import check_int, check_number

__all__ = [
    "PointSample", "MIN_POINTS", "RISER", "RRSConfig", "RRNSConfig", "RBSConfig", "RGPConfig",
    "RRPGConfig", "RotateUpConfig", "TiltUpConfig", "ScaleConfig", "ResampleConfig", "RRS",
    "RRNS", "RBS", "RGP", "RRPG", "RotateUp", "TiltUp", "Scale", "Resample", "Compose",
    "AUGMENTATIONS", "build_augmentations", "paper_augmentations", "tilted_up",
]

#: semantic class of riser points (docs/design.md §3)
RISER = 3
#: removal transforms that would leave fewer points are skipped
MIN_POINTS = 32


# --------------------------------------------------------------------------- the sample


@dataclass(frozen=True)
class PointSample:
    """One training cloud.

    points (N, 3) float32 metres (camera frame); labels (N,) int16 paper labels 0..K;
    cls (N,) uint8 semantic class (0 other, 1 floor, 2 tread, 3 riser, 4 side) or None;
    normals (N, 3) float32 unit normals (exact or estimated) or None; up (3,) float64 unit
    gravity-up vector in the cloud's frame.
    """

    points: np.ndarray
    labels: np.ndarray
    cls: np.ndarray | None = None
    normals: np.ndarray | None = None
    up: np.ndarray = dataclasses.field(default_factory=lambda: np.array([0.0, -1.0, 0.0]))

    def __post_init__(self) -> None:
        pts = np.asarray(self.points, dtype=np.float32)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise ValueError(f"PointSample.points must have shape (N, 3), got {pts.shape}")
        n = pts.shape[0]
        lab = np.asarray(self.labels, dtype=np.int16)
        if lab.shape != (n,):
            raise ValueError(f"PointSample.labels must have shape ({n},), got {lab.shape}")
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "labels", lab)
        if self.cls is not None:
            c = np.asarray(self.cls, dtype=np.uint8)
            if c.shape != (n,):
                raise ValueError(f"PointSample.cls must have shape ({n},), got {c.shape}")
            object.__setattr__(self, "cls", c)
        if self.normals is not None:
            nr = np.asarray(self.normals, dtype=np.float32)
            if nr.shape != (n, 3):
                raise ValueError(f"PointSample.normals must have shape ({n}, 3), got {nr.shape}")
            object.__setattr__(self, "normals", nr)
        up = np.asarray(self.up, dtype=np.float64).reshape(-1)
        nu = np.linalg.norm(up) if up.shape == (3,) else 0.0
        if not nu > 0:
            raise ValueError(f"PointSample.up must be a non-zero 3-vector, got {self.up!r}")
        object.__setattr__(self, "up", up / nu)

    @property
    def num_points(self) -> int:
        return int(self.points.shape[0])

    def take(self, idx: np.ndarray) -> "PointSample":
        """The sample restricted to / reindexed by `idx` (bool mask or integer indices);
        all per-point arrays move together."""
        return PointSample(self.points[idx], self.labels[idx],
                           None if self.cls is None else self.cls[idx],
                           None if self.normals is None else self.normals[idx], self.up)

    def replace(self, **kw: Any) -> "PointSample":
        return dataclasses.replace(self, **kw)

    @classmethod
    def from_cloud(cls, cloud: Any) -> "PointSample":
        """From a `simstairs.sensor.cloud.LabeledCloud` (or anything with points, label,
        cls, normals, up_cam)."""
        return cls(cloud.points, cloud.label, cloud.cls, cloud.normals, cloud.up_cam)


def _keep(sample: PointSample, keep: np.ndarray) -> PointSample:
    """The sample with only `keep` (bool mask); unchanged if that leaves < MIN_POINTS."""
    if keep.all() or int(keep.sum()) < min(MIN_POINTS, sample.num_points):
        return sample
    return sample.take(keep)


# --------------------------------------------------------------------------- configs


@dataclass
class RRSConfig:
    """Randomly Remove Steps. With probability `prob`, draw `num_draws` tread labels
    ~ N(mu = median of the step labels present, sigma) (rounded, clipped to the present
    range); the distinct drawn labels that are present lose ALL their points (their tread
    points; risers and other points stay). `num_draws` is uniform in [1, max_draws].
    At least `min_keep` treads always remain. Labels are not renumbered (module docstring)."""

    name: ClassVar[str] = "rrs"
    #: probability of applying (the paper's "probability threshold")
    prob: float = 0.5
    #: standard deviation of the drawn tread labels around the median step, in steps
    sigma: float = 1.0
    #: at most this many labels drawn (so at most this many treads removed)
    max_draws: int = 2
    #: never remove treads below this many remaining
    min_keep: int = 1


@dataclass
class RRNSConfig:
    """Randomly Remove Non-Steps. With probability `prob`: with probability `riser_prob`
    remove the riser points (cls == 3; simulates open industrial stairs without risers),
    otherwise remove all non-step points (labels == 0). A sample without `cls` falls back to
    no change in the riser case."""

    name: ClassVar[str] = "rrns"
    prob: float = 0.3
    #: given the transform fires, probability of the riser mode (else the non-step mode)
    riser_prob: float = 0.5


@dataclass
class RBSConfig:
    """Random Ball Sampler. With probability `prob`, remove the points within `radius_m` of
    a centre picked uniformly among the cloud's points (keep those farther than the radius);
    `count` balls in turn."""

    name: ClassVar[str] = "rbs"
    prob: float = 0.5
    #: fixed sphere radius, metres
    radius_m: float = 0.15
    #: number of spheres removed when it fires
    count: int = 1


@dataclass
class RGPConfig:
    """Random Gaussian Perturbation. With probability `prob`, add to each point an
    isotropic N(0, sigma_m^2) offset per axis, clipped to +-clip_m (normals unchanged)."""

    name: ClassVar[str] = "rgp"
    prob: float = 1.0
    #: per-axis jitter standard deviation, metres (the paper: "tiny"; 2-5 mm)
    sigma_m: float = 0.003
    #: per-axis offset clip, metres
    clip_m: float = 0.01


@dataclass
class RRPGConfig:
    """Randomly Remove Points within Groups. With probability `prob`, each step label k with
    n_k points keeps t_k = clip(round(N(coef * n_k, (sigma_rel * coef * n_k)^2)), min_keep,
    n_k) of them, chosen at random: a downsampling coefficient times a high-variance
    Gaussian count per step. Labels never change; non-step points are kept (or downsampled
    the same way with `include_non_step`)."""

    name: ClassVar[str] = "rrpg"
    prob: float = 0.5
    #: downsampling coefficient (mean kept fraction)
    coef: float = 0.6
    #: relative standard deviation of the kept count (high variance)
    sigma_rel: float = 0.5
    #: every step present keeps at least this many points
    min_keep: int = 1
    #: also downsample the non-step points (label 0) as a group
    include_non_step: bool = False


@dataclass
class RotateUpConfig:
    """With probability `prob`, rotate points and normals by an angle uniform in
    +-max_angle_deg about the gravity-up axis through `pivot` ("origin" = the camera, i.e.
    a camera yaw; "centroid" = the cloud's centroid). Heights along up are unchanged; cached
    PointNet++ indices stay valid."""

    name: ClassVar[str] = "rotate_up"
    prob: float = 1.0
    max_angle_deg: float = 30.0
    pivot: str = "origin"


@dataclass
class TiltUpConfig:
    """With probability `prob`, replace the sample's gravity-up by one tilted by a Gaussian
    angle of std `sigma_deg` about each horizontal axis (`tilted_up`): a robot's IMU up is
    off by about a degree, and a net that aligns clouds by it must not depend on it being
    exact. Points, normals and labels are unchanged."""

    name: ClassVar[str] = "tilt_up"
    prob: float = 1.0
    sigma_deg: float = 1.0


@dataclass
class ScaleConfig:
    """With probability `prob`, scale points by a factor uniform in [low, high] about the
    origin (normals unchanged)."""

    name: ClassVar[str] = "scale"
    prob: float = 0.5
    low: float = 0.9
    high: float = 1.1


@dataclass
class ResampleConfig:
    """Resample to exactly `n_points` (random subset without replacement, or all points plus
    random repeats when the cloud is smaller), in random order. Applied with `prob` (1)."""

    name: ClassVar[str] = "resample"
    n_points: int = 4096
    prob: float = 1.0


# --------------------------------------------------------------------------- transforms


class _Transform:
    cfg: Any

    def __init__(self, cfg: Any):
        self.cfg = cfg
        self._validate()

    def _validate(self) -> None:
        check_number(self.cfg.prob, f"augment {self.cfg.name}: prob", ge=0, le=1)

    def __call__(self, sample: PointSample, rng: np.random.Generator) -> PointSample:
        if rng.random() >= self.cfg.prob:
            return sample
        return self.apply(sample, rng)

    def apply(self, sample: PointSample, rng: np.random.Generator) -> PointSample:
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.cfg})"


class RRS(_Transform):
    def _validate(self) -> None:
        super()._validate()
        c = self.cfg
        if c.sigma < 0 or c.max_draws < 1 or c.min_keep < 0:
            raise ValueError(f"augment rrs: needs sigma >= 0, max_draws >= 1, min_keep >= 0; got {c}")

    def apply(self, sample: PointSample, rng: np.random.Generator) -> PointSample:
        c = self.cfg
        present = np.unique(sample.labels[sample.labels > 0])
        if present.size <= c.min_keep:
            return sample
        k = int(rng.integers(1, c.max_draws + 1))
        draws = np.rint(rng.normal(float(np.median(present)), c.sigma, size=k))
        draws = np.clip(draws, present[0], present[-1]).astype(np.int64)
        chosen = np.intersect1d(draws, present)
        chosen = chosen[: present.size - c.min_keep]
        if chosen.size == 0:
            return sample
        return _keep(sample, ~np.isin(sample.labels, chosen))


class RRNS(_Transform):
    def _validate(self) -> None:
        super()._validate()
        check_number(self.cfg.riser_prob, "augment rrns: riser_prob", ge=0, le=1)

    def apply(self, sample: PointSample, rng: np.random.Generator) -> PointSample:
        if rng.random() < self.cfg.riser_prob:
            if sample.cls is None:
                return sample
            return _keep(sample, sample.cls != RISER)
        return _keep(sample, sample.labels != 0)


class RBS(_Transform):
    def _validate(self) -> None:
        super()._validate()
        if self.cfg.radius_m <= 0 or self.cfg.count < 1:
            raise ValueError(f"augment rbs: needs radius_m > 0 and count >= 1, got {self.cfg}")

    def apply(self, sample: PointSample, rng: np.random.Generator) -> PointSample:
        r2 = float(self.cfg.radius_m) ** 2
        for _ in range(self.cfg.count):
            centre = sample.points[int(rng.integers(sample.num_points))].astype(np.float64)
            d2 = ((sample.points - centre) ** 2).sum(axis=1)
            sample = _keep(sample, d2 > r2)
        return sample


class RGP(_Transform):
    def _validate(self) -> None:
        super()._validate()
        if self.cfg.sigma_m < 0 or self.cfg.clip_m < 0:
            raise ValueError(f"augment rgp: needs sigma_m >= 0 and clip_m >= 0, got {self.cfg}")

    def apply(self, sample: PointSample, rng: np.random.Generator) -> PointSample:
        c = self.cfg
        off = np.clip(rng.normal(0.0, c.sigma_m, size=sample.points.shape), -c.clip_m, c.clip_m)
        return sample.replace(points=(sample.points + off).astype(np.float32))


class RRPG(_Transform):
    def _validate(self) -> None:
        super()._validate()
        c = self.cfg
        if not 0 < c.coef <= 1 or c.sigma_rel < 0 or c.min_keep < 1:
            raise ValueError(f"augment rrpg: needs 0 < coef <= 1, sigma_rel >= 0, min_keep >= 1; got {c}")

    def apply(self, sample: PointSample, rng: np.random.Generator) -> PointSample:
        c = self.cfg
        lab = sample.labels
        keep = np.ones(sample.num_points, dtype=bool)
        groups = np.unique(lab)
        for k in groups:
            if k == 0 and not c.include_non_step:
                continue
            idx = np.flatnonzero(lab == k)
            n = idx.size
            mean = c.coef * n
            t = int(np.clip(np.rint(rng.normal(mean, c.sigma_rel * mean)), min(c.min_keep, n), n))
            if t < n:
                drop = rng.choice(idx, n - t, replace=False)
                keep[drop] = False
        if keep.all():
            return sample
        return sample.take(keep)


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    a = axis / np.linalg.norm(axis)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * (k @ k)


class RotateUp(_Transform):
    def _validate(self) -> None:
        super()._validate()
        if self.cfg.pivot not in ("origin", "centroid"):
            raise ValueError(f"augment rotate_up: pivot must be 'origin' or 'centroid', got "
                             f"{self.cfg.pivot!r}")

    def apply(self, sample: PointSample, rng: np.random.Generator) -> PointSample:
        ang = np.deg2rad(rng.uniform(-self.cfg.max_angle_deg, self.cfg.max_angle_deg))
        rot = _rotation(sample.up, ang)
        pts = sample.points.astype(np.float64)
        piv = pts.mean(axis=0) if self.cfg.pivot == "centroid" else np.zeros(3)
        new = (pts - piv) @ rot.T + piv
        nrm = None if sample.normals is None else (sample.normals.astype(np.float64) @ rot.T)
        return sample.replace(points=new.astype(np.float32),
                              normals=None if nrm is None else nrm.astype(np.float32))


def tilted_up(up: np.ndarray, sigma_deg: float, rng: np.random.Generator) -> np.ndarray:
    """(3,) unit `up` tilted by Gaussian angles of std `sigma_deg` about two axes orthogonal
    to it (an IMU's roll / pitch error); sigma_deg = 0 returns the unit `up` unchanged."""
    u = np.asarray(up, dtype=np.float64)
    u = u / np.linalg.norm(u)
    if sigma_deg == 0:
        return u
    e1 = np.cross(u, np.eye(3)[int(np.argmin(np.abs(u)))])  # the axis least parallel to u
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(u, e1)
    tx, ty = np.tan(np.radians(sigma_deg) * rng.standard_normal(2))
    v = u + tx * e1 + ty * e2
    return v / np.linalg.norm(v)


class TiltUp(_Transform):
    def _validate(self) -> None:
        super()._validate()
        # tan() of the drawn angle stays far from 90
        check_number(self.cfg.sigma_deg, "augment tilt_up: sigma_deg", ge=0, lt=20)

    def apply(self, sample: PointSample, rng: np.random.Generator) -> PointSample:
        return sample.replace(up=tilted_up(sample.up, self.cfg.sigma_deg, rng))


class Scale(_Transform):
    def _validate(self) -> None:
        super()._validate()
        if not 0 < self.cfg.low <= self.cfg.high:
            raise ValueError(f"augment scale: needs 0 < low <= high, got {self.cfg}")

    def apply(self, sample: PointSample, rng: np.random.Generator) -> PointSample:
        s = rng.uniform(self.cfg.low, self.cfg.high)
        return sample.replace(points=(sample.points * np.float32(s)).astype(np.float32))


class Resample(_Transform):
    def _validate(self) -> None:
        super()._validate()
        check_int(self.cfg.n_points, "augment resample: n_points")

    def apply(self, sample: PointSample, rng: np.random.Generator) -> PointSample:
        n, m = sample.num_points, int(self.cfg.n_points)
        if n == 0:
            raise ValueError("augment resample: empty cloud")
        if n >= m:
            idx = rng.choice(n, m, replace=False)
        else:
            idx = rng.permutation(np.concatenate([np.arange(n), rng.choice(n, m - n, replace=True)]))
        return sample.take(idx)


class Compose:
    """Apply transforms in order: `Compose([...])(sample, rng)`."""

    def __init__(self, transforms: Sequence[Callable[[PointSample, np.random.Generator], PointSample]]):
        self.transforms = list(transforms)

    def __call__(self, sample: PointSample, rng: np.random.Generator) -> PointSample:
        for t in self.transforms:
            sample = t(sample, rng)
        return sample

    def __len__(self) -> int:
        return len(self.transforms)

    def __repr__(self) -> str:
        return f"Compose({self.transforms})"


# --------------------------------------------------------------------------- registry


#: name -> (config dataclass, transform class)
AUGMENTATIONS: dict[str, tuple[type, type[_Transform]]] = {
    "rrs": (RRSConfig, RRS),
    "rrns": (RRNSConfig, RRNS),
    "rbs": (RBSConfig, RBS),
    "rgp": (RGPConfig, RGP),
    "rrpg": (RRPGConfig, RRPG),
    "rotate_up": (RotateUpConfig, RotateUp),
    "tilt_up": (TiltUpConfig, TiltUp),
    "scale": (ScaleConfig, Scale),
    "resample": (ResampleConfig, Resample),
}

_BY_CFG: dict[type, type[_Transform]] = {c: t for c, t in AUGMENTATIONS.values()}


def _to_dict(entry: Any) -> dict:
    if isinstance(entry, dict):
        return dict(entry)
    try:
        from omegaconf import DictConfig, OmegaConf

        if isinstance(entry, DictConfig):
            return dict(OmegaConf.to_container(entry, resolve=True))  # type: ignore[arg-type]
    except ImportError:  # pragma: no cover
        pass
    raise ValueError(f"augment entry must be a dict with a 'name' or a config dataclass, got "
                     f"{type(entry).__name__}: {entry!r}")


def build_transform(entry: Any) -> _Transform:
    """One transform from a config dataclass instance or a {name: ..., **fields} dict."""
    try:  # an OmegaConf node of one of the config dataclasses (OmegaConf.structured)
        from omegaconf import DictConfig, OmegaConf

        if isinstance(entry, DictConfig) and OmegaConf.get_type(entry) in _BY_CFG:
            entry = OmegaConf.to_object(entry)
    except ImportError:  # pragma: no cover
        pass
    if type(entry) in _BY_CFG:
        return _BY_CFG[type(entry)](entry)
    d = _to_dict(entry)
    name = d.pop("name", None)
    if name not in AUGMENTATIONS:
        raise ValueError(f"unknown augmentation {name!r}; known: {sorted(AUGMENTATIONS)}")
    cfg_cls, tr_cls = AUGMENTATIONS[name]
    fields = {f.name: f for f in dataclasses.fields(cfg_cls)}
    unknown = sorted(set(d) - set(fields))
    if unknown:
        raise ValueError(f"augmentation {name!r}: unknown parameter(s) {unknown}; known: "
                         f"{sorted(fields)}")
    for k, v in d.items():  # light type check (YAML gives ints for floats)
        t = fields[k].type
        want = {"float": (int, float), "int": (int,), "bool": (bool,), "str": (str,)}.get(
            t if isinstance(t, str) else getattr(t, "__name__", ""))
        if want and (not isinstance(v, want) or (isinstance(v, bool) and bool not in want)):
            raise ValueError(f"augmentation {name!r}: parameter {k!r} must be {t}, got {v!r}")
    return tr_cls(cfg_cls(**d))


def build_augmentations(cfgs: Iterable[Any] | None) -> Compose:
    """A Compose from a list of entries (dicts {name, **params}, OmegaConf nodes, or config
    dataclasses), in order. Unknown names or parameters raise ValueError naming them."""
    return Compose([build_transform(e) for e in (cfgs or [])])


def paper_augmentations(n_points: int = 4096) -> list[dict]:
    """A default pipeline (as config dicts): the paper's five augmentations, a yaw about up,
    and a resample to the net's input size. (`tilt_up` is not in it: a 10-epoch fine-tune
    with it, runs/ship8, was no better under a 1 deg IMU error than the net without.)"""
    return [
        {"name": "rrs", "prob": 0.5, "sigma": 1.0},
        {"name": "rrns", "prob": 0.3, "riser_prob": 0.5},
        {"name": "rbs", "prob": 0.5, "radius_m": 0.15},
        {"name": "rrpg", "prob": 0.5, "coef": 0.6, "sigma_rel": 0.5},
        {"name": "rgp", "prob": 1.0, "sigma_m": 0.003, "clip_m": 0.01},
        {"name": "rotate_up", "prob": 1.0, "max_angle_deg": 30.0},
        {"name": "resample", "n_points": n_points},
    ]
