"""Segmenters: one interface, `labels = segment(points, up=..., labels=..., rng=...,
cam_height_m=...)`.

Each returns (N,) int16 labels in the paper's convention (0 = non-step, k >= 1 = step order,
1 = the first step the robot would step onto), which `simstairs.modeling.model_stairs` takes.
- `oracle`: the ground-truth labels that come with a sample (modeling on known geometry);
- `oracle_height`: the ground-truth tread mask, numbered by `order_by_height` (what a
  `model.order=height` net would give if its tread / non-step call were perfect);
- `baseline`: the learning-free plane-segmentation method (simstairs.baselines);
- `pointnet2`: the learned PointNet++ segmenter from a checkpoint (simstairs.nn).
`info`: an optional dict the segmenter fills with the up it used: `up_source` "given" (the
caller's), "estimated" (from the cloud: `simstairs.baselines.up`, baseline and pointnet2),
"camera" (no level surface seen: the camera's -y) or "none" (not used), and `up`.
`cam_height_m`: the camera's height (m) above the surface the robot stands on, where the
robot knows it (leg kinematics); the segmenters that number treads by `order_by_height`
(`oracle_height`, `pointnet2` with model.order=height) then use it for the stand height
(it confirms or replaces the estimate from the points), the baseline for its stand surface
(`order_surfaces`). `oracle` ignores it.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Any, Callable

import numpy as np

from simstairs.validation import count_at_least_one

SEGMENTERS = ("oracle", "oracle_height", "baseline", "pointnet2")
#: the checkpoint shipped with the repository (see README: regenerating it is one command)
SHIPPED_CHECKPOINT = "checkpoints/pointnet2_small.pt"

Segmenter = Callable[..., np.ndarray]


class SegmenterError(ValueError):
    pass


def _report(info: dict | None, source: str, up, note: str = "") -> None:
    """Fill a caller's `info` dict (if any) with the up the segmenter used."""
    if info is not None:
        info["up_source"] = source
        info["up"] = None if up is None else [float(v) for v in np.asarray(up, float)]
        if note:
            info["up_note"] = note


#: the views the net was trained on look along +z within the generator's yaw range
FORWARD_MAX_DEG = 45.0


def _facing_forward(aligned: np.ndarray) -> np.ndarray:
    """The (3, 3) rotation about the vertical (-y) of gravity-aligned points (N, 3) that turns
    the median horizontal direction of the points seen from the sensor (the origin) to +z
    when it lies more than FORWARD_MAX_DEG from it (a cloud in another convention, e.g. a
    ROS body frame looking along +x); None otherwise (a camera's optical frame)."""
    if aligned.shape[0] == 0:
        return None
    x, z = float(np.median(aligned[:, 0])), float(np.median(aligned[:, 2]))
    yaw = np.arctan2(x, z)  # the looking direction's angle from +z, towards +x
    if np.hypot(x, z) == 0.0 or abs(np.degrees(yaw)) <= FORWARD_MAX_DEG:
        return None
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])


def _oracle(points: np.ndarray, *, up=None, labels=None, rng=None,
            cam_height_m=None, info=None) -> np.ndarray:
    if labels is None:
        raise SegmenterError("segmenter=oracle needs ground-truth labels: use one of our samples, "
                             "a PLY with a `label` property or the paper's TXT")
    labels = np.asarray(labels)
    if labels.shape != (len(points),):
        raise SegmenterError(f"oracle labels must have shape ({len(points)},), got {labels.shape}")
    return labels.astype(np.int16)


def _resolve_checkpoint(path: str) -> Path:
    p = Path(path or SHIPPED_CHECKPOINT)
    if not p.is_absolute() and not p.exists():
        repo = Path(__file__).resolve().parent.parent / p  # relative to the repository
        if repo.exists():
            return repo
    if not p.exists():
        raise SegmenterError(f"checkpoint={str(p)!r}: no such file")
    return p


@lru_cache(maxsize=4)
def _load(path: str, device: str):
    """(net with BatchNorm folded for inference (`fuse_for_inference`), config, extra)."""
    from simstairs.nn.pointnet2 import fuse_for_inference, load_checkpoint

    model, cfg, extra = load_checkpoint(path, device)
    return fuse_for_inference(model), cfg, extra


def get_segmenter(name: str, baseline: Any = None, checkpoint: str = "",
                  device: str = "cpu", passes: int = 1) -> Segmenter:
    """The segment function called `name`. baseline: BaselineConfig for `baseline`;
    checkpoint, device: the PointNet++ checkpoint for `pointnet2` (default: the shipped one);
    passes: its forward passes per cloud on different point subsets, probabilities averaged
    (`predict_labels`; ignored by the other segmenters)."""
    try:
        count_at_least_one(passes, "passes")
    except ValueError as e:
        raise SegmenterError(str(e)) from None
    if passes > 1 and name != "pointnet2":
        raise SegmenterError(f"passes={passes}: only segmenter=pointnet2 runs several "
                             f"passes, not {name!r}")
    if name == "oracle":
        return _oracle
    if name == "oracle_height":
        from simstairs.ordering import order_by_height

        def _oracle_height(points, *, up=None, labels=None, rng=None, cam_height_m=None,
                           info=None):
            return order_by_height(points, _oracle(points, labels=labels) > 0, up,
                                   cam_height_m=cam_height_m)

        return _oracle_height
    if name == "baseline":
        from simstairs.baselines import BaselineConfig, segment_baseline_result

        bcfg = baseline if baseline is not None else BaselineConfig()

        def _baseline(points, *, up=None, labels=None, rng=None, cam_height_m=None,
                      info=None):
            res = segment_baseline_result(points, up=up, cfg=bcfg, rng=rng,
                                          cam_height_m=cam_height_m)
            _report(info, res.up_source, res.up)
            return res.labels

        return _baseline
    if name == "pointnet2":
        import torch

        from simstairs.baselines.up import estimate_cloud_up
        from simstairs.nn.pointnet2 import predict_labels, up_alignment

        model, mcfg, _ = _load(str(_resolve_checkpoint(checkpoint)), device)

        def _net(points, *, up=None, labels=None, rng=None, normals=None, cam_height_m=None,
                 info=None):
            # the net was trained on gravity-aligned clouds: without an up vector the
            # camera-frame cloud is aligned by the up estimated from its level surfaces
            if up is None and mcfg.align_up:
                est = estimate_cloud_up(points, rng=np.random.default_rng(0))
                _report(info, est.source, est.up, est.note)
                R = up_alignment(est.up)
            else:
                _report(info, "given" if up is not None else "none", up)
                R = up_alignment(up) if mcfg.align_up else np.eye(3)
            pts = np.asarray(points, dtype=np.float64) @ R.T
            if mcfg.align_up:
                F = _facing_forward(pts)
                if F is not None:
                    pts, R = pts @ F.T, F @ R
            nrm = None if normals is None else np.asarray(normals) @ R.T
            # gravity up in the net's frame (aligned: the optical frame's up)
            up_net = None if up is None or mcfg.align_up else np.asarray(up, np.float64)
            with torch.inference_mode():
                return predict_labels(model, pts, mcfg, device, rng, normals=nrm, up=up_net,
                                      cam_height_m=cam_height_m, passes=passes)

        return _net
    raise SegmenterError(f"segmenter must be one of {SEGMENTERS}, got {name!r}")
