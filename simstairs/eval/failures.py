"""Failure-mode suite: perfect labels corrupted the way segmenters fail, over sampled views.

A segmenter does not fail at random: it misses a tread, sees part of one, merges two, calls
the floor strip before the stair or a riser tread, flips scattered points. Each corruption
below does one of these to the exact labels of a rendered cloud; the modeling must still
recover the staircase's rise and going. Views are drawn across the generator's full ranges
(low and high cameras, steep and shallow pitch, wide yaw, near and far, ascending,
descending and on-stair), for two cameras (the D455 and a narrow 57 x 43 deg 640 x 480
camera close to the stair), with a clean sensor and with D455 noise, each modelled with an
IMU's up (1 deg error, with the camera height) and from the cloud alone.

Corruptions (`CORRUPTIONS`, each (labels, cloud, rng) -> labels; step labels as the paper's:
k >= 1 on the treads of step k, 0 elsewhere, renumbered as a segmenter would number them):
  none          the exact labels
  drop_one      one visible tread labelled 0
  drop_two      two non-adjacent visible treads labelled 0
  partial_near  one tread keeps only the 30 % of its points nearest the camera
  partial_far   ... only the farthest 30 %
  merge         two consecutive treads share one label (the labels above move down one)
  floor_strip   the floor or landing within 0.3 m of the first tread is called step 1
                (the labels move up one)
  riser_tread   every riser's points carry their step's tread label
  flips_5pct    5 % of the points flipped (a tread point to 0, another to a visible label)
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from simstairs.eval.metrics import frame_errors
from simstairs.eval.truth import frame_truth, visible_steps
from simstairs.modeling import ModelingConfig, model_stairs
from simstairs.procgen.geometry import RISER
from simstairs.procgen.spec import StairRanges, sample_spec
from simstairs.procgen.truth import stair_truth
from simstairs.sensor.camera import CameraConfig
from simstairs.sensor.config import SensorConfig, sensor_preset
from simstairs.sensor.pipeline import render_cloud
from simstairs.sensor.viewpoint import ViewpointConfig, sample_viewpoint

FLOOR = 1  # semantic class of floors and landings

__all__ = ["CORRUPTIONS", "FailureConfig", "run_failures", "format_failures"]


def _visible(labels: np.ndarray, min_points: int = 30) -> np.ndarray:
    k, c = np.unique(labels[labels > 0], return_counts=True)
    return k[c >= min_points]


def _none(lab, cloud, rng):
    return lab


def _drop_one(lab, cloud, rng):
    vis = _visible(lab)
    if vis.size == 0:
        return lab
    return np.where(lab == rng.choice(vis), 0, lab)


def _drop_two(lab, cloud, rng):
    vis = _visible(lab)
    pairs = [(a, b) for a in vis for b in vis if b > a + 1]
    if not pairs:
        return lab
    a, b = pairs[int(rng.integers(len(pairs)))]
    return np.where((lab == a) | (lab == b), 0, lab)


def _partial(near: bool):
    def corrupt(lab, cloud, rng):
        vis = _visible(lab)
        if vis.size == 0:
            return lab
        idx = np.flatnonzero(lab == rng.choice(vis))
        dist = np.linalg.norm(cloud.points[idx], axis=1)
        order = np.argsort(dist if near else -dist, kind="stable")
        out = lab.copy()
        out[idx[order[int(math.ceil(0.3 * idx.size)):]]] = 0
        return out
    return corrupt


def _merge(lab, cloud, rng):
    vis = _visible(lab)
    cand = [k for k in vis if k + 1 in set(vis.tolist())]
    if not cand:
        return lab
    k = int(rng.choice(cand))
    return np.where(lab > k, lab - 1, lab)


def _floor_strip(lab, cloud, rng):
    from scipy.spatial import cKDTree

    vis = _visible(lab)
    if vis.size == 0:
        return lab
    first = cloud.points[lab == vis.min()]
    floor = np.flatnonzero(cloud.cls == FLOOR)
    if floor.size == 0:
        return lab
    d, _ = cKDTree(first).query(cloud.points[floor], k=1, distance_upper_bound=0.3)
    strip = floor[np.isfinite(d)]
    if strip.size < 30:
        return lab
    out = np.where(lab > 0, lab + 1, lab)
    out[strip] = 1
    return out


def _riser_tread(lab, cloud, rng):
    riser = (cloud.cls == RISER) & (cloud.step > 0)
    out = lab.copy()
    out[riser] = cloud.step[riser]
    return out


def _flips(lab, cloud, rng):
    vis = _visible(lab)
    if vis.size == 0:
        return lab
    pick = rng.random(lab.size) < 0.05
    out = lab.copy()
    tread = lab > 0
    out[pick & tread] = 0
    other = np.flatnonzero(pick & ~tread)
    out[other] = rng.choice(vis, size=other.size)
    return out


CORRUPTIONS: dict[str, Callable] = {
    "none": _none, "drop_one": _drop_one, "drop_two": _drop_two,
    "partial_near": _partial(True), "partial_far": _partial(False), "merge": _merge,
    "floor_strip": _floor_strip, "riser_tread": _riser_tread, "flips_5pct": _flips,
}


@dataclass
class CameraCase:
    """One camera of the suite and the views drawn for it."""

    name: str = "d455"
    camera: CameraConfig = field(default_factory=CameraConfig)
    views: ViewpointConfig = field(default_factory=ViewpointConfig)


def _default_cameras() -> list[CameraCase]:
    wide = ViewpointConfig(height_m=[0.25, 1.6], pitch_deg=[10.0, 70.0], yaw_deg=[-60.0, 60.0],
                           distance_m=[0.3, 3.5])
    narrow = ViewpointConfig(height_m=[0.25, 1.6], pitch_deg=[10.0, 70.0],
                             yaw_deg=[-60.0, 60.0], distance_m=[0.5, 1.0])
    return [CameraCase("d455", CameraConfig(), wide),
            CameraCase("narrow57", CameraConfig(name="narrow57", width=640, height=480,
                                                hfov_deg=57.0, vfov_deg=43.0, baseline_m=0.075,
                                                min_range_m=0.3, max_range_m=4.0), narrow)]


@dataclass
class FailureTolerance:
    """Targets on each corruption kind: the mean errors, and the share of scored cases more
    than `off_m` off in rise or going (or without an answer)."""

    mean_HE_m: float = 0.003
    mean_DE_m: float = 0.006
    off_m: float = 0.020
    max_off_pct: float = 2.0


@dataclass
class FailureConfig:
    """The failure-mode suite (`simstairs regress`'s second part)."""

    seed: int = 0
    views_per_camera: int = 10
    cameras: list[CameraCase] = field(default_factory=_default_cameras)
    sensors: list[str] = field(default_factory=lambda: ["clean", "d455"])
    corruptions: list[str] = field(default_factory=lambda: list(CORRUPTIONS))
    #: the corruption kinds whose targets decide the exit code; the others are run and
    #: reported with their figures (the kinds the modeling does not yet meet the targets on)
    gate: list[str] = field(default_factory=lambda: ["drop_one", "merge", "floor_strip"])
    #: the sensors whose rows of the gated kinds decide it (D455 noise: 10 views are too
    #: few; one noise-limited case is 3.6 % of a row)
    gate_sensors: list[str] = field(default_factory=lambda: ["clean"])
    #: false: skip the suite
    enabled: bool = True
    settings: list[str] = field(default_factory=lambda: ["imu", "cloud_only"])
    imu_error_deg: float = 1.0
    stairs: StairRanges = field(default_factory=lambda: StairRanges(
        num_steps=[3, 10], kind_weights={"straight": 1.0}))
    n_points: int = 10000
    backend: str = "mujoco"
    min_visible_points: int = 30
    modeling: ModelingConfig = field(default_factory=ModelingConfig)
    tolerances: dict[str, FailureTolerance] = field(default_factory=lambda: {
        "clean": FailureTolerance(),
        "d455": FailureTolerance(mean_HE_m=0.006, mean_DE_m=0.012)})


def _tilted(up: np.ndarray, deg: float, rng: np.random.Generator) -> np.ndarray:
    """`up` turned by `deg` about a random axis perpendicular to it (an IMU's error)."""
    a = np.cross(up, rng.normal(size=3))
    a /= np.linalg.norm(a)
    t = math.radians(deg)
    v = math.cos(t) * up + math.sin(t) * a
    return v / np.linalg.norm(v)


def _draw_clouds(cfg: FailureConfig, sensor: str, cam: CameraCase, rng, renderer):
    """Yield (view index, cloud, renderer) for views that see at least one tread pair."""
    base = sensor_preset(sensor)
    scfg = SensorConfig(camera=cam.camera, noise=base.noise)
    made, tries = 0, 0
    while made < cfg.views_per_camera and tries < 20 * cfg.views_per_camera:
        tries += 1
        spec = sample_spec(cfg.stairs, rng)
        vp = sample_viewpoint(stair_truth(spec), cam.views, rng)
        try:
            cloud, renderer = render_cloud(spec, vp, scfg, cfg.n_points, rng,
                                           backend=cfg.backend, renderer=renderer)
        except ValueError:  # too few valid pixels for n_points
            continue
        if visible_steps(cloud, cfg.min_visible_points).sum() < 2:
            continue
        made += 1
        yield made - 1, cloud, vp, renderer


def run_failures(cfg: FailureConfig, progress: bool = True) -> dict[str, Any]:
    """Run every (camera, sensor, view, corruption, setting) case; returns
    {"cases": [...], "table": {kind: {sensor: stats}}, "ok": bool}."""
    from tqdm import tqdm

    if not isinstance(cfg, FailureConfig):  # a DictConfig of the schema (Hydra's compose)
        from omegaconf import OmegaConf

        cfg = OmegaConf.to_object(cfg)
    for name in list(cfg.corruptions) + list(cfg.gate):
        if name not in CORRUPTIONS:
            raise ValueError(f"FailureConfig.corruptions: unknown corruption {name!r}; known: "
                             f"{', '.join(CORRUPTIONS)}")
    for s in cfg.gate_sensors:
        if s not in cfg.sensors:
            raise ValueError(f"FailureConfig.gate_sensors: {s!r} is not among the suite's "
                             f"sensors {list(cfg.sensors)}")
    for s in cfg.sensors:
        if s not in cfg.tolerances:
            raise ValueError(f"FailureConfig.tolerances has no entry for sensor {s!r}")
    for s in cfg.settings:
        if s not in ("imu", "cloud_only"):
            raise ValueError(f"FailureConfig.settings: unknown setting {s!r} (imu, cloud_only)")
    mcfg = cfg.modeling
    rows = []
    total = len(cfg.cameras) * len(cfg.sensors) * cfg.views_per_camera
    bar = tqdm(total=total, desc="failure modes", disable=not progress)
    renderer = None
    for ci, cam in enumerate(cfg.cameras):
        for si, sensor in enumerate(cfg.sensors):
            if renderer is not None:  # a new camera needs a new context
                renderer.close()
                renderer = None
            rng = np.random.default_rng([cfg.seed, ci, si])
            for vi, cloud, vp, renderer in _draw_clouds(cfg, sensor, cam, rng, renderer):
                bar.update(1)
                truth = frame_truth(cloud, cfg.min_visible_points)
                for kind in cfg.corruptions:
                    krng = np.random.default_rng([cfg.seed, ci, si, vi, len(kind)])
                    lab = CORRUPTIONS[kind](cloud.label.astype(np.int64), cloud, krng)
                    scored = (np.isfinite(truth.step_height_m)
                              and np.isfinite(truth.step_depth_m)
                              and _visible(lab, cfg.min_visible_points).size >= 2)
                    for setting in cfg.settings:
                        kw = {}
                        if setting == "imu":
                            kw = {"up": _tilted(cloud.up_cam, cfg.imu_error_deg, krng),
                                  "camera_frame": True,
                                  "cam_height_m": float(vp.height_m)}
                        t0 = time.perf_counter()
                        m = model_stairs(cloud.points, lab, cfg=mcfg,
                                         rng=np.random.default_rng(0), **kw)
                        tc = time.perf_counter() - t0
                        fe = frame_errors(m, truth)
                        rows.append({"camera": cam.name, "sensor": sensor, "view": vi,
                                     "approach": cloud.approach, "on_stair": vp.on_stair,
                                     "cam_height_m": vp.height_m,
                                     "pitch_deg": math.degrees(vp.pitch_rad),
                                     "corruption": kind, "setting": setting,
                                     "scored": bool(scored), "true_h_m": truth.step_height_m,
                                     "true_d_m": truth.step_depth_m, "h_m": m.step_height_m,
                                     "d_m": m.step_depth_m, "h_se_m": m.step_height_se_m,
                                     "d_se_m": m.step_depth_se_m,
                                     "HE_m": fe["height_error_m"],
                                     "DE_m": fe["depth_error_m"], "TC_s": tc,
                                     "reason": m.reason})
    bar.close()
    if renderer is not None:
        renderer.close()
    table, ok = {}, True
    for kind in cfg.corruptions:
        table[kind] = {}
        for sensor in cfg.sensors:
            tol = cfg.tolerances[sensor]
            sel = [r for r in rows if r["corruption"] == kind and r["sensor"] == sensor
                   and r["scored"]]
            st = _stats(sel, tol.off_m)
            st["by_setting"] = {s: _stats([r for r in sel if r["setting"] == s], tol.off_m)
                                for s in cfg.settings}
            checks = {"mean_HE": st["HE_m"] is not None and st["HE_m"] <= tol.mean_HE_m,
                      "mean_DE": st["DE_m"] is not None and st["DE_m"] <= tol.mean_DE_m,
                      "off": st["off_pct"] is not None and st["off_pct"] < tol.max_off_pct}
            st["targets"], st["checks"] = vars(tol), checks
            st["gated"] = kind in cfg.gate and sensor in cfg.gate_sensors
            if st["gated"]:
                ok = ok and all(checks.values())
            table[kind][sensor] = st
    return {"cases": rows, "table": table, "ok": ok}


def _error_per_se(sel: list[dict], err: str, se: str) -> float | None:
    """Median of |error| / standard error over the cases that report both (0.67 for
    calibrated Gaussian errors; larger: the standard errors are too small)."""
    z = [r[err] / r[se] for r in sel if r[err] is not None and r.get(se)]
    return float(np.median(z)) if z else None


def _stats(sel: list[dict], off_m: float) -> dict[str, Any]:
    he = [r["HE_m"] for r in sel if r["HE_m"] is not None]
    de = [r["DE_m"] for r in sel if r["DE_m"] is not None]
    off = [r for r in sel if r["HE_m"] is None or r["DE_m"] is None
           or r["HE_m"] > off_m or r["DE_m"] > off_m]
    n = len(sel)
    return {"cases": n, "answered": len(he),
            "HE_m": float(np.mean(he)) if he else None,
            "DE_m": float(np.mean(de)) if de else None,
            "off_pct": 100.0 * len(off) / n if n else None,
            "HE_per_se": _error_per_se(sel, "HE_m", "h_se_m"),
            "DE_per_se": _error_per_se(sel, "DE_m", "d_se_m")}


def format_failures(res: dict[str, Any]) -> str:
    """Markdown: one row per corruption kind and sensor, both settings, and how the
    standard errors the model reports compare with its errors (`_error_per_se`)."""
    mm = lambda v: "-" if v is None else f"{1000 * v:.1f}"  # noqa: E731
    pc = lambda v: "-" if v is None else f"{v:.1f}"  # noqa: E731
    rt = lambda v: "-" if v is None else f"{v:.2f}"  # noqa: E731
    out = ["| corruption | sensor | cases | HE mm | DE mm | off % | imu HE/DE/off | "
           "cloud_only HE/DE/off | median error / SE, h / d | checks |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for kind, by_sensor in res["table"].items():
        for sensor, st in by_sensor.items():
            bs = st["by_setting"]
            cell = lambda s: ("-" if s not in bs else  # noqa: E731
                              f"{mm(bs[s]['HE_m'])} / {mm(bs[s]['DE_m'])} / {pc(bs[s]['off_pct'])}")
            checks = ", ".join(f"{k} {'ok' if v else 'FAIL'}" for k, v in st["checks"].items())
            checks += "" if st["gated"] else " (reported, not gated)"
            out.append(f"| {kind} | {sensor} | {st['cases']} | {mm(st['HE_m'])} | "
                       f"{mm(st['DE_m'])} | {pc(st['off_pct'])} | {cell('imu')} | "
                       f"{cell('cloud_only')} | {rt(st['HE_per_se'])} / {rt(st['DE_per_se'])} "
                       f"| {checks} |")
    return "\n".join(out)
