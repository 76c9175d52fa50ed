"""`simstairs realism real=FILE sim=DATASET out=DIR`: sim-to-real statistics, real vs sim.

Writes out/realism.json (both statistics dicts and their distances, `simstairs.sim2real`),
out/realism.png (every statistic, real vs sim) and out/depth.png (the real depth image next
to a simulated one). conf/realism.yaml holds the Kinect v2 sample's intrinsics and IMU
attitude as defaults.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from simstairs.sim2real import (CaptureConfig, StatsConfig, cloud_stats, load_capture,
                                merge_stats, write_report)
from simstairs.validation import check_int


@dataclass
class RealismConfig(CaptureConfig):
    """Capture fields: simstairs.sim2real.CaptureConfig (real, fx, fy, cx, cy, width, height,
    camera, depth_scale_m, up, attitude).

    sim: a dataset folder or shard (`simstairs generate`); samples with a stored depth image
        (keep_depth, the default) are compared at full resolution (image statistics too),
        others through their stored clouds.
    sim_samples: how many samples of `sim` (the first ones; 0: all).
    out: output folder. seed: subsampling. plots: write the PNGs. stats: StatsConfig.
    scale: metres per unit of the capture's coordinates (0.001 for a cloud in millimetres;
        a depth image's units are depth_scale_m); a capture implausible for metres is refused.
    """

    scale: float = 1.0
    #: use an incomplete `sim` dataset folder (missing shards); else it is an error
    allow_partial: bool = False
    sim: str = ""
    sim_samples: int = 8
    out: str = "realism"
    seed: int = 0
    plots: bool = True
    stats: StatsConfig = field(default_factory=StatsConfig)


def sim_stats(path: str, k: int, cfg: StatsConfig, seed: int,
              allow_partial: bool = False) -> tuple[dict[str, Any], Any]:
    """Merged statistics of the first `k` samples (0: all) of a dataset and the first
    sample's depth image (or None)."""
    from simstairs.dataset.format import ShardError
    from simstairs.dataset.store import SimDataset

    if not path:
        raise ValueError("sim: no simulated dataset given (set sim=DATASET)")
    check_int(k, "sim_samples", ge=0)
    try:
        ds = SimDataset(path, allow_partial=allow_partial)
        n = len(ds)
    except ShardError as e:
        raise ValueError(f"sim={path!r}: {e}") from e
    if n == 0:
        raise ValueError(f"sim={path!r}: empty dataset (no samples)")
    out, first = [], None
    for i in range(n if k == 0 else min(k, n)):
        c = ds[i].cloud
        rng = np.random.default_rng([seed, 2, i])
        if c.depth_mm is not None:
            depth = c.depth_mm.astype(np.float64) / 1000.0
            if first is None:
                first = depth
            out.append(cloud_stats(None, up=c.up_cam, organized=depth, intr=c.intr, rng=rng,
                                   cfg=cfg))
        else:
            out.append(cloud_stats(c.points, up=c.up_cam, rng=rng, cfg=cfg))
    return merge_stats(out), first


def run(cfg: RealismConfig) -> dict[str, Any]:
    from dataclasses import replace

    from simstairs.apps.predict import check_scale
    from simstairs.io.cloud import check_metric_points

    scale = check_scale(cfg.scale)
    cap = load_capture(cfg)
    if scale != 1.0:
        cap = replace(cap, points=cap.points * scale,
                      depth_m=None if cap.depth_m is None else cap.depth_m * scale)
    check_metric_points(cap.points, cap.source, 0, scale)
    real = cloud_stats(cap.points, up=cap.up, organized=cap.depth_m, intr=cap.intr,
                       rng=np.random.default_rng([cfg.seed, 1]), cfg=cfg.stats,
                       optical=cap.optical)
    sim, sim_depth = sim_stats(cfg.sim, cfg.sim_samples, cfg.stats, cfg.seed, cfg.allow_partial)
    meta = {"real_source": cap.source, "sim_source": str(cfg.sim),
            "sim_frames": int(sim.get("frames", 1))}
    paths = write_report(Path(cfg.out), real, sim, meta, real_depth=cap.depth_m,
                         sim_depth=sim_depth, plots=cfg.plots)
    import json

    dist = json.loads(paths["json"].read_text())["distances"]
    return {**paths, "score": round(dist["score"], 4)}
