"""`simstairs predict input=FILE segmenter=baseline|oracle [up=[x,y,z]] out=model.json png=...`"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Optional

import numpy as np

from simstairs.baselines import BaselineConfig
from simstairs.io import read_cloud
from simstairs.io.files import check_writable_file, write_json
from simstairs.modeling import ModelingConfig, model_stairs
from simstairs.segmenters import get_segmenter
from simstairs.validation import check_int, check_number


@dataclass
class InputKeys:
    """How a command reads its `input=` beyond the file itself (shared by predict, label)."""

    #: metres per unit of the file's coordinates (0.001 for a cloud in millimetres); a cloud
    #: implausible for metres is refused with a hint
    scale: float = 1.0
    #: a depth image's pinhole intrinsics (px); or camera: a sensor preset (conf/sensor)
    fx: Optional[float] = None
    fy: Optional[float] = None
    cx: Optional[float] = None
    cy: Optional[float] = None
    camera: str = ""
    #: metres per integer unit of a depth image (0.001: millimetres)
    depth_scale_m: float = 0.001
    #: a depth image's IMU attitude [roll_deg, pitch_deg] (simstairs.io.depth), for up
    attitude: Optional[list[float]] = None


@dataclass
class PredictConfig(InputKeys):
    """Segment + model one cloud file (structured-config schema)."""

    #: our shard (.npz) or dataset folder (with `index`), .ply, .pcd, .txt (the paper's
    #: format), or a depth image .png (16-bit) / .npy (with fx fy cx cy or camera)
    input: str = ""
    index: int = 0
    segmenter: str = "baseline"
    #: PointNet++ checkpoint for segmenter=pointnet2 (empty: the shipped one)
    checkpoint: str = ""
    device: str = "cpu"
    #: pointnet2: forward passes on different point subsets, probabilities averaged
    passes: int = 1
    #: gravity-up in the cloud's frame, e.g. [-1, 0, 0] for the Kinect v2 sample, [0, 0, 1]
    #: for a z-up map; empty: the sample's own up for our data, else none (camera frame assumed)
    up: list[float] = field(default_factory=list)
    #: use the sample's stored gravity-up (an IMU) for our data when `up` is not given
    use_sample_up: bool = True
    #: the camera's height (m) above the surface the robot stands on (leg kinematics), for
    #: segmenters that number treads by height; 0: unknown (estimated from the points)
    cam_height_m: float = 0.0
    #: randomly keep at most this many points (0 = all); the paper works on ~10k points
    max_points: int = 10000
    seed: int = 0
    out: str = "model.json"
    png: str = ""
    modeling: ModelingConfig = field(default_factory=ModelingConfig)
    baseline: BaselineConfig = field(default_factory=BaselineConfig)


def _warm_up(segmenter: str, seg, baseline: BaselineConfig | None, modeling, points=None,
             **call) -> None:
    """One-off costs before the timed region: the heavy imports the segmenter and the
    modeling make on their first call (Open3D, scipy's KD-tree), and for the net one call on
    the same points with its own rng (numba kernels compiled, torch's first-call set-up; the
    caller's rng is not touched, so the result is the same)."""
    import importlib

    mods = ["scipy.spatial"]
    if segmenter == "baseline" and (baseline is None or baseline.normal_backend != "scipy"):
        mods.append("open3d")
    if getattr(modeling, "plane_method", "numpy") == "open3d":
        mods.append("open3d")
    for m in mods:
        try:
            importlib.import_module(m)
        except (ImportError, OSError):  # absent or broken (a missing system library): the
            pass  # real call falls back or reports it
    if segmenter == "pointnet2" and points is not None:
        try:
            seg(points, rng=np.random.default_rng(0), **call)
        except Exception:  # the real call reports real errors
            pass


def predict_cloud(points: np.ndarray, *, segmenter: str, up=None, labels=None,
                  modeling: ModelingConfig | None = None, baseline: BaselineConfig | None = None,
                  rng: np.random.Generator | None = None, checkpoint: str = "",
                  device: str = "cpu", camera_frame: bool | None = None,
                  cam_height_m: float | None = None, passes: int = 1,
                  timing: dict[str, float] | None = None, info: dict | None = None):
    """(labels, StairModel, segment seconds) for one cloud. camera_frame: the points are in
    the depth camera's optical frame (`model_stairs`; None: when up is None); cam_height_m:
    the camera's height above the robot's stand surface, None if unknown (segmenters, and
    the modeling's tread completion); passes: pointnet2's forward passes (`get_segmenter`).
    The segment seconds are the per-frame cost: loading the segmenter (a checkpoint) and the
    one-off imports / compilation of a first call come before, in `timing["setup"]` when a
    dict is given. info: a dict the segmenter fills with the up it used (`up_source`,
    `up`: simstairs.segmenters)."""
    t0 = time.perf_counter()
    seg = get_segmenter(segmenter, baseline, checkpoint, device, passes=passes)
    _warm_up(segmenter, seg, baseline, modeling, points, up=up, labels=labels,
             cam_height_m=cam_height_m)
    if timing is not None:
        timing["setup"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    pred = seg(points, up=up, labels=labels, rng=rng, cam_height_m=cam_height_m, info=info)
    t_seg = time.perf_counter() - t0
    model = model_stairs(points, pred, up=up, cfg=modeling, rng=rng, camera_frame=camera_frame,
                         cam_height_m=cam_height_m)
    return pred, model, t_seg


def unused_checkpoint(segmenter: str, checkpoint: str) -> list[str]:
    """The note for a checkpoint= given to a segmenter that loads none ([] otherwise)."""
    if checkpoint and segmenter != "pointnet2":
        return [f"checkpoint={checkpoint!r} is not used: segmenter={segmenter!r} has no "
                f"checkpoint (only segmenter=pointnet2 loads one)"]
    return []


def check_scale(scale: Any, name: str = "scale") -> float:
    if (not isinstance(scale, (int, float)) or isinstance(scale, bool)
            or not math.isfinite(scale) or scale <= 0):
        raise ValueError(f"{name} must be a positive number (metres per unit of the file, "
                         f"0.001 for millimetres), got {scale!r}")
    return float(scale)


def read_input(path: str, index: int, up: list[float], *, scale: float = 1.0, depth=None,
               check_units: bool = True):
    """The InputCloud of a command's `input=`/`index=`/`up=` (clear errors for empty/bad
    ones). scale: metres per unit of the file (points are multiplied by it). depth: an object
    with fx fy cx cy camera depth_scale_m attitude (a PredictConfig / LabelConfig) for depth
    images. A cloud with no valid point, or implausible for metres, is refused
    (`check_metric_units`), naming the file."""
    from simstairs.io.cloud import check_metric_units
    from simstairs.io.readers import DEPTH_SUFFIXES

    if not path:
        raise ValueError("input= is required (a .ply, .pcd, .txt, .npz shard, dataset folder, "
                         "or a .png / .npy depth image)")
    if up and len(up) != 3:
        raise ValueError(f"up must be [x, y, z], got {list(up)!r}")
    scale = check_scale(scale)
    p = Path(path)
    kw: dict[str, Any] = {}
    if p.is_file() and p.suffix.lower() in DEPTH_SUFFIXES:
        from simstairs.sim2real.capture import CaptureConfig, capture_intrinsics

        d = depth
        if d is None:
            raise ValueError(f"input={path!r}: a depth image needs intrinsics: set fx, fy, cx, "
                             f"cy or camera=<sensor preset name>")
        try:
            kw["intr"] = capture_intrinsics(CaptureConfig(real=path, fx=d.fx, fy=d.fy, cx=d.cx,
                                                          cy=d.cy, camera=d.camera), p)
        except ValueError as e:
            raise ValueError(str(e).replace("real=", "input=")) from None
        kw["depth_scale_m"] = d.depth_scale_m
        if d.attitude is not None:
            if up:
                raise ValueError("give up= or attitude=, not both")
            a = list(d.attitude)
            if len(a) != 2:
                raise ValueError(f"attitude must be [roll_deg, pitch_deg], got {d.attitude!r}")
            kw["attitude"] = (float(a[0]), float(a[1]))
    cloud = read_cloud(path, index=index, up=np.asarray(up, float) if up else None, **kw)
    if scale != 1.0:
        cloud = replace(cloud, points=cloud.points * scale)
    if check_units:
        check_metric_units(cloud, scale)
    return cloud


def run(cfg: PredictConfig) -> dict[str, Any]:
    # every check before the (long) computation, and before anything is written
    check_number(cfg.cam_height_m, "cam_height_m", ge=0, unit=" (m; 0 = unknown)")
    check_int(cfg.max_points, "max_points", ge=0, note=" (0 = every point)")
    check_scale(cfg.scale)
    check_writable_file(cfg.out, "out")
    if cfg.png:
        check_writable_file(cfg.png, "png")
    notes = unused_checkpoint(cfg.segmenter, cfg.checkpoint)
    t0 = time.perf_counter()
    cloud = read_input(cfg.input, cfg.index, cfg.up, scale=cfg.scale, depth=cfg)
    t_read = time.perf_counter() - t0
    notes += list(cloud.notes)
    up = cloud.up if (cfg.up or cfg.use_sample_up) else None
    rng = np.random.default_rng(cfg.seed)
    pts, labels = cloud.points, cloud.labels
    if cfg.max_points and len(pts) > cfg.max_points:
        keep = np.sort(rng.choice(len(pts), cfg.max_points, replace=False))
        pts = pts[keep]
        labels = None if labels is None else labels[keep]
    timing: dict[str, float] = {}
    seg_info: dict[str, Any] = {}
    pred, model, t_seg = predict_cloud(pts, segmenter=cfg.segmenter, up=up, labels=labels,
                                       modeling=cfg.modeling, baseline=cfg.baseline, rng=rng,
                                       checkpoint=cfg.checkpoint, device=cfg.device,
                                       camera_frame=cloud.frame == "camera",
                                       cam_height_m=cfg.cam_height_m or None,
                                       passes=cfg.passes, timing=timing, info=seg_info)
    out = model.to_json_dict()
    out["timing_s"] = {**out.get("timing_s", {}), "read": t_read, "setup": timing["setup"],
                       "segment": t_seg,
                       "pipeline": t_seg + (out.get("timing_s", {}).get("total") or 0.0)}
    out["input"] = {"source": cloud.source, "frame": cloud.frame, "num_points": int(len(pts)),
                    "num_points_file": int(cloud.num_points),
                    "num_invalid_dropped": int(cloud.num_invalid_dropped),
                    "scale": cfg.scale, "segmenter": cfg.segmenter,
                    "up": None if up is None else [float(v) for v in up],
                    # the up the segmenter used: given, estimated from the cloud, the
                    # camera's -y (no level surface seen), or none (oracle labels)
                    "up_source": seg_info.get("up_source", "given" if up is not None
                                              else "none"),
                    "segmenter_up": seg_info.get("up")}
    if seg_info.get("up_note"):
        notes.append(seg_info["up_note"])
    if notes:
        out["input"]["notes"] = notes
    if cloud.truth is not None:
        t = cloud.truth
        treads = ~t.is_landing
        out["truth"] = {"step_heights_m": [float(v) for v in t.rise_m[treads]],
                        "step_depths_m": [None if not math.isfinite(v) else float(v)
                                          for v in t.going_m[treads]]}
    paths: dict[str, Any] = {}
    if cfg.png:  # the picture first: a failure there leaves no model.json without its PNG
        from simstairs.viz import plot_model

        Path(cfg.png).parent.mkdir(parents=True, exist_ok=True)
        paths["png"] = plot_model(cfg.png, pts, pred, model, title=f"{Path(cloud.source).name} "
                                  f"({cfg.segmenter})")
    Path(cfg.out).parent.mkdir(parents=True, exist_ok=True)
    paths = {"json": write_json(Path(cfg.out), out), **paths}
    h, d = model.step_height_m, model.step_depth_m
    paths["num_treads"] = model.num_treads
    paths["step_height_m"] = None if h is None else round(h, 4)
    paths["step_depth_m"] = None if d is None else round(d, 4)
    if model.reason:
        paths["reason"] = model.reason
    for i, n in enumerate(notes):
        paths[f"note{i + 1 if len(notes) > 1 else ''}"] = n
    return paths
