"""`simstairs predict input=FILE segmenter=baseline|oracle [up=[x,y,z]] out=model.json png=...`"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from simstairs.baselines import BaselineConfig
from simstairs.dataset.readers import read_cloud
from simstairs.io_utils import write_json
from simstairs.modeling import ModelingConfig, model_stairs
from simstairs.segmenters import get_segmenter


@dataclass
class PredictConfig:
    """Segment + model one cloud file (structured-config schema)."""

    #: our shard (.npz) or dataset folder (with `index`), .ply, .pcd, .txt (the paper's format)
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


def predict_cloud(points: np.ndarray, *, segmenter: str, up=None, labels=None,
                  modeling: ModelingConfig | None = None, baseline: BaselineConfig | None = None,
                  rng: np.random.Generator | None = None, checkpoint: str = "",
                  device: str = "cpu", camera_frame: bool | None = None,
                  cam_height_m: float | None = None, passes: int = 1):
    """(labels, StairModel, segment seconds) for one cloud. camera_frame: the points are in
    the depth camera's optical frame (`model_stairs`; None: when up is None); cam_height_m:
    the camera's height above the robot's stand surface, None if unknown (segmenters, and
    the modeling's tread completion); passes: pointnet2's forward passes (`get_segmenter`)."""
    seg = get_segmenter(segmenter, baseline, checkpoint, device, passes=passes)
    t0 = time.perf_counter()
    pred = seg(points, up=up, labels=labels, rng=rng, cam_height_m=cam_height_m)
    t_seg = time.perf_counter() - t0
    model = model_stairs(points, pred, up=up, cfg=modeling, rng=rng, camera_frame=camera_frame,
                         cam_height_m=cam_height_m)
    return pred, model, t_seg


def read_input(path: str, index: int, up: list[float]):
    """The InputCloud of a command's `input=`/`index=`/`up=` (clear errors for empty/bad ones)."""
    if not path:
        raise ValueError("input= is required (a .ply, .pcd, .txt, .npz shard or dataset folder)")
    if up and len(up) != 3:
        raise ValueError(f"up must be [x, y, z], got {list(up)!r}")
    return read_cloud(path, index=index, up=np.asarray(up, float) if up else None)


def run(cfg: PredictConfig) -> dict[str, Any]:
    if not (isinstance(cfg.cam_height_m, (int, float)) and np.isfinite(cfg.cam_height_m)
            and cfg.cam_height_m >= 0):
        raise ValueError(f"cam_height_m must be a height >= 0 (m; 0 = unknown); got "
                         f"{cfg.cam_height_m!r}")
    cloud = read_input(cfg.input, cfg.index, cfg.up)
    up = cloud.up if (cfg.up or cfg.use_sample_up) else None
    rng = np.random.default_rng(cfg.seed)
    pts, labels = cloud.points, cloud.labels
    if cfg.max_points and len(pts) > cfg.max_points:
        keep = np.sort(rng.choice(len(pts), cfg.max_points, replace=False))
        pts = pts[keep]
        labels = None if labels is None else labels[keep]
    pred, model, t_seg = predict_cloud(pts, segmenter=cfg.segmenter, up=up, labels=labels,
                                       modeling=cfg.modeling, baseline=cfg.baseline, rng=rng,
                                       checkpoint=cfg.checkpoint, device=cfg.device,
                                       camera_frame=cloud.frame == "camera",
                                       cam_height_m=cfg.cam_height_m or None,
                                       passes=cfg.passes)
    out = model.to_json_dict()
    out["timing_s"] = {**out.get("timing_s", {}), "segment": t_seg,
                       "pipeline": t_seg + (out.get("timing_s", {}).get("total") or 0.0)}
    out["input"] = {"source": cloud.source, "frame": cloud.frame, "num_points": int(len(pts)),
                    "num_points_file": int(cloud.num_points),
                    "num_invalid_dropped": int(cloud.num_invalid_dropped),
                    "segmenter": cfg.segmenter,
                    "up": None if up is None else [float(v) for v in up]}
    if cloud.truth is not None:
        t = cloud.truth
        treads = ~t.is_landing
        out["truth"] = {"step_heights_m": [float(v) for v in t.rise_m[treads]],
                        "step_depths_m": [None if not math.isfinite(v) else float(v)
                                          for v in t.going_m[treads]]}
    paths: dict[str, Any] = {"json": write_json(Path(cfg.out), out)}
    if cfg.png:
        from simstairs.viz import plot_model

        paths["png"] = plot_model(cfg.png, pts, pred, model, title=f"{Path(cloud.source).name} "
                                  f"({cfg.segmenter})")
    h, d = model.step_height_m, model.step_depth_m
    paths["num_treads"] = model.num_treads
    paths["step_height_m"] = None if h is None else round(h, 4)
    paths["step_depth_m"] = None if d is None else round(d, 4)
    if model.reason:
        paths["reason"] = model.reason
    return paths
