"""RealSense D455-like depth noise model (docs/design.md §5), pure numpy/scipy.

`apply_noise` turns a clean rendered z-depth image into what a left-reference active-stereo
D4xx camera would output, in the disparity domain, for one frame:

1. Geometry-only invalidation, from the clean depth:
   - stereo occlusion shadow: the second (right) imager sits `baseline_m` to the +x side of
     the depth (left) imager; a pixel whose 3D point is hidden from the right imager is
     invalid. The shadow therefore falls on the background just LEFT of foreground objects
     (in image columns), with a width of f*B*(1/z_fg - 1/z_bg) px.
   - left invalid band: columns u < f*B/z(u, v), which the right imager cannot see.
2. Flying (mixed) pixels at depth jumps > `flying_pixel_jump_m` between 4-neighbours: with
   probability `flying_pixels_prob` a pixel on either side of the jump takes a disparity
   t*d + (1-t)*d_other, t ~ U(0, 1), d_other the disparity across its largest jump. They stay
   valid (mask `flying`).
3. Disparity noise: d = f*B/z, d' = d + e + u(x, y), e ~ N(0, sigma_d) i.i.d. per pixel with
   sigma_d ~ U(sigma_d_px_range) per frame, u a spatially correlated field (std
   `undulation_px`, correlation length `undulation_scale_px`); d' is quantised to
   `subpixel_px`, then z' = f*B/d' to `depth_unit_m`. To first order
   sigma_z = z^2 * sigma_d / (f*B); the disparity is unbiased, so z' carries the second-order
   bias E[z'] = z * (1 + sigma_d^2 / d^2) of a real stereo camera.
4. Out of range: measured z' outside [min_range_m, max_range_m], a disparity above
   `max_disparity_px` (the disparity search range sets the minimum Z), or d' <= 0.
5. Dropout in spatially correlated blobs (sunlight wash-out, low texture): threshold a
   smooth unit-variance Gaussian random field at its (1 - dropout_fraction) quantile, so each
   pixel drops with probability exactly `dropout_fraction`; per-material dropout likewise
   with a second field and a per-pixel threshold from `material_dropout`.

Time-of-flight cameras (`model="tof"`: Kinect v2, L515-like) have no stereo geometry: no
occlusion shadow or left band, no disparity quantisation. Steps 2 and 5 are the same; step 3
becomes a depth-domain error z' = z + e + m with e ~ N(0, tof_sigma_m + tof_sigma_frac * z)
i.i.d. per pixel (range-proportional, as a phase error is) plus the undulation field (in
disparity px, turned into depth through the nominal f*B, as for stereo), and m >= 0 a
multipath excess range: on the materials in `multipath_materials` (dark or shiny surfaces,
where a second optical path adds light), `multipath_m` times a smooth field in [0, 1].

Randomness: only the `rng` argument. `apply_noise` draws exactly one fixed-size block from it
(seeds for independent per-component streams), whatever the config, so the caller's later
draws do not depend on the noise settings, and toggling one artefact leaves the others'
random values unchanged. `sample_valid_pixels` draws the same block, then the random order
of its pixels (`rng.choice`). The per-pixel draws (pixel noise, flying pixels) follow the
order in which pixels are evaluated, so the two give different realisations of one model.

Where it is evaluated: the random fields are drawn on coarse grids and upsampled, the stereo
geometry comes from the clean depth, and every other step is per pixel. `apply_noise` makes
the whole frame; `sample_valid_pixels` (what `make_cloud` uses) evaluates the noise only at
the pixels of a random order of the surface pixels until it has n valid ones, which costs a
fraction of the whole frame's noise for a 10k-point cloud of a 400k-pixel image.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from functools import lru_cache
from typing import Mapping, Sequence

import numpy as np
from scipy.ndimage import gaussian_filter, gaussian_filter1d
from scipy.special import ndtr, ndtri

from simstairs.validation import check_number, check_numbers, check_pair

from .camera import Intrinsics

__all__ = [
    "MASK_NAMES",
    "NOISE_MODELS",
    "NOISE_PRESETS",
    "NoiseConfig",
    "NoisyDepth",
    "NoisyPixels",
    "apply_noise",
    "noise_preset",
    "sample_valid_pixels",
]

#: noise models (NoiseConfig.model)
NOISE_MODELS: tuple[str, ...] = ("stereo", "tof")

# Keys of NoisyDepth.masks. All but `flying` are causes of invalidity; they may overlap.
MASK_NAMES: tuple[str, ...] = ("no_surface", "out_of_range", "shadow", "left_band", "dropout",
                               "material", "flying")

# Materials of simstairs.procgen.spec.MATERIALS; listed in every preset because OmegaConf merges dicts
# key by key (a preset can set a material to 0 but cannot delete a key it does not list).
_MATERIALS = ("concrete", "wood", "carpet", "tile", "painted", "metal", "stone", "plaster")


def _d455_materials() -> dict[str, float]:
    # Specular surfaces scatter the projector pattern away or mirror the emitter: bare metal
    # drops most, glazed tile and gloss paint a little; matte materials not at all.
    return {"concrete": 0.0, "wood": 0.0, "carpet": 0.0, "tile": 0.05, "painted": 0.02,
            "metal": 0.3, "stone": 0.0, "plaster": 0.0}


@dataclass
class NoiseConfig:
    """Depth-noise schema (structured config; Hydra group `sensor`, key `noise`).

    Defaults are the "d455" preset. Lengths in metres, disparities and scales in pixels of the
    depth image, probabilities and fractions in [0, 1].

    enabled: False returns the clean depth untouched (no-surface pixels -> 0, nothing else).
    sigma_d_px_range: (lo, hi) per-pixel disparity noise std, drawn U(lo, hi) once per frame
        (lo == hi for a fixed value). 0.08 px is Intel's good-texture figure; measured D4xx
        noise is 2-3x that.
    undulation_px: std (px) of the low-frequency correlated disparity error.
    undulation_scale_px: its correlation length: sigma (px) of the Gaussian kernel smoothing
        white noise (field autocorrelation exp(-r^2 / (4 scale^2))).
    subpixel_px: disparity quantisation step (px); 1/32 px is the D4xx disparity resolution
        (librealsense: 5 fractional bits). 0 disables.
    depth_unit_m: output depth quantisation (Z16 with 1 mm units). 0 disables.
    min_range_m, max_range_m: measured depths outside [min, max] are invalid (max may be inf).
    max_disparity_px: disparity search range (D4xx: 126 px), so Z >= f*B/126 (0.34 m at 848
        wide, 0.51 m at 1280). inf disables.
    stereo_shadow, left_band: enable the two stereo-geometry invalidations.
    flying_pixels_prob: probability that a pixel at a depth jump becomes a mixed pixel.
    flying_pixel_jump_m: depth difference (m) between 4-neighbours that counts as a jump.
    dropout_fraction: expected fraction of otherwise-valid pixels lost in blobs.
    dropout_blob_scale_px: correlation length (px) of the dropout field.
    material_dropout: per-material probability that a pixel of that material drops out (in
        blobs); names absent from it, and pixels without a material, never drop for this cause;
        names in it that the scene does not use are ignored.
    material_blob_scale_px: correlation length (px) of the material-dropout field.
    model: "stereo" (active stereo / structured light: the disparity-domain model) or "tof"
        (time of flight: the depth-domain error of the module docstring).
    tof_sigma_m, tof_sigma_frac: tof per-pixel depth noise std = tof_sigma_m +
        tof_sigma_frac * z (m); ignored by "stereo" (whose per-pixel noise is sigma_d_px).
    multipath_m: tof largest multipath excess range (m) on `multipath_materials`.
    """

    enabled: bool = True
    sigma_d_px_range: tuple[float, float] = (0.05, 0.25)
    undulation_px: float = 0.05
    undulation_scale_px: float = 40.0
    subpixel_px: float = 0.03125
    depth_unit_m: float = 0.001
    min_range_m: float = 0.4
    max_range_m: float = 6.0
    max_disparity_px: float = 126.0
    stereo_shadow: bool = True
    left_band: bool = True
    flying_pixels_prob: float = 0.3
    flying_pixel_jump_m: float = 0.1
    dropout_fraction: float = 0.03
    dropout_blob_scale_px: float = 12.0
    material_dropout: dict[str, float] = field(default_factory=_d455_materials)
    material_blob_scale_px: float = 6.0
    model: str = "stereo"
    tof_sigma_m: float = 0.0
    tof_sigma_frac: float = 0.0
    multipath_m: float = 0.0
    multipath_materials: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        # OmegaConf hands sequences and mappings over as list / dict: normalise them so that
        # a config loaded from YAML compares equal to the same preset built in Python.
        if isinstance(self.sigma_d_px_range, (list, tuple)):
            self.sigma_d_px_range = tuple(self.sigma_d_px_range)
        if isinstance(self.material_dropout, Mapping):
            self.material_dropout = dict(self.material_dropout)
        if isinstance(self.multipath_materials, (list, tuple)):
            self.multipath_materials = list(self.multipath_materials)
        self.validate()

    def validate(self) -> None:
        """Raise ValueError naming the first bad field and the value received."""
        o = "NoiseConfig"
        for name in ("enabled", "stereo_shadow", "left_band"):
            v = getattr(self, name)
            if not isinstance(v, (bool, np.bool_)):
                raise ValueError(f"{o}.{name} must be a bool, got {v!r}")
        check_pair(self.sigma_d_px_range, f"{o}.sigma_d_px_range", ge=0, unit=" (px)")
        check_numbers(self, ("undulation_px", "subpixel_px", "depth_unit_m", "min_range_m"), ge=0,
                      owner=o)
        check_numbers(self, ("max_range_m", "max_disparity_px"), gt=0, finite=False, owner=o)
        if not self.min_range_m < self.max_range_m:
            raise ValueError(f"{o}.min_range_m must be < max_range_m, got min_range_m="
                             f"{self.min_range_m!r}, max_range_m={self.max_range_m!r}")
        check_numbers(self, ("undulation_scale_px", "flying_pixel_jump_m", "dropout_blob_scale_px",
                             "material_blob_scale_px"), gt=0, owner=o)
        check_numbers(self, ("flying_pixels_prob", "dropout_fraction"), ge=0, le=1, owner=o)
        if not isinstance(self.material_dropout, Mapping):
            raise ValueError(f"{o}.material_dropout must be a mapping name -> probability, "
                             f"got {self.material_dropout!r}")
        for k, v in self.material_dropout.items():
            if not isinstance(k, str):
                raise ValueError(f"{o}.material_dropout keys must be str, got {k!r}")
            check_number(v, f"{o}.material_dropout[{k!r}]", ge=0, le=1)
        if self.model not in NOISE_MODELS:
            raise ValueError(f"{o}.model must be one of {NOISE_MODELS}, got {self.model!r}")
        check_numbers(self, ("tof_sigma_m", "tof_sigma_frac", "multipath_m"), ge=0, owner=o)
        mm = self.multipath_materials
        if not isinstance(mm, (list, tuple)) or not all(isinstance(m, str) for m in mm):
            raise ValueError(f"{o}.multipath_materials must be a list of material names, "
                             f"got {mm!r}")
        if self.model == "tof" and (self.stereo_shadow or self.left_band):
            raise ValueError(f"{o}: model 'tof' has no stereo geometry: stereo_shadow and "
                             f"left_band must be false, got stereo_shadow="
                             f"{self.stereo_shadow!r}, left_band={self.left_band!r}")


def _tof(metal_dropout: float, **kw) -> NoiseConfig:
    """A time-of-flight preset: no stereo geometry or disparity steps, multipath on metal and
    tile, and the D455's material dropout but for metal."""
    return NoiseConfig(model="tof", sigma_d_px_range=(0.0, 0.0), subpixel_px=0.0,
                       max_disparity_px=math.inf, stereo_shadow=False, left_band=False,
                       multipath_materials=["metal", "tile"],
                       material_dropout={**_d455_materials(), "metal": metal_dropout}, **kw)


_NOISE_PRESETS: dict[str, NoiseConfig] = {
    # A perfect depth sensor: output == input wherever there is a surface.
    "clean": NoiseConfig(
        enabled=False, sigma_d_px_range=(0.0, 0.0), undulation_px=0.0, subpixel_px=0.0,
        depth_unit_m=0.0, min_range_m=0.0, max_range_m=math.inf, max_disparity_px=math.inf,
        stereo_shadow=False, left_band=False, flying_pixels_prob=0.0, dropout_fraction=0.0,
        material_dropout={m: 0.0 for m in _MATERIALS}),
    "d455": NoiseConfig(),
    # Outdoor / worn unit: more noise and undulation, large sunlight wash-out blobs, more
    # mixed pixels, more specular loss.
    "d455_harsh": NoiseConfig(
        sigma_d_px_range=(0.15, 0.4), undulation_px=0.15, undulation_scale_px=60.0,
        flying_pixels_prob=0.6, dropout_fraction=0.12, dropout_blob_scale_px=30.0,
        material_dropout={"concrete": 0.0, "wood": 0.0, "carpet": 0.0, "tile": 0.15,
                          "painted": 0.08, "metal": 0.5, "stone": 0.0, "plaster": 0.03},
        material_blob_scale_px=8.0),
    # D435: the same stereo matcher as the D455 (so the same disparity noise and artefacts);
    # its 50 mm baseline makes the depth error about twice the D455's at a given range.
    "d435": NoiseConfig(min_range_m=0.2),
    # Kinect v1 (structured light): disparity in 1/8 px steps; sigma_d 0.04-0.08 px gives
    # Nguyen et al.'s sigma_z = 1.2 mm + 1.9 mm (z - 0.4)^2 over 1.5-4 m to within 10 % at
    # mid-range sigma_d (20 % low at 1 m, where their constant term dominates). The
    # projector-camera occlusion casts a shadow like a stereo pair's; no invalid band at
    # the image edge (the projector's pattern covers the camera's view); dropout on dark
    # and shiny surfaces, flying pixels at edges.
    "kinect_v1": NoiseConfig(
        sigma_d_px_range=(0.04, 0.08), undulation_px=0.03, subpixel_px=0.125,
        min_range_m=0.8, max_range_m=4.0, max_disparity_px=math.inf, left_band=False,
        flying_pixels_prob=0.3, dropout_fraction=0.02,
        material_dropout={**_d455_materials(), "metal": 0.3, "tile": 0.05}),
    # Kinect v2 (time of flight): range-proportional noise (about 2 mm at 1 m, 5.5 mm at
    # 3 m), strong flying pixels at depth jumps, multipath excess range up to 3 cm on shiny
    # surfaces. (conf/sensor/kinect_v2.yaml is a disparity-model fit to one real frame.)
    "kinect_v2_tof": _tof(undulation_px=0.02, min_range_m=0.5, max_range_m=4.5,
                          flying_pixels_prob=0.6, dropout_fraction=0.02, tof_sigma_m=0.0002,
                          tof_sigma_frac=0.0018, multipath_m=0.03, metal_dropout=0.2),
    # L515-like LiDAR camera: ~2.5 mm at 1 m to ~15 mm at 9 m, few flying pixels (a
    # scanned spot), multipath on shiny surfaces, sunlight dropout.
    "l515": _tof(undulation_px=0.0, min_range_m=0.25, max_range_m=9.0, flying_pixels_prob=0.15,
                 dropout_fraction=0.03, tof_sigma_m=0.001, tof_sigma_frac=0.0015,
                 multipath_m=0.02, metal_dropout=0.15),
}
NOISE_PRESETS: tuple[str, ...] = tuple(_NOISE_PRESETS)


def noise_preset(name: str) -> NoiseConfig:
    """A fresh NoiseConfig for a named preset: "clean", "d455", "d455_harsh"."""
    if name not in _NOISE_PRESETS:
        raise ValueError(f"unknown noise preset name={name!r}; known: {', '.join(NOISE_PRESETS)}")
    p = _NOISE_PRESETS[name]
    return NoiseConfig(**{f.name: getattr(p, f.name) for f in fields(p)})


@dataclass(frozen=True)
class NoisyDepth:
    """One noisy depth frame.

    depth_m: (H, W) float32, metres, z-depth; 0 where invalid.
    valid: (H, W) bool, depth_m > 0.
    sigma_d_px: the per-pixel disparity noise std (px) drawn for this frame (0 when disabled).
    masks: name -> (H, W) bool, one per cause (see MASK_NAMES); causes may overlap:
        no_surface (clean depth 0 / nan / inf), out_of_range, shadow, left_band, dropout,
        material, and flying (mixed pixels; NOT a cause of invalidity). Each cause mask only
        covers pixels that have a surface. valid == ~(union of all but `flying`).
    """

    depth_m: np.ndarray
    valid: np.ndarray
    sigma_d_px: float
    masks: dict[str, np.ndarray]


# ---------------------------------------------------------------------------------------------
# Smooth random fields


@lru_cache(maxsize=32)
def _field_plan(n_rows: int, n_cols: int, scale_px: float):
    """Coarse-grid plan for a unit-variance Gaussian random field of correlation length scale_px.

    White noise on a grid of spacing `step` = scale/2 px (2 grid cells per kernel sigma) is
    Gaussian-filtered (periodic, padded so that the wrap never couples image cells) and
    bilinearly upsampled. Bilinear interpolation lowers the variance between grid nodes; the
    exact per-pixel variance is known (the covariance is separable), so the interpolation
    weights are divided by its square root: every pixel is then exactly N(0, 1), which makes
    quantile thresholds exact in expectation. Arrays returned are read-only.
    """
    step = max(1.0, scale_px / 2.0)
    sigma_c = scale_px / step
    pad = int(math.ceil(4.0 * sigma_c)) + 1

    def axis(n: int):
        t = np.arange(n, dtype=np.float64) / step + pad
        i0 = np.floor(t).astype(np.intp)
        frac = t - i0
        n_coarse = int(i0[-1]) + 2 + pad
        delta = np.zeros(n_coarse)
        delta[n_coarse // 2] = 1.0
        k = gaussian_filter1d(delta, sigma_c, mode="wrap")  # the filter's impulse response
        var = float(np.dot(k, k))
        rho1 = float(np.dot(k, np.roll(k, 1))) / var       # lag-1 correlation of the field
        v = ((1 - frac) ** 2 + frac ** 2 + 2 * frac * (1 - frac) * rho1) * var
        s = 1.0 / np.sqrt(v)
        w0 = ((1 - frac) * s).astype(np.float32)
        w1 = (frac * s).astype(np.float32)
        for a in (i0, w0, w1):
            a.setflags(write=False)
        return i0, w0, w1, n_coarse

    return axis(n_rows), axis(n_cols), sigma_c


def _coarse_field(shape: tuple[int, int], scale_px: float, rng: np.random.Generator
                  ) -> np.ndarray:
    """The filtered coarse grid of a `_unit_field` (its only random draw)."""
    (_, _, _, ny), (_, _, _, nx), sigma_c = _field_plan(shape[0], shape[1], float(scale_px))
    g = rng.standard_normal((ny, nx), dtype=np.float32)
    return gaussian_filter(g, sigma_c, mode="wrap")


def _upsampled(shape: tuple[int, int], scale_px: float, g: np.ndarray) -> np.ndarray:
    """(H, W) float32: the coarse grid `g` bilinearly upsampled to every pixel."""
    (iy, wy0, wy1, _), (ix, wx0, wx1, _), _ = _field_plan(shape[0], shape[1], float(scale_px))
    rows = g[iy] * wy0[:, None] + g[iy + 1] * wy1[:, None]        # (H, nx)
    out = rows[:, ix]
    out *= wx0
    out += rows[:, ix + 1] * wx1
    return out


def _upsampled_at(shape: tuple[int, int], scale_px: float, g: np.ndarray, r: np.ndarray,
                  c: np.ndarray) -> np.ndarray:
    """(k,) float32: `_upsampled(shape, scale_px, g)[r, c]`, the same float32 operations in
    the same order (so the same values), without the whole image."""
    (iy, wy0, wy1, _), (ix, wx0, wx1, _), _ = _field_plan(shape[0], shape[1], float(scale_px))
    nx = g.shape[1]
    at = iy.take(r) * nx + ix.take(c)
    gf = g.ravel()
    a0, a1 = wy0.take(r), wy1.take(r)
    left = gf.take(at) * a0 + gf.take(at + nx) * a1
    right = gf.take(at + 1) * a0 + gf.take(at + nx + 1) * a1
    left *= wx0.take(c)
    left += right * wx1.take(c)
    return left


def _unit_field(shape: tuple[int, int], scale_px: float, rng: np.random.Generator) -> np.ndarray:
    """(H, W) float32 stationary Gaussian field, N(0, 1) at every pixel, correlation ~ scale_px."""
    return _upsampled(shape, scale_px, _coarse_field(shape, scale_px, rng))


# ---------------------------------------------------------------------------------------------
# Stereo geometry


def _stereo_shadow(disp: np.ndarray, cols: np.ndarray, surface: np.ndarray) -> np.ndarray:
    """(H, W) bool: pixels whose point the right imager (at +x) cannot see.

    A point at left column u projects to right column u_r = u - d. Along the epipolar line
    (image row) the right imager's ray to it crosses the left-visible surface at columns
    u' > u, and is blocked iff some u' > u has u_r(u') < u_r(u): a running minimum from the
    right, a per-row z-buffer. Pixels without a surface have d = 0 and never block.
    """
    u_r = cols - disp
    run_min = np.minimum.accumulate(u_r[:, ::-1], axis=1)[:, ::-1]
    blocked = np.zeros_like(surface)
    # 1e-3 px guards float rounding on surfaces that are exactly monotone.
    np.less(run_min[:, 1:], u_r[:, :-1] - 1e-3, out=blocked[:, :-1])
    blocked &= surface
    return blocked


_SHADOW_BLOCK = 8  # columns per block of `_ShadowIndex`


class _ShadowIndex:
    """`_stereo_shadow` at chosen pixels without the whole-image running minimum: the minimum
    of u_r over every later block of each row (blocks of `_SHADOW_BLOCK` columns), and the
    pixel's next `_SHADOW_BLOCK - 1` columns read directly; together they cover every u' > u."""

    def __init__(self, disp: np.ndarray):
        H, W = disp.shape
        B = _SHADOW_BLOCK
        nb = -(-W // B)
        u_r = np.full((H, nb * B + B), np.inf, dtype=np.float32)   # +inf past the row's end
        np.subtract(np.arange(W, dtype=np.float32)[None, :], disp, out=u_r[:, :W])
        m = u_r[:, :nb * B]
        while m.shape[1] > nb:   # block minima by halving: B is a power of two
            m = np.minimum(m[:, 0::2], m[:, 1::2])
        after = np.full((H, nb), np.inf, dtype=np.float32)
        after[:, :-1] = np.minimum.accumulate(m[:, :0:-1], axis=1)[:, ::-1]
        self.u_r, self.after, self.width = u_r, after, u_r.shape[1]

    def blocked(self, r: np.ndarray, c: np.ndarray) -> np.ndarray:
        """(k,) bool for pixels (r, c) that have a surface."""
        flat = r * self.width + c
        u_r = self.u_r.ravel()
        low = self.after.ravel()[r * self.after.shape[1] + c // _SHADOW_BLOCK]
        for j in range(1, _SHADOW_BLOCK):
            np.minimum(low, u_r.take(flat + j), out=low)
        return low < u_r.take(flat) - np.float32(1e-3)


# ---------------------------------------------------------------------------------------------


def _check_inputs(depth_m, intr, baseline_m, cfg, rng, material_ids, material_names):
    if not isinstance(intr, Intrinsics):
        raise ValueError(f"intr must be an Intrinsics, got {type(intr).__name__}")
    if not isinstance(cfg, NoiseConfig):
        raise ValueError(f"cfg must be a NoiseConfig, got {type(cfg).__name__}")
    cfg.validate()  # configs are mutable dataclasses: check again at the point of use
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    check_number(baseline_m, "baseline_m", gt=0, unit=" (metres)")
    if not isinstance(depth_m, np.ndarray):
        raise ValueError(f"depth_m must be a numpy array, got {type(depth_m).__name__}")
    if depth_m.shape != intr.shape:
        raise ValueError(f"depth_m must have shape (height, width) = {intr.shape}, "
                         f"got {depth_m.shape}")
    if depth_m.dtype not in (np.float32, np.float64):
        raise ValueError(f"depth_m must be float32 metres (float64 accepted), "
                         f"got dtype {depth_m.dtype}")
    depth = depth_m.astype(np.float32, copy=False)
    if np.any(depth < 0):  # nan compares False: nan is allowed (no surface)
        raise ValueError(f"depth_m must be >= 0 (0/nan/inf = no surface), got min "
                         f"{float(np.nanmin(depth))!r}")
    ids = None
    if material_ids is not None:
        ids = np.asarray(material_ids)
        if ids.shape != intr.shape:
            raise ValueError(f"material_ids must have shape {intr.shape}, got {ids.shape}")
        if not np.issubdtype(ids.dtype, np.integer):
            raise ValueError(f"material_ids must be an integer array, got dtype {ids.dtype}")
        if material_names is None:
            raise ValueError("material_names is required when material_ids is given, got None")
        names = list(material_names)
        if not all(isinstance(n, str) for n in names):
            raise ValueError(f"material_names must be strings, got {names!r}")
        if ids.size and (ids.min() < -1 or ids.max() >= len(names)):
            raise ValueError(f"material_ids must lie in [-1, {len(names) - 1}] "
                             f"(len(material_names) = {len(names)}), got range "
                             f"[{int(ids.min())}, {int(ids.max())}]")
    return depth, ids


# Independent random streams, one per component.
_S_SIGMA, _S_PIXEL, _S_UNDUL, _S_FLY, _S_DROP, _S_MAT = range(6)
_N_STREAMS = 6

class _Frame:
    """One frame's noise state: the clean depth and disparity, the per-frame draws (sigma_d,
    the random fields' coarse grids, each drawn at its first use) and the per-pixel streams.
    `at(idx)` evaluates the noise at pixels, `at(None)` on the whole image; the per-pixel
    draws come from the streams in the order the pixels are given, so evaluating in chunks
    continues one realisation."""

    def __init__(self, depth: np.ndarray, intr: Intrinsics, baseline_m: float, cfg: NoiseConfig,
                 rng: np.random.Generator, material_at, material_names,
                 material_image: np.ndarray | None = None):
        seeds = rng.integers(0, 2**63 - 1, size=_N_STREAMS, dtype=np.int64)
        self.cfg, self.shape = cfg, intr.shape
        # True when the whole frame will be evaluated as well: the pixels' stereo geometry
        # and fields are then read from whole images (the same values)
        self.whole_too = False
        self.surface = np.isfinite(depth) & (depth > 0)
        self.shadow = self.left_band = None
        self.sigma_d = 0.0
        self.z = depth   # read at surface pixels only (`at` zeroes the rest of a whole image)
        if not cfg.enabled:
            return

        def stream(i: int) -> np.random.Generator:
            return np.random.Generator(np.random.PCG64(int(seeds[i])))

        shape = self.shape
        self.fB = np.float32(intr.fx * baseline_m)  # px * m
        self.disp = np.zeros(shape, dtype=np.float32)
        np.divide(self.fB, depth, out=self.disp, where=self.surface)
        # Stereo geometry, from the clean scene: at chosen pixels through a `_ShadowIndex`, on
        # the whole image by `stereo_geometry()`; each made at its first use.
        self._shadow_index = self._zpad = None
        self.tof = cfg.model == "tof"
        lo, hi = (float(x) for x in cfg.sigma_d_px_range)
        self.sigma_d = lo + (hi - lo) * float(stream(_S_SIGMA).random())
        if self.tof:
            # depth-domain pixel noise and the multipath field: streams spawned from the
            # pixel-noise seed, so the draws from rng stay one fixed block for every model
            self.pixel, mp = (np.random.Generator(np.random.PCG64(c)) for c in
                              np.random.SeedSequence([int(seeds[_S_PIXEL]), 7]).spawn(2))
        else:
            self.pixel = stream(_S_PIXEL)
        self.fly = stream(_S_FLY)
        # name -> (scale px, its stream); each field's coarse grid is drawn at its first use
        self.fields: dict[str, tuple[float, np.random.Generator]] = {}
        self._grids: dict[str, np.ndarray] = {}
        self._whole: dict[str, np.ndarray] = {}   # upsampled fields
        if cfg.undulation_px > 0:
            self.fields["undulation"] = (cfg.undulation_scale_px, stream(_S_UNDUL))
        if 0.0 < cfg.dropout_fraction < 1.0:
            self.fields["dropout"] = (cfg.dropout_blob_scale_px, stream(_S_DROP))
        self.material_at, self.material_image = material_at, material_image
        self.material_thr = self.multipath_on = None
        if material_at is not None:
            probs = np.array([float(cfg.material_dropout.get(n, 0.0)) for n in material_names],
                             dtype=np.float64)
            if np.any(probs > 0):
                # Threshold per material; the extra last entry (+inf) serves id -1.
                self.material_thr = np.append(ndtri(1.0 - probs), np.inf).astype(np.float32)
                self.fields["material"] = (cfg.material_blob_scale_px, stream(_S_MAT))
            if self.tof and cfg.multipath_m > 0 and cfg.multipath_materials:
                hit = np.isin(np.asarray(material_names), cfg.multipath_materials)
                self.multipath_on = np.append(hit, False)
                self.fields["multipath"] = (cfg.material_blob_scale_px, mp)

    def stereo_geometry(self) -> None:
        """The whole-image masks `shadow` and `left_band` (None where disabled)."""
        if self.cfg.enabled and self.shadow is None and self.left_band is None:
            cols = np.arange(self.shape[1], dtype=np.float32)[None, :]
            if self.cfg.stereo_shadow:
                self.shadow = _stereo_shadow(self.disp, cols, self.surface)
            if self.cfg.left_band:
                self.left_band = self.surface & (cols < self.disp)

    def _geometry_at(self, idx, r, c) -> tuple[np.ndarray, np.ndarray]:
        """Shadow and left band (bool) at surface pixels idx = (r, c), or on the whole image
        (idx None)."""
        shape = self.shape if idx is None else idx.shape
        shadow = left = np.zeros(shape, dtype=bool)
        if idx is None or self.whole_too:
            self.stereo_geometry()
            if self.shadow is not None:
                shadow = self.shadow if idx is None else self.shadow.ravel()[idx]
            if self.left_band is not None:
                left = self.left_band if idx is None else self.left_band.ravel()[idx]
            return shadow, left
        if self.cfg.stereo_shadow:
            if self._shadow_index is None:
                self._shadow_index = _ShadowIndex(self.disp)
            shadow = self._shadow_index.blocked(r, c)
        if self.cfg.left_band:
            left = c < self.disp.ravel()[idx]
        return shadow, left

    def _field(self, name: str, idx, r, c) -> np.ndarray:
        """Field `name` (float32) at pixels (r, c), or on the whole image (idx None)."""
        scale, field_rng = self.fields[name]
        if name not in self._grids:
            self._grids[name] = _coarse_field(self.shape, scale, field_rng)
        g = self._grids[name]
        if idx is None or self.whole_too:
            if name not in self._whole:
                self._whole[name] = _upsampled(self.shape, scale, g)
            f = self._whole[name]
            return f.copy() if idx is None else f.ravel()[idx]
        return _upsampled_at(self.shape, scale, g, r, c)

    def _material_ids(self) -> np.ndarray:
        """(H, W) material ids of the whole image."""
        if self.material_image is None:
            self.material_image = self.material_at(np.arange(self.surface.size))
        return self.material_image.reshape(self.shape)

    def _padded_depth(self) -> np.ndarray:
        """(H + 2, W + 2) float32 clean depth, NaN outside the image and without a surface."""
        if self._zpad is None:
            H, W = self.shape
            self._zpad = np.full((H + 2, W + 2), np.nan, dtype=np.float32)
            inner = self._zpad[1:-1, 1:-1]
            inner[...] = self.z
            inner[~self.surface] = np.nan
        return self._zpad

    def _flying(self, idx, d):
        """Mixed pixels among surface pixels `idx` (or the whole image: idx None): a bool mask
        shaped as `d`, and `d` with their disparities mixed towards the 4-neighbour (with a
        surface) across their largest depth jump (right, left, down, up: the first largest
        wins)."""
        jump_m = self.cfg.flying_pixel_jump_m
        zp = self._padded_depth()
        W2 = self.shape[1] + 2
        if idx is None:   # only pixels with some jump above the threshold need their neighbours
            z = zp[1:-1, 1:-1]
            near = np.zeros(self.shape, dtype=bool)
            across = np.abs(z[:, 1:] - z[:, :-1]) > jump_m   # False where NaN
            near[:, 1:] |= across
            near[:, :-1] |= across
            across = np.abs(z[1:] - z[:-1]) > jump_m
            near[1:] |= across
            near[:-1] |= across
            pre = np.flatnonzero(near)
            r, c = np.divmod(pre, self.shape[1])
        else:
            pre = np.arange(idx.size)
            r, c = np.divmod(idx, self.shape[1])
        flat = zp.ravel()
        at = (r + 1) * W2 + (c + 1)
        z_self = flat.take(at)
        best, z_other = np.zeros(pre.size, dtype=np.float32), z_self
        for step in (1, -1, W2, -W2):
            zn = flat.take(at + step)
            jump = np.abs(zn - z_self)
            better = jump > best   # False where NaN
            best = np.where(better, jump, best)
            z_other = np.where(better, zn, z_other)
        jumps = best > jump_m
        cand, z_other = pre[jumps], z_other[jumps]
        keep = self.fly.random(cand.size) < self.cfg.flying_pixels_prob
        mixed = cand[keep]
        d_other = self.fB / z_other[keep]   # the neighbour's disparity, as `disp` has it
        t = self.fly.random(mixed.size).astype(np.float32)
        fly = np.zeros(d.shape, dtype=bool)
        fly.ravel()[mixed] = True
        d = d.copy()
        df = d.ravel()
        df[mixed] = df[mixed] + t * (d_other - df[mixed])
        return fly, d

    def at(self, idx: np.ndarray | None) -> dict[str, np.ndarray]:
        """The noise at surface pixels `idx` ((k,) flat indices v * W + u), or on the whole
        image (idx None: (H, W) arrays, False / 0 where there is no surface): "depth_m"
        float32 metres (0 where invalid), "valid", and the causes of MASK_NAMES but
        "no_surface", bool each."""
        cfg = self.cfg
        whole = idx is None
        shape = self.shape if whole else idx.shape
        surface = self.surface if whole else np.ones(shape, dtype=bool)
        false = np.zeros(shape, dtype=bool)
        if not cfg.enabled:
            z = np.where(self.surface, self.z, np.float32(0.0)) if whole else self.z.ravel()[idx]
            return {"depth_m": z, "valid": surface, "shadow": false, "left_band": false,
                    "out_of_range": false, "dropout": false, "material": false,
                    "flying": false}
        r = c = None
        if not whole:
            r, c = np.divmod(idx, self.shape[1])
        shadow, left_band = self._geometry_at(idx, r, c)
        d = self.disp if whole else self.disp.ravel()[idx]
        fly = false
        if cfg.flying_pixels_prob > 0:
            fly, d = self._flying(idx, d)
        # Disparity noise: per-frame sigma_d, i.i.d. pixel noise, correlated undulation.
        if self.tof:  # the per-pixel error is drawn in depth below
            dn = d.copy()
        else:
            dn = self.pixel.standard_normal(shape, dtype=np.float32)
            dn *= np.float32(self.sigma_d)
            dn += d
        if "undulation" in self.fields:
            u = self._field("undulation", idx, r, c)
            u *= np.float32(cfg.undulation_px)
            dn += u
        if cfg.subpixel_px > 0 and not self.tof:
            q = np.float32(cfg.subpixel_px)
            np.round(dn / q, out=dn)
            dn *= q
        # Back to depth, then Z16 quantisation.
        positive = surface & (dn > 0)
        zn = np.zeros(shape, dtype=np.float32)
        np.divide(self.fB, dn, out=zn, where=positive)
        ids = None
        if self.material_at is not None:
            ids = self._material_ids() if whole else self.material_at(idx)
        if self.tof:
            zn = self._tof_error(zn, positive, idx, r, c, ids)
            positive &= zn > 0
        if cfg.depth_unit_m > 0:
            unit = np.float32(cfg.depth_unit_m)
            np.round(zn / unit, out=zn)
            zn *= unit
        in_range = positive & (zn >= np.float32(cfg.min_range_m))
        if math.isfinite(cfg.max_range_m):
            in_range &= zn <= np.float32(cfg.max_range_m)
        if math.isfinite(cfg.max_disparity_px):
            in_range &= dn <= np.float32(cfg.max_disparity_px)
        # Correlated dropout blobs: P(field > ndtri(1 - p)) == p exactly, per pixel.
        dropout = false
        if cfg.dropout_fraction >= 1.0:
            dropout = surface
        elif "dropout" in self.fields:
            thr = np.float32(ndtri(1.0 - float(cfg.dropout_fraction)))
            dropout = self._field("dropout", idx, r, c) > thr
            dropout &= surface
        material = false
        if self.material_thr is not None:
            thr = self.material_thr[ids]
            if whole:
                material = self._field("material", None, None, None) > thr
                material &= surface
            else:   # only pixels of a material that drops out need the field
                some = np.flatnonzero(thr < np.inf)
                if some.size:
                    material = false.copy()
                    material[some] = self._field("material", idx[some], r[some],
                                                 c[some]) > thr[some]
        invalid = dropout | material   # in place from here: fewer whole-image temporaries
        invalid |= shadow
        invalid |= left_band
        valid = np.logical_not(invalid, out=invalid)
        valid &= in_range
        return {"depth_m": np.where(valid, zn, np.float32(0.0)), "valid": valid,
                "shadow": shadow, "left_band": left_band, "out_of_range": surface & ~in_range,
                "dropout": dropout, "material": material, "flying": fly}

    def _tof_error(self, z, positive, idx, r, c, ids):
        """`z` (float32) plus the time-of-flight error (module docstring) where `positive`."""
        cfg = self.cfg
        e = self.pixel.standard_normal(z.shape, dtype=np.float32)
        e *= np.float32(cfg.tof_sigma_m) + np.float32(cfg.tof_sigma_frac) * z
        out = np.where(positive, z + e, np.float32(0.0)).astype(np.float32)
        if self.multipath_on is not None:
            on = positive & self.multipath_on[ids]
            if on.any():
                f = ndtr(self._field("multipath", idx, r, c)).astype(np.float32)
                out[on] += np.float32(cfg.multipath_m) * f[on]
        return out


def apply_noise(depth_m: np.ndarray, intr: Intrinsics, baseline_m: float, cfg: NoiseConfig,
                rng: np.random.Generator, material_ids: np.ndarray | None = None,
                material_names: Sequence[str] | None = None) -> NoisyDepth:
    """Simulate one D455-like depth frame from a clean render (see the module docstring).

    Left-reference stereo: the occlusion shadow lies on the background on the LEFT side of
    foreground objects (f*B*(1/z_fg - 1/z_bg) px wide), the invalid band at the left image edge.

    depth_m: (H, W) float32 (float64 accepted), metres, clean z-depth in the depth imager's
        optical frame; 0, nan or inf = no surface. (H, W) == (intr.height, intr.width).
    intr: intrinsics of the depth (left) imager; f = intr.fx is used for disparity.
    baseline_m: distance (m) to the right imager, which sits on the +x side.
    cfg: noise parameters. rng: the only source of randomness (see module docstring).
    material_ids: optional (H, W) int, index into material_names, -1 = no material.
    material_names: names for material_ids (required with it).
    Returns NoisyDepth; same inputs and same rng state give identical bytes. The per-pixel
    draws are made in raster order (`sample_valid_pixels` makes them in a random order).
    """
    depth, ids = _check_inputs(depth_m, intr, baseline_m, cfg, rng, material_ids,
                               material_names)
    material_at = None if ids is None else ids.ravel().__getitem__
    fr = _Frame(depth, intr, baseline_m, cfg, rng, material_at, material_names, ids)
    res = fr.at(None)
    masks = {"no_surface": ~fr.surface}
    masks.update({name: res[name].copy() for name in MASK_NAMES[1:]})  # no shared arrays
    out, valid = res["depth_m"], res["valid"].copy()
    return NoisyDepth(depth_m=out, valid=valid, sigma_d_px=float(fr.sigma_d), masks=masks)


@dataclass(frozen=True)
class NoisyPixels:
    """Valid pixels of one noisy frame, drawn uniformly without replacement.

    idx: (k,) int64 flat pixel indices v * W + u, ascending; k = n, or all valid pixels when
        the frame has fewer. depth_m: (k,) float32 metres, noisy z-depth. flying: (k,) bool
        mixed-depth pixels. sigma_d_px: the frame's disparity noise std (px).
    depth_image: (H, W) float32 metres (0 = invalid), the whole noisy frame, which holds
        `depth_m` at `idx`; None unless asked for.
    """

    idx: np.ndarray
    depth_m: np.ndarray
    flying: np.ndarray
    sigma_d_px: float
    depth_image: np.ndarray | None = None


def sample_valid_pixels(depth_m: np.ndarray, intr: Intrinsics, baseline_m: float,
                        cfg: NoiseConfig, rng: np.random.Generator, n: int,
                        candidates: np.ndarray | None = None, material_at=None,
                        material_names: Sequence[str] | None = None,
                        depth_image: bool = False) -> NoisyPixels:
    """`n` valid pixels of the noisy frame, uniformly without replacement, with their noise:
    the same model as `apply_noise`, evaluated only where needed.

    Every step is evaluated at the pixels of a random order of the surface pixels, in
    chunks, until n of them are valid: the stereo shadow from per-row block minima
    (`_ShadowIndex`), the left band, flying pixels from their four neighbours, the
    disparity noise, range and the dropout fields (bilinear from their coarse grids). Every
    pixel's validity depends on its own draws and the frame's fields only, so the first n
    valid ones in a random order are a uniform sample of the valid pixels.

    candidates: optional (H, W) bool, the only pixels that may be drawn (e.g. those with a
        known geometry). material_at: optional callable, (k,) flat pixel indices -> (k,) int
        material ids into `material_names` (-1 = none). depth_image: also evaluate every other
        pixel and return the whole frame.
    With the noise disabled every surface pixel is valid, and the draw is one
    `rng.choice(N, n, replace=False)` over the N candidates.
    """
    if isinstance(n, (bool, np.bool_)) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n must be a positive integer, got {n!r}")
    depth, _ = _check_inputs(depth_m, intr, baseline_m, cfg, rng, None, None)
    if material_at is not None and material_names is None:
        raise ValueError("material_names is required when material_at is given, got None")
    fr = _Frame(depth, intr, baseline_m, cfg, rng, material_at, material_names)
    fr.whole_too = depth_image
    ok = fr.surface
    if candidates is not None:
        if np.shape(candidates) != intr.shape:
            raise ValueError(f"candidates must have shape {intr.shape}, "
                             f"got {np.shape(candidates)}")
        ok = ok & candidates
    left = np.flatnonzero(ok)
    parts, taken = [], []   # evaluated (idx, result) chunks; (idx, depth, flying) picked
    # the first chunk guesses that about one surface pixel in six is lost to the stereo
    # geometry, range or dropout; later ones go by the valid rate so far
    need, rate = int(n), 0.85
    while need > 0 and left.size:
        k = need if not cfg.enabled else int(math.ceil(need / rate * 1.05)) + 64
        shuffled = k < left.size
        if shuffled:
            sel = rng.choice(left.size, size=k, replace=False)  # in random order
            chunk = left[sel]
        else:  # all the rest, in raster order: the pick among its valid pixels is drawn
            chunk = left
        res = fr.at(chunk)
        parts.append((chunk, res))
        good = np.flatnonzero(res["valid"])
        if good.size > need:
            good = good[:need] if shuffled else \
                good[np.sort(rng.choice(good.size, size=need, replace=False))]
        taken.append((chunk[good], res["depth_m"][good], res["flying"][good]))
        need -= good.size
        rate = max(0.02, float(res["valid"].mean()))
        if need > 0 and shuffled:
            rest = np.ones(left.size, dtype=bool)
            rest[sel] = False
            left = left[rest]
        elif not shuffled:
            left = left[:0]
    if taken:
        idx, z, fly = (np.concatenate(a) for a in zip(*taken))
    else:
        idx, z, fly = np.zeros(0, np.int64), np.zeros(0, np.float32), np.zeros(0, bool)
    order = np.sort(idx.astype(np.int64) << 32 | np.arange(idx.size)) & 0xFFFFFFFF  # argsort
    image = None
    if depth_image:
        # the whole frame's draws follow the chunks'; the pixels already evaluated keep
        # their values
        image = fr.at(None)["depth_m"]
        for chunk, res in parts:
            image.ravel()[chunk] = res["depth_m"]
    return NoisyPixels(idx=idx[order], depth_m=z[order], flying=fly[order],
                       sigma_d_px=float(fr.sigma_d), depth_image=image)
