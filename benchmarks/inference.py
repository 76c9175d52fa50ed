"""Benchmark: PointNet++ segmentation + modeling per 10k-point frame, and training throughput.

    python benchmarks/inference.py [--checkpoint checkpoints/pointnet2_small.pt] [--frames 30]

Prints median / p95 ms of (a) the pointnet2 segmenter as `simstairs eval` runs it (rotation to
the IMU's up, or without one to the up estimated from the cloud: both paths, interleaved, and
their ratio -> point selection -> indices, with normals + KD-tree in a second thread ->
net (BatchNorm folded) -> argmax -> labels back to all points -> step order from heights
for `order=height` nets), (b) model_stairs on those labels, (c) both, on generated d455
frames; the segmenter's stages, and the previous path (brute-force kernels, sequential,
unfused net) on the same clouds in the same process with the ratio; plus the training
throughput (samples/s) of a few steps of the `lite`, `tread` and `ssg` nets, batch 8 x 4096.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")


def _brute_indices(xyz, cfg):
    """compute_indices with the brute-force ball-query and 3-NN kernels at every level
    (the previous path; the same result)."""
    from simstairs.nn import ops

    fps, group, iidx, iw = [], [], [], []
    level = ops._as_xyz(xyz)
    for m, r in zip(cfg.npoints, cfg.radii):
        sel = ops._fps_kernel(level, int(m), 0)
        centers = np.ascontiguousarray(level[sel])
        fps.append(sel)
        group.append(ops._ball_query_kernel(level, centers, float(r), int(cfg.nsample)))
        i, w = ops._three_nn_kernel(level, centers)
        iidx.append(i)
        iw.append(w)
        level = centers
    return ops.CloudIndices(tuple(fps), tuple(group), tuple(iidx), tuple(iw))


def _stages(clouds, checkpoint: str) -> tuple[dict[str, list[float]], list[float]]:
    """Seconds per stage of the segmenter as `predict_labels` runs it on each cloud (after
    3 warm-up clouds), and seconds per cloud of the previous path run alongside (same
    process, same clouds, interleaved): brute-force level-0 kernels, normals and indices
    one after the other, the net without BatchNorm folding, a KD-tree rebuilt to send the
    labels to all points. Both give the same labels (checked here)."""
    import torch
    from scipy.spatial import cKDTree

    from simstairs.ordering import order_by_height
    from simstairs.nn.ops import collate_indices, compute_indices, estimate_normals, \
        normals_and_tree_beside
    from simstairs.nn.pointnet2 import _input_indices, _to_all_points, fuse_for_inference, \
        load_checkpoint, up_alignment

    model, cfg, _ = load_checkpoint(checkpoint)
    model.eval()
    fused = fuse_for_inference(model)
    names = ("align + select", "indices beside normals + KD-tree (two threads)", "net (BN folded)",
             "labels to the other points", "height order")
    out: dict[str, list[float]] = {k: [] for k in names}
    prev: list[float] = []
    for i, c in enumerate(clouds):
        t = [time.perf_counter()]
        pts = (c.points.astype(np.float64) @ up_alignment(c.up_cam).T).astype(np.float32)
        sel = _input_indices(pts, cfg, np.random.default_rng(i))
        xyz = np.ascontiguousarray(pts[sel])
        t.append(time.perf_counter())
        ci, nrm, tree = normals_and_tree_beside(xyz, lambda: compute_indices(xyz, cfg),
                                                16 if cfg.use_normals else 0)
        t.append(time.perf_counter())
        feats = torch.from_numpy(nrm)[None] if cfg.use_normals else None
        with torch.inference_mode():
            lab = fused(torch.from_numpy(xyz)[None], collate_indices([ci]), feats)[0]
            lab = lab.argmax(-1).numpy()
        t.append(time.perf_counter())
        full = _to_all_points(lab, sel, tree, pts, cfg.input_points)
        t.append(time.perf_counter())
        if cfg.order == "height":
            order_by_height(pts, full > 0)
        t.append(time.perf_counter())
        # the previous path on the same cloud
        t0 = time.perf_counter()
        pts = (c.points.astype(np.float64) @ up_alignment(c.up_cam).T).astype(np.float32)
        sel = _input_indices(pts, cfg, np.random.default_rng(i))
        xyz = pts[sel]
        ci = _brute_indices(xyz, cfg)
        feats = torch.from_numpy(estimate_normals(xyz))[None] if cfg.use_normals else None
        with torch.inference_mode():
            lab2 = model(torch.from_numpy(xyz)[None], collate_indices([ci]), feats)[0]
            lab2 = lab2.argmax(-1).numpy()
        full2 = lab2[cKDTree(xyz).query(pts, k=1, workers=-1)[1]]
        if cfg.order == "height":
            order_by_height(pts, full2 > 0)
        t1 = time.perf_counter()
        if not np.array_equal(full, full2):
            print(f"note: cloud {i}: {int((full != full2).sum())} labels differ from the "
                  "previous path (float rounding of the folded net)")
        if i >= 3:
            for k, a, b in zip(names, t, t[1:]):
                out[k].append(b - a)
            prev.append(t1 - t0)
    return out, prev


def main() -> None:
    import torch

    from simstairs.nn.augment import PointSample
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
    cloud_only: dict[str, list[float]] = {"segment": [], "modeling": [], "total": []}
    for i, c in enumerate(clouds):
        pts = c.points.astype(np.float64)
        t0 = time.perf_counter()
        lab = segment(pts, up=c.up_cam, rng=np.random.default_rng(i))
        t1 = time.perf_counter()
        model_stairs(pts, lab, up=c.up_cam, camera_frame=True)
        t2 = time.perf_counter()
        # the paper's setting, interleaved: no up, so the segmenter estimates it first
        lab = segment(pts, up=None, rng=np.random.default_rng(i))
        t3 = time.perf_counter()
        model_stairs(pts, lab, up=None, camera_frame=True)
        t4 = time.perf_counter()
        if i >= 3:  # warm-up: numba compile, first allocations
            seg.append(t1 - t0)
            mod.append(t2 - t1)
            tot.append(t2 - t0)
            for k, v in (("segment", t3 - t2), ("modeling", t4 - t3), ("total", t4 - t2)):
                cloud_only[k].append(v)
    q = lambda v, p: 1000 * float(np.percentile(v, p))  # noqa: E731
    print(f"\ncheckpoint {a.checkpoint} ({mcfg.width}, {mcfg.input_points} input points, "
          f"normals {mcfg.use_normals}, order {mcfg.order}), "
          f"{len(tot)} frames of 10,000 points\n")
    print("| path | segment median ms | modeling median ms | total median ms | total p95 ms |"
          "\n|---|---|---|---|---|")
    print(f"| imu (up given) | {q(seg, 50):.1f} | {q(mod, 50):.1f} | {q(tot, 50):.1f} "
          f"| {q(tot, 95):.1f} |")
    co = cloud_only
    print(f"| cloud_only (up estimated from the cloud) | {q(co['segment'], 50):.1f} "
          f"| {q(co['modeling'], 50):.1f} | {q(co['total'], 50):.1f} | {q(co['total'], 95):.1f} |")
    print(f"| ratio cloud_only / imu (total medians) | | | "
          f"{np.median(co['total']) / np.median(tot):.2f} | |")
    print("\n| segmentation stage (shipped net) | median ms |\n|---|---|")
    stages, prev = _stages(clouds, a.checkpoint)
    for name, v in stages.items():
        print(f"| {name} | {q(v, 50):.1f} |")
    now = np.sum([v for v in stages.values()], axis=0)
    print(f"| sum of the stages | {q(now, 50):.1f} |")
    print(f"| the previous path, same clouds, interleaved | {q(prev, 50):.1f} |")
    print(f"| ratio (this / previous, medians) | {np.median(now) / np.median(prev):.2f} |")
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
