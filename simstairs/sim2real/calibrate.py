"""Fit sensor-noise parameters so that simulated frames look like a real capture.

    result = calibrate(capture, CalibrateConfig(...))

1. Real statistics: `simstairs.sim2real.stats.cloud_stats` of the capture (a depth image: the image
   statistics - local noise, holes, flying pixels - need one).
2. A comparable simulated scene: the capture's up (IMU, refined on its treads) gives the
   camera pitch and roll; the learning-free segmenter (`simstairs.baselines`) on the real
   cloud gives the camera height above the floor, the distance to and the yaw against the
   first step, the rise, going, width and number of steps. A `GenerateConfig` with the
   capture's resolution and field of view, narrow viewpoint ranges around those values
   (`scene="match"`; `"random"` keeps the generator's default ranges with the capture's
   pitch) and a clean sensor renders `n_views` frames with `SampleMaker` (once).
3. Search: each candidate noise is applied to the same clean frames with the same seeds
   (common random numbers: the objective is a deterministic function of the parameters),
   their statistics computed on fixed plane pixels (found once on the clean frames), and
   `loss` (squared log ratios of local noise and plane noise per range bin, of the hole
   fraction and of the flying pixels per edge pixel) minimised: coarse 1-D grids, one
   parameter after the other, then Nelder-Mead on all, in log coordinates.
4. Report: `SampleMaker` frames of the same scenes with the base preset's noise ("before",
   e.g. d455) and with the calibrated noise ("after"), their full statistics and distances
   to the real capture, and the calibrated sensor preset (`write_preset`).

The disparity-domain model (docs/design.md §5) is an approximation for a time-of-flight camera:
with `tof=True` the stereo-only artefacts (occlusion shadow, left band, disparity search
limit, subpixel quantisation) are off and sigma_d only sets the depth noise through
sigma_z = z^2 sigma_d / (f B) for the nominal `baseline_m`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Optional

import numpy as np

from simstairs.sim2real.capture import Capture, CaptureConfig, sensor_from_preset
from simstairs.sim2real.report import compare
from simstairs.sim2real.stats import StatsConfig, cloud_stats, depth_stats, merge_stats
from simstairs.validation import check_ints, check_number, check_numbers

__all__ = ["CalibrateConfig", "CalibrationResult", "FIT_PARAMS", "calibrate", "estimate_scene",
           "loss", "preset_yaml", "write_preset"]

# fitted parameter -> (bounds, log-offset of its search coordinate)
FIT_PARAMS: dict[str, tuple[tuple[float, float], float]] = {
    "sigma_d": ((0.005, 3.0), 0.0),
    "undulation_px": ((0.0, 3.0), 0.005),
    "dropout_fraction": ((0.0, 0.5), 0.002),
    "dropout_blob_scale_px": ((1.0, 60.0), 0.0),
    "flying_pixels_prob": ((0.0, 1.0), 0.01),
}
_GRIDS = {
    "sigma_d": [0.01, 0.02, 0.04, 0.07, 0.1, 0.15, 0.2, 0.3, 0.45, 0.7, 1.0, 1.5, 2.5],
    "undulation_px": [0.0, 0.01, 0.02, 0.04, 0.07, 0.1, 0.15, 0.2, 0.3, 0.45, 0.7, 1.0, 1.5],
    "dropout_fraction": [0.0, 0.005, 0.01, 0.02, 0.03, 0.05, 0.08, 0.12, 0.18, 0.25, 0.35],
    "dropout_blob_scale_px": [1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 18.0, 27.0, 40.0],
    "flying_pixels_prob": [0.0, 0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 1.0],
}


@dataclass
class CalibrateConfig(CaptureConfig):
    """`simstairs calibrate`: a sensor preset fitted to a real depth capture.

    Capture fields (real, fx .. height, camera, depth_scale_m, up, attitude): CaptureConfig.
    out: output folder; name: preset name (out/<name>.yaml, camera.name).
    base_sensor: preset (conf/sensor/<name>.yaml, or a path to a preset .yaml) whose noise
        is the "before" of the report and the source of every noise field that is not fitted.
    baseline_m: nominal baseline of the output camera; with the capture's fx it sets the
        f*B of the disparity model (sigma_d is relative to it).
    min_range_m, max_range_m: sensor range; None: from the capture's valid depths.
    tof: time-of-flight camera (no stereo shadow, left band, disparity limit or subpixel
        quantisation; no per-material dropout).
    fit: parameters to fit, any of sigma_d (a fixed value: sigma_d_px_range lo == hi),
        undulation_px, dropout_fraction, dropout_blob_scale_px, flying_pixels_prob.
    scene: "match" (viewpoint and stair from the capture) or "random" (generator defaults,
        the capture's pitch); n_views: simulated frames; seed: all randomness.
    max_evals: objective evaluations of the Nelder-Mead polish (after the coarse grids).
    backend: renderer of the simulated frames; plots: write the PNGs; notes: text for the
    preset file's header comments. stats: the StatsConfig of every statistic.
    """

    out: str = "calibration"
    name: str = "kinect_v2"
    base_sensor: str = "d455"
    baseline_m: float = 0.1
    min_range_m: Optional[float] = None
    max_range_m: Optional[float] = None
    tof: bool = True
    fit: list[str] = field(default_factory=lambda: ["sigma_d", "undulation_px",
                                                    "dropout_fraction", "dropout_blob_scale_px"])
    scene: str = "match"
    n_views: int = 4
    seed: int = 0
    max_evals: int = 80
    backend: str = "mujoco"
    plots: bool = True
    #: free text added to the preset file's header comments (what the capture was)
    notes: str = ""
    stats: StatsConfig = field(default_factory=StatsConfig)


def validate(cfg: CalibrateConfig) -> None:
    o = "CalibrateConfig"
    if not cfg.name or not all(c.isalnum() or c in "_-." for c in cfg.name):
        raise ValueError(f"{o}.name must be a non-empty file-name-safe string, got {cfg.name!r}")
    if not cfg.fit:
        raise ValueError(f"{o}.fit must list at least one of {', '.join(FIT_PARAMS)}")
    for p in cfg.fit:
        if p not in FIT_PARAMS:
            raise ValueError(f"{o}.fit: unknown parameter {p!r}; known: {', '.join(FIT_PARAMS)}")
    if len(set(cfg.fit)) != len(cfg.fit):
        raise ValueError(f"{o}.fit lists a parameter twice: {list(cfg.fit)!r}")
    if cfg.scene not in ("match", "random"):
        raise ValueError(f"{o}.scene must be 'match' or 'random', got {cfg.scene!r}")
    check_ints(cfg, ("n_views", "max_evals"), owner=o)
    check_numbers(cfg, ("baseline_m",), gt=0, owner=o)
    for name in ("min_range_m", "max_range_m"):
        check_number(getattr(cfg, name), f"{o}.{name}", ge=0, finite=False, allow_none=True)


# ---------------------------------------------------------------------------------------------
# The simulated scene


def _view_angles(up: np.ndarray) -> tuple[float, float]:
    """(pitch_deg, roll_deg) of a camera whose gravity-up in its optical frame is `up`
    (inverse of simstairs.io.depth.attitude_to_up)."""
    u = up / np.linalg.norm(up)
    pitch = math.degrees(math.asin(max(-1.0, min(1.0, -u[2]))))
    roll = math.degrees(math.atan2(-u[0], -u[1]))
    return pitch, roll


def estimate_scene(points: np.ndarray, up: np.ndarray, rng: np.random.Generator,
                   max_points: int = 40000) -> dict[str, Any]:
    """Camera pose and stair size of a real capture (camera optical frame, up refined).

    Returns pitch_deg, roll_deg (from up) and, when the learning-free segmenter finds a
    staircase ascending from the surface the camera stands on: height_m, distance_m,
    yaw_deg, lateral_m, rise_m, going_m, width_m, num_steps (else those are None), and
    `found` (bool)."""
    from simstairs.baselines import segment_baseline_result

    pitch, roll = _view_angles(up)
    est: dict[str, Any] = {"pitch_deg": pitch, "roll_deg": roll, "found": False,
                           "height_m": None, "distance_m": None, "yaw_deg": None,
                           "lateral_m": None, "rise_m": None, "going_m": None, "width_m": None,
                           "num_steps": None, "why": ""}
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) > max_points:
        pts = pts[np.sort(rng.choice(len(pts), size=max_points, replace=False))]
    try:
        res = segment_baseline_result(pts, up=up, rng=rng)
    except ValueError as e:
        est["why"] = f"segmenter failed: {e}"
        return est
    stand = [s for s in res.surfaces if s.role == "stand"]
    steps = sorted((s for s in res.surfaces if s.role == "step"), key=lambda s: s.step)
    if res.direction != "up" or not stand or not steps or res.ascent_dir is None:
        est["why"] = (f"no ascending staircase from the stand surface found (direction "
                      f"{res.direction}, {len(steps)} steps, {len(stand)} stand surfaces)")
        return est
    a = np.asarray(res.ascent_dir, float)
    u = np.asarray(res.up, float)
    fwd = np.array([0.0, 0.0, 1.0])
    fh = fwd - (fwd @ u) * u
    fh /= np.linalg.norm(fh)
    yaw = math.degrees(math.atan2(float(np.cross(a, fh) @ u), float(a @ fh)))
    v = np.cross(u, a)
    lat = []
    for s in steps:
        sel = res.labels == s.step
        if sel.sum() >= 20:
            q = pts[sel] @ v
            lat.append(np.percentile(q, [2, 98]))
    width = max((hi - lo for lo, hi in lat), default=None)
    centre = float(np.mean([0.5 * (lo + hi) for lo, hi in lat])) if lat else 0.0
    depths = [s.depth_m for s in steps[:-1] if math.isfinite(s.depth_m)] or \
        [s.depth_m for s in steps if math.isfinite(s.depth_m)]
    numbers = [s.step for s in res.surfaces if s.step > 0]
    est.update(found=True, height_m=float(-stand[0].height_m),
               distance_m=float(steps[0].s_lo_m) if math.isfinite(steps[0].s_lo_m) else None,
               yaw_deg=yaw, lateral_m=-centre, rise_m=float(res.rise_m) if res.rise_m else None,
               going_m=float(np.median(depths)) if depths else None,
               width_m=float(width) if width is not None else None,
               num_steps=int(max(numbers)) if numbers else len(steps))
    pitch2, roll2 = _view_angles(u)
    est.update(pitch_deg=pitch2, roll_deg=roll2)
    return est


def camera_for(intr, name: str, baseline_m: float, min_range_m: float, max_range_m: float):
    """CameraConfig with the capture's resolution and field of view (square pixels assumed
    only through fx / fy; the principal point is centred)."""
    from simstairs.sensor.camera import CameraConfig

    hfov = 2.0 * math.degrees(math.atan(intr.width / 2.0 / intr.fx))
    vfov = 2.0 * math.degrees(math.atan(intr.height / 2.0 / intr.fy))
    return CameraConfig(name=name, width=int(intr.width), height=int(intr.height),
                        hfov_deg=round(hfov, 4), vfov_deg=round(vfov, 4),
                        baseline_m=float(baseline_m), min_range_m=float(min_range_m),
                        max_range_m=float(max_range_m))


def scene_config(est: dict[str, Any], camera, noise, cfg: CalibrateConfig):
    """The GenerateConfig of the simulated frames (clean or with `noise`)."""
    from simstairs.procgen.spec import StairRanges
    from simstairs.dataset.generate import GenerateConfig
    from simstairs.sensor.config import SensorConfig
    from simstairs.sensor.viewpoint import ViewpointConfig

    area = camera.width * camera.height / (848 * 480)
    p, r = est["pitch_deg"], est["roll_deg"]
    vp = ViewpointConfig(approach_weights={"ascending": 1.0}, pitch_deg=[p - 1.5, p + 1.5],
                         roll_deg=[r - 1.0, r + 1.0], aim=False,
                         min_tread_pixels=max(50, int(1500 * area)), max_tries=100)
    stairs = StairRanges()
    if cfg.scene == "match" and est.get("found"):
        h, d = est["height_m"], est["distance_m"]
        vp.height_m = [max(0.05, h - 0.03), h + 0.03]
        if d is not None:
            vp.distance_m = [max(0.05, d - 0.05), max(0.1, d + 0.05)]
        y = est["yaw_deg"] or 0.0
        vp.yaw_deg = [y - 3.0, y + 3.0]
        w = est["width_m"]
        if w and w > 0.3:
            lf = max(-0.4, min(0.4, (est["lateral_m"] or 0.0) / w))
            vp.lateral_frac = [lf - 0.05, lf + 0.05]
            stairs.width_m = [0.9 * w, 1.1 * w]
        if est["rise_m"]:
            stairs.rise_m = [est["rise_m"] - 0.005, est["rise_m"] + 0.005]
        if est["going_m"]:
            g = max(0.15, est["going_m"])
            stairs.going_m = [g - 0.01, g + 0.01]
        n = max(2, int(est["num_steps"] or 5))
        stairs.num_steps = [n, n]
        stairs.kind_weights = {"straight": 1.0}
        stairs.open_riser_prob = 0.0
    else:
        vp.pitch_deg = [max(0.0, p - 3.0), p + 3.0]
    return GenerateConfig(n=cfg.n_views, seed=cfg.seed, n_points=500, backend=cfg.backend,
                          keep_depth=True, progress=False, stairs=stairs,
                          sensor=SensorConfig(camera=camera, noise=noise), viewpoint=vp)


def render_frames(gcfg) -> list[Any]:
    """`gcfg.n` LabeledClouds (with depth_mm) made by SampleMaker."""
    from simstairs.dataset.generate import GenerationError, SampleMaker

    maker = SampleMaker(gcfg)
    try:
        out = []
        for i in range(gcfg.n):
            try:
                out.append(maker.make(i).cloud)
            except GenerationError as e:
                raise ValueError(f"the simulated scene matching the capture cannot be rendered: "
                                 f"{e}") from e
        return out
    finally:
        maker.close()


# ---------------------------------------------------------------------------------------------
# Objective

def _weighted_log_rms(real_curve, sim_curve, weights, eps: float = 0.0) -> float | None:
    """Weighted mean of squared log(sim / real) over the bins both have (None: no bin)."""
    if real_curve is None or sim_curve is None:
        return None
    num = den = 0.0
    for a, b, w in zip(real_curve, sim_curve, weights):
        if a is None or b is None or a + eps <= 0 or b + eps <= 0 or w <= 0:
            continue
        num += w * math.log((b + eps) / (a + eps)) ** 2
        den += w
    return num / den if den > 0 else None


def loss(real: dict[str, Any], sim: dict[str, Any], fit: list[str]) -> float:
    """Squared log-ratio mismatch of the statistics the fitted parameters control.

    Local noise (sigma_d) and plane noise (sigma_d and undulation) per range bin, the invalid
    fraction per range bin (dropout_fraction; invalid pixels binned by the depth of their
    nearest valid pixel), the mean size of the holes (dropout_blob_scale_px),
    flying pixels per edge pixel (flying_pixels_prob). Curves average over the bins both
    have, the noise curves weighted by the square root of the real sample count of the bin,
    the invalid curve by the real pixel count (the model's dropout does not depend on range:
    it is matched where the capture has its pixels, not in the sky or beyond the range); a
    curve with no common bin costs 4."""
    ro, so = real.get("organized"), sim.get("organized")
    if ro is None or so is None:
        raise ValueError("loss needs image statistics (organized depth) of both")
    tot = 0.0

    def add(v, w=1.0):
        nonlocal tot
        tot += w * (4.0 if v is None else v)

    if "sigma_d" in fit or "undulation_px" in fit:
        add(_weighted_log_rms(ro["local_noise_m"], so["local_noise_m"],
                              np.sqrt(ro["local_count"])))
        add(_weighted_log_rms(real["plane_noise_m"], sim["plane_noise_m"],
                              np.sqrt(real["plane_count"])))
    if "dropout_fraction" in fit:
        add(_weighted_log_rms(ro["invalid_fraction_by_range"], so["invalid_fraction_by_range"],
                              np.asarray(ro["px_count"], float), eps=0.002))
    if "dropout_blob_scale_px" in fit:
        add(math.log((so["mean_hole_px"] + 1.0) / (ro["mean_hole_px"] + 1.0)) ** 2, 0.5)
    if "flying_pixels_prob" in fit:
        add(math.log((so["flying_per_edge"] + 0.01) / (ro["flying_per_edge"] + 0.01)) ** 2, 0.5)
    return float(tot)


class _Sim:
    """Clean frames + fixed plane pixels; `stats(noise)` applies a noise config to them."""

    def __init__(self, frames, baseline_m: float, cfg: StatsConfig, seed: int):
        from simstairs.sim2real.stats import _normals, find_planes

        self.frames = []
        self.cfg = cfg
        self.baseline_m = baseline_m
        self.seed = seed
        for k, c in enumerate(frames):
            depth = c.depth_mm.astype(np.float32) / np.float32(1000.0)
            pix = np.flatnonzero(depth.ravel() > 0)
            pts = c.intr.backproject(depth.astype(np.float64)).reshape(-1, 3)[pix]
            rng = np.random.default_rng([seed, 11, k])
            sub = np.arange(len(pts))
            if cfg.max_points and len(pts) > cfg.max_points:
                sub = np.sort(rng.choice(len(pts), size=cfg.max_points, replace=False))
            nrm = _normals(pts[sub], cfg)
            planes = find_planes(pts[sub], nrm, np.asarray(c.up_cam, float), cfg, True)
            members = [pix[sub[m]] for m in planes.members]
            self.frames.append((depth, c.intr, planes.up, members))

    def stats(self, noise, baseline_m: float | None = None) -> dict[str, Any]:
        from simstairs.sensor.noise import apply_noise

        out = []
        b = self.baseline_m if baseline_m is None else baseline_m
        for k, (depth, intr, up, members) in enumerate(self.frames):
            nd = apply_noise(depth, intr, b, noise,
                             np.random.default_rng([self.seed, 12, k]))
            if not nd.valid.any():
                continue
            out.append(depth_stats(nd.depth_m, intr, up=up, cfg=self.cfg,
                                   rng=np.random.default_rng([self.seed, 13, k]),
                                   plane_pixels=members, with_normals=False))
        if not out:
            raise ValueError("the simulated frames have no valid pixel with this noise")
        return merge_stats(out)


def _with(noise, params: dict[str, float]):
    kw = {}
    for k, v in params.items():
        if k == "sigma_d":
            kw["sigma_d_px_range"] = (float(v), float(v))
        else:
            kw[k] = float(v)
    return replace(noise, **kw)


def _search(sim: _Sim, real: dict[str, Any], template, start: dict[str, float],
            fit: list[str], max_evals: int) -> tuple[dict[str, float], float, list]:
    """Coarse grids one parameter at a time (two sweeps), then Nelder-Mead in log coords."""
    from scipy.optimize import minimize

    history: list[dict[str, Any]] = []
    cache: dict[tuple, float] = {}

    def f(params: dict[str, float]) -> float:
        key = tuple(round(params[k], 6) for k in fit)
        if key not in cache:
            val = loss(real, sim.stats(_with(template, params)), fit)
            cache[key] = val
            history.append({**{k: float(params[k]) for k in fit}, "loss": val})
        return cache[key]

    cur = {k: float(start[k]) for k in fit}
    # sweep order: the noise first (local noise depends on sigma_d only), then the rest
    order = [k for k in ("sigma_d", "undulation_px", "dropout_fraction", "dropout_blob_scale_px",
                         "flying_pixels_prob") if k in fit]
    for _ in range(2):
        for k in order:
            best = min(_GRIDS[k], key=lambda v: f({**cur, k: v}))
            cur[k] = best

    def to_x(p):
        return np.array([math.log(p[k] + FIT_PARAMS[k][1]) for k in fit])

    def from_x(x):
        out = dict(cur)
        for k, xi in zip(fit, x):
            (lo, hi), off = FIT_PARAMS[k]
            out[k] = float(min(hi, max(lo, math.exp(xi) - off)))
        return out

    x0 = to_x(cur)
    simplex = [x0] + [x0 + np.eye(len(fit))[i] * 0.3 for i in range(len(fit))]
    res = minimize(lambda x: f(from_x(x)), x0, method="Nelder-Mead",
                   options={"initial_simplex": np.array(simplex), "maxfev": max_evals,
                            "xatol": 0.01, "fatol": 1e-5})
    best = from_x(res.x)
    fbest = f(best)
    # keep the grid point when the polish did not improve on it
    if f(cur) < fbest:
        best, fbest = cur, f(cur)
    return best, fbest, history


# ---------------------------------------------------------------------------------------------
# Front door


@dataclass
class CalibrationResult:
    """sensor: the calibrated SensorConfig; params: fitted values; loss_before/after: the
    objective with the base preset's noise / calibrated noise (on the search frames);
    real, before, after: statistics dicts (before/after: SampleMaker frames with full
    statistics); dist_before/after: `report.compare` of them with the real statistics;
    scene: the estimate of the capture's scene; history: every objective evaluation."""

    sensor: Any
    params: dict[str, float]
    loss_before: float
    loss_after: float
    real: dict[str, Any]
    before: dict[str, Any]
    after: dict[str, Any]
    dist_before: dict[str, Any]
    dist_after: dict[str, Any]
    scene: dict[str, Any]
    history: list[dict[str, Any]]
    before_depth: np.ndarray | None = None
    after_depth: np.ndarray | None = None


def _frame_stats(frames, cfg: StatsConfig, seed: int) -> dict[str, Any]:
    out = []
    for k, c in enumerate(frames):
        depth = c.depth_mm.astype(np.float64) / 1000.0
        out.append(depth_stats(depth, c.intr, up=c.up_cam, cfg=cfg,
                               rng=np.random.default_rng([seed, 14, k])))
    return merge_stats(out)


def calibrate(capture: Capture, cfg: CalibrateConfig, real_stats: dict | None = None,
              log=None) -> CalibrationResult:
    """Fit `cfg.fit` of the noise model to `capture` (see the module docstring)."""
    from simstairs.sensor.config import SensorConfig
    from simstairs.sensor.noise import noise_preset

    validate(cfg)
    say = log or (lambda msg: None)
    base = sensor_from_preset(cfg.base_sensor, "base_sensor")
    if capture.depth_m is None or capture.intr is None:
        raise ValueError(f"real={capture.source!r}: calibration needs a depth image (.png / .npy "
                         f"with intrinsics) or one of our samples with a depth image")
    if not capture.optical:
        raise ValueError(f"real={capture.source!r}: calibration needs a camera-frame capture")
    scfg = cfg.stats
    rng = np.random.default_rng([cfg.seed, 10])
    if real_stats is None:
        real_stats = cloud_stats(capture.points, up=capture.up, organized=capture.depth_m,
                                 intr=capture.intr, rng=np.random.default_rng([cfg.seed, 1]),
                                 cfg=scfg)
    up = np.asarray(real_stats["up_used"], float)
    est = estimate_scene(capture.points, up, rng, scfg.max_points or 40000)
    say(f"scene estimate: {est}")
    z = capture.depth_m[capture.depth_m > 0]
    min_r = cfg.min_range_m if cfg.min_range_m is not None else math.floor(z.min() * 100) / 100
    max_r = cfg.max_range_m if cfg.max_range_m is not None else math.ceil(z.max() * 100) / 100
    if not min_r < max_r:
        raise ValueError(f"min_range_m={min_r} must be < max_range_m={max_r} (None: the "
                         f"capture's depth range; set both)")
    cam = camera_for(capture.intr, cfg.name, cfg.baseline_m, min_r, max_r)
    template = replace(base.noise, min_range_m=float(min_r), max_range_m=float(max_r))
    if cfg.tof:
        template = replace(template, stereo_shadow=False, left_band=False, subpixel_px=0.0,
                           max_disparity_px=math.inf,
                           material_dropout={k: 0.0 for k in base.noise.material_dropout})
    start = {"sigma_d": 0.5 * sum(base.noise.sigma_d_px_range),
             "undulation_px": base.noise.undulation_px,
             "dropout_fraction": base.noise.dropout_fraction,
             "dropout_blob_scale_px": base.noise.dropout_blob_scale_px,
             "flying_pixels_prob": base.noise.flying_pixels_prob}
    frames = render_frames(scene_config(est, cam, noise_preset("clean"), cfg))
    sim = _Sim(frames, cam.baseline_m, scfg, cfg.seed)
    say(f"{len(frames)} clean frames rendered; searching {', '.join(cfg.fit)}")
    # the base preset's noise on the same frames (its own baseline): the "before" loss
    before_noise = base.noise
    loss_before = loss(real_stats, sim.stats(before_noise, base.camera.baseline_m), cfg.fit)
    params, loss_after, history = _search(sim, real_stats, template, start, list(cfg.fit),
                                          cfg.max_evals)
    noise = _with(template, params)
    sensor = SensorConfig(camera=cam, noise=noise)
    say(f"fitted {params} loss {loss_before:.4f} -> {loss_after:.4f} ({len(history)} evals)")
    # report: full statistics of SampleMaker frames with the base and the calibrated noise
    cam_before = replace(cam, baseline_m=base.camera.baseline_m)
    fb = render_frames(scene_config(est, cam_before, before_noise, cfg))
    fa = render_frames(scene_config(est, cam, noise, cfg))
    before = _frame_stats(fb, scfg, cfg.seed)
    after = _frame_stats(fa, scfg, cfg.seed)
    return CalibrationResult(
        sensor=sensor, params=params, loss_before=loss_before, loss_after=loss_after,
        real=real_stats, before=before, after=after,
        dist_before=compare(real_stats, before), dist_after=compare(real_stats, after),
        scene=est, history=history,
        before_depth=fb[0].depth_mm.astype(np.float64) / 1000.0,
        after_depth=fa[0].depth_mm.astype(np.float64) / 1000.0)


# ---------------------------------------------------------------------------------------------
# Preset file


def _num(v: float) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float) and math.isinf(v):
        return ".inf" if v > 0 else "-.inf"
    if isinstance(v, float):
        return f"{v:.6g}" if v != int(v) or abs(v) >= 1e6 else f"{v:.1f}"
    return str(v)


def preset_yaml(sensor, *, source: str = "", params: dict[str, float] | None = None,
                tof: bool = True, fB_note: str = "", summary: str = "") -> str:
    """The YAML text of a sensor preset (keys `camera:` and `noise:` like conf/sensor/d455.yaml)."""
    c, n = sensor.camera, sensor.noise
    fx = (c.width / 2.0) / math.tan(math.radians(c.hfov_deg) / 2.0)
    fB = fx * c.baseline_m
    lines = [f"# {c.name}: sensor preset fitted by `simstairs calibrate` to a real capture",
             f"# ({source}). Schema: simstairs/sensor/camera.py (CameraConfig), noise.py (NoiseConfig)."]
    if tof:
        lines += [
            "# The camera is time-of-flight, not stereo: the disparity-domain noise model is an",
            "# approximation. baseline_m is a NOMINAL value that only sets the scale f*B of the",
            f"# model (f*B = {fB:.2f} px*m): sigma_d is the depth noise expressed as a disparity,",
            "# sigma_z = z^2 * sigma_d / (f*B), i.e. a noise growing with z^2 fitted over the",
            "# capture's ranges; undulation_px is the low-frequency, spatially correlated part",
            "# (ToF multipath / wiggling and surface unevenness), dropout_fraction the holes inside",
            "# surfaces (low-reflectance and edge-invalidated pixels), flying_pixels_prob the mixed",
            "# pixels the driver leaves at depth jumps. Stereo-only artefacts are off:",
            "# stereo_shadow, left_band, the disparity search limit and subpixel quantisation.",
        ]
    if params:
        lines.append("# fitted: " + ", ".join(f"{k}={v:.4g}" for k, v in params.items()))
    if summary:
        lines += [f"# {s}" for s in summary.splitlines()]
    lines += [
        "camera:",
        f"  name: {c.name}",
        f"  width: {c.width}",
        f"  height: {c.height}",
        f"  hfov_deg: {_num(float(c.hfov_deg))}",
        f"  vfov_deg: {_num(float(c.vfov_deg))}",
        f"  baseline_m: {_num(float(c.baseline_m))}" + ("           # nominal (ToF)" if tof else ""),
        f"  min_range_m: {_num(float(c.min_range_m))}",
        f"  max_range_m: {_num(float(c.max_range_m))}",
        "noise:",
        f"  enabled: {_num(bool(n.enabled))}",
        f"  sigma_d_px_range: [{_num(float(n.sigma_d_px_range[0]))}, "
        f"{_num(float(n.sigma_d_px_range[1]))}]",
        f"  undulation_px: {_num(float(n.undulation_px))}",
        f"  undulation_scale_px: {_num(float(n.undulation_scale_px))}",
        f"  subpixel_px: {_num(float(n.subpixel_px))}",
        f"  depth_unit_m: {_num(float(n.depth_unit_m))}",
        f"  min_range_m: {_num(float(n.min_range_m))}",
        f"  max_range_m: {_num(float(n.max_range_m))}",
        f"  max_disparity_px: {_num(float(n.max_disparity_px))}",
        f"  stereo_shadow: {_num(bool(n.stereo_shadow))}",
        f"  left_band: {_num(bool(n.left_band))}",
        f"  flying_pixels_prob: {_num(float(n.flying_pixels_prob))}",
        f"  flying_pixel_jump_m: {_num(float(n.flying_pixel_jump_m))}",
        f"  dropout_fraction: {_num(float(n.dropout_fraction))}",
        f"  dropout_blob_scale_px: {_num(float(n.dropout_blob_scale_px))}",
        "  # OmegaConf merges dicts key by key: set a material to 0.0 to switch it off.",
        "  material_dropout: {" + ", ".join(f"{k}: {_num(float(v))}"
                                            for k, v in n.material_dropout.items()) + "}",
        f"  material_blob_scale_px: {_num(float(n.material_blob_scale_px))}",
    ]
    return "\n".join(lines) + "\n"


def write_preset(path, sensor, **kw) -> Path:
    """Write `preset_yaml` to `path` and check it loads back (sensor_config) equal to `sensor`."""
    from simstairs.io.files import atomic_write_bytes
    from simstairs.sensor.config import sensor_config

    path = Path(path)
    atomic_write_bytes(path, preset_yaml(sensor, **kw).encode())
    back = sensor_config(path)
    for part in ("camera", "noise"):
        a, b = getattr(back, part), getattr(sensor, part)
        for f in fields(a):
            va, vb = getattr(a, f.name), getattr(b, f.name)
            if isinstance(vb, float) and isinstance(va, float) and math.isfinite(vb):
                ok = math.isclose(va, vb, rel_tol=1e-5, abs_tol=1e-9)
            elif isinstance(vb, tuple):
                ok = all(math.isclose(x, y, rel_tol=1e-5, abs_tol=1e-9) for x, y in zip(va, vb))
            else:
                ok = va == vb
            if not ok:
                raise ValueError(f"{path}: {part}.{f.name} reads back as {va!r}, wrote {vb!r}")
    return path
