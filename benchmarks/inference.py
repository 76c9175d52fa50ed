"""Benchmark: PointNet++ segmentation + modeling per 10k-point frame, and training throughput.

    python benchmarks/inference.py [--checkpoint checkpoints/pointnet2_small.pt] [--frames 30]

Prints median / p95 ms of (a) the pointnet2 segmenter as `simstairs eval` runs it (rotation to
the IMU's up -> point selection -> normals when the net uses them -> indices -> net -> argmax
-> labels back to all points -> step order from heights for `order=height` nets), (b)
model_stairs on those labels, (c) both, on generated d455 frames, plus the training
throughput (samples/s) of a few steps of the `lite`, `tread` and `ssg` nets, batch 8 x 4096.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")


def _stages(clouds, checkpoint: str) -> dict[str, list[float]]:
    """Seconds per stage of the segmenter on each cloud (after 3 warm-up clouds)."""
    import torch
    from scipy.spatial import cKDTree

    from simstairs.modeling.ordering import order_by_height
    from simstairs.nn.ops import collate_indices, estimate_normals
    from simstairs.nn.pointnet2 import load_checkpoint, prepare_inference, up_alignment

    model, cfg, _ = load_checkpoint(checkpoint)
    model.eval()
    names = ("align + select + indices", "normals", "net", "labels to all points",
             "height order")
    out: dict[str, list[float]] = {k: [] for k in names}
    for i, c in enumerate(clouds):
        t = [time.perf_counter()]
        pts = (c.points.astype(np.float64) @ up_alignment(c.up_cam).T).astype(np.float32)
        sel, ci = prepare_inference(pts, cfg, np.random.default_rng(i))
        xyz = pts[sel]
        t.append(time.perf_counter())
        feats = torch.from_numpy(estimate_normals(xyz))[None] if cfg.use_normals else None
        t.append(time.perf_counter())
        with torch.inference_mode():
            lab = model(torch.from_numpy(xyz)[None], collate_indices([ci]), feats)[0]
            lab = lab.argmax(-1).numpy()
        t.append(time.perf_counter())
        _, nn = cKDTree(xyz).query(pts, k=1, workers=-1)
        full = lab[nn]
        t.append(time.perf_counter())
        if cfg.order == "height":
            order_by_height(pts, full > 0)
        t.append(time.perf_counter())
        if i >= 3:
            for k, a, b in zip(names, t, t[1:]):
                out[k].append(b - a)
    return out


def main() -> None:
    import torch

    from simstairs.augment import PointSample
    from simstairs.dataset.generate import GenerateConfig, SampleMaker
    from simstairs.modeling import model_stairs
    from simstairs.nn.loss import csce_loss
    from simstairs.nn.pointnet2 import PointNet2Config, PointNet2Seg, load_checkpoint, tread_model
    from simstairs.nn.train import make_batch
    from simstairs.segmenters import SHIPPED_CHECKPOINT, get_segmenter
    from simstairs.sensor.config import sensor_preset

    ap = argparse.ArgumentParser()
    ap.add_argument("--checkpoint", default=SHIPPED_CHECKPOINT)
    ap.add_argument("--frames", type=int, default=30)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--train-steps", type=int, default=6)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cpus, "
          f"torch {torch.__version__}, {a.threads} threads")
    maker = SampleMaker(GenerateConfig(seed=999, sensor=sensor_preset("d455"), keep_depth=False))
    clouds = [maker.make(i).cloud for i in range(a.frames + 3)]
    _, mcfg, _ = load_checkpoint(a.checkpoint)
    segment = get_segmenter("pointnet2", checkpoint=a.checkpoint)
    seg, mod, tot = [], [], []
    for i, c in enumerate(clouds):
        pts = c.points.astype(np.float64)
        t0 = time.perf_counter()
        lab = segment(pts, up=c.up_cam, rng=np.random.default_rng(i))
        t1 = time.perf_counter()
        model_stairs(pts, lab, up=c.up_cam, camera_frame=True)
        t2 = time.perf_counter()
        if i >= 3:  # warm-up: numba compile, first allocations
            seg.append(t1 - t0)
            mod.append(t2 - t1)
            tot.append(t2 - t0)
    q = lambda v, p: 1000 * float(np.percentile(v, p))  # noqa: E731
    print(f"\ncheckpoint {a.checkpoint} ({mcfg.width}, {mcfg.input_points} input points, "
          f"normals {mcfg.use_normals}, order {mcfg.order}), "
          f"{len(tot)} frames of 10,000 points\n")
    print("| stage | median ms | p95 ms |\n|---|---|---|")
    for name, v in (("segmentation (pointnet2)", seg), ("modeling", mod), ("total", tot)):
        print(f"| {name} | {q(v, 50):.1f} | {q(v, 95):.1f} |")
    print("\n| segmentation stage (shipped net) | median ms |\n|---|---|")
    for name, v in _stages(clouds, a.checkpoint).items():
        print(f"| {name} | {q(v, 50):.1f} |")
    print("\n| training step, batch 8 x 4096, forward + CSCE + backward + AdamW (incl. indices) "
          "| ms / step | samples/s |\n|---|---|---|")
    rng = np.random.default_rng(0)
    for name, cfg in (("lite", PointNet2Config(width="lite")), ("tread", tread_model()),
                      ("ssg", PointNet2Config(width="ssg"))):
        net = PointNet2Seg(cfg)
        opt = torch.optim.AdamW(net.parameters(), lr=1e-3)
        times = []
        for step in range(a.train_steps + 1):
            batch = []
            for j in range(8):
                c = clouds[(8 * step + j) % len(clouds)]
                sel = rng.choice(len(c.points), cfg.input_points, replace=False)
                batch.append(PointSample(points=c.points[sel], labels=c.label[sel], cls=c.cls[sel],
                                         normals=c.normals[sel], up=c.up_cam))
            t0 = time.perf_counter()
            xyz, lab, nrm, feats, idx = make_batch(batch, cfg, torch.device("cpu"))
            loss, _ = csce_loss(net(xyz, idx, feats), lab, nrm, 10, 5)
            opt.zero_grad()
            loss.backward()
            opt.step()
            if step:
                times.append(time.perf_counter() - t0)
        ms = 1000 * float(np.median(times))
        print(f"| {name} | {ms:.0f} | {8000 / ms:.1f} |")


if __name__ == "__main__":
    main()
