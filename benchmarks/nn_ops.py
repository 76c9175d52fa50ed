"""Benchmark of the learning core on CPU (or CUDA with --device cuda), run by hand:

    python3 benchmarks/nn_ops.py [--threads 2] [--repeats 15] [--device cpu]

1. PointNet++ indices (numba FPS + ball query + 3-NN, all levels) for one cloud, N = 4096 / 10k.
2. Forward pass, batch 1, indices precomputed, lite / ssg, N = 4096 / 10k.
3. predict_labels on a raw 10k-point frame (voxel select -> indices -> net -> argmax ->
   nearest-point propagation), lite / ssg.
4. One training step, batch 8 x 4096, forward + CSCE loss + backward + Adam, lite / ssg.
Clouds: ~10k-point analytic camera-frame staircases (simstairs.testing.synthetic) with 3 mm
noise. Medians after warm-up; prints a markdown table naming the machine.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # also runs from a bare checkout
import torch  # noqa: E402

from simstairs.nn.loss import csce_loss  # noqa: E402
from simstairs.nn.ops import collate_indices, compute_indices, estimate_normals  # noqa: E402
from simstairs.nn.pointnet2 import PointNet2Config, PointNet2Seg, predict_labels, resolve_device  # noqa: E402
from simstairs.testing.synthetic import analytic_stair_cloud  # noqa: E402


def _machine() -> str:
    model = ""
    try:
        with open("/proc/cpuinfo") as fh:
            model = next((ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name")), "")
    except OSError:
        pass
    return (f"{model or platform.machine()}, {os.cpu_count()} logical CPUs, torch "
            f"{torch.__version__} ({torch.get_num_threads()} threads)")


def _median_ms(fn, repeats: int, warmup: int = 2, sync=lambda: None) -> float:
    for _ in range(warmup):
        fn()
    sync()
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        sync()
        ts.append(time.perf_counter() - t)
    return float(np.median(ts) * 1e3)


def _frame(seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    c = analytic_stair_cloud(num_steps=5, noise_m=0.003, grid=False, yaw_deg=rng.uniform(-20, 20),
                             pitch_deg=rng.uniform(20, 45), rng=rng)
    return c.points.astype(np.float32), c.labels.astype(np.int64)


def _subset(points: np.ndarray, labels: np.ndarray, n: int, rng) -> tuple[np.ndarray, np.ndarray]:
    idx = rng.choice(len(points), n, replace=len(points) < n)
    return points[idx], labels[idx]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--skip-train", action="store_true")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    dev = resolve_device(args.device)
    sync = (lambda: torch.cuda.synchronize()) if dev.type == "cuda" else (lambda: None)
    rng = np.random.default_rng(0)
    pts, lab = _frame(0)
    print(f"machine: {_machine()}, device {dev}; frame {len(pts)} points")
    rows = ["| what | ms |", "|---|---:|"]
    cfg = PointNet2Config()
    clouds = {n: _subset(pts, lab, n, rng)[0] for n in (4096, 10000)}
    for n, x in clouds.items():
        rows.append(f"| indices, all levels, N={n} | {_median_ms(lambda: compute_indices(x, cfg), args.repeats):.1f} |")
    for width in ("lite", "ssg"):
        wcfg = PointNet2Config(width=width)
        model = PointNet2Seg(wcfg).to(dev).eval()
        for n, x in clouds.items():
            bi = collate_indices([compute_indices(x, wcfg)]).to(dev)
            xt = torch.from_numpy(x)[None].to(dev)
            with torch.inference_mode():
                ms = _median_ms(lambda: model(xt, bi), args.repeats, sync=sync)
            rows.append(f"| forward {width}, batch 1, N={n} | {ms:.1f} |")
        frame_rng = np.random.default_rng(1)
        ms = _median_ms(lambda: predict_labels(model, pts, wcfg, dev, frame_rng), args.repeats)
        rows.append(f"| predict_labels {width}, {len(pts)}-point frame | {ms:.1f} |")
    if not args.skip_train:
        batch = [_subset(*_frame(s), 4096, rng) for s in range(8)]
        xb = torch.from_numpy(np.stack([b[0] for b in batch])).to(dev)
        yb = torch.from_numpy(np.stack([b[1] for b in batch])).clamp_max(16).to(dev)
        nb = torch.from_numpy(np.stack([estimate_normals(b[0]) for b in batch])).to(dev)
        for width in ("lite", "ssg"):
            wcfg = PointNet2Config(width=width)
            bi = collate_indices([compute_indices(b[0], wcfg) for b in batch]).to(dev)
            model = PointNet2Seg(wcfg).to(dev).train()
            opt = torch.optim.Adam(model.parameters(), 1e-3)

            def step():
                loss, _ = csce_loss(model(xb, bi), yb, nb, epoch=1, switch_epoch=0)
                opt.zero_grad(set_to_none=True)
                loss.backward()
                opt.step()

            ms = _median_ms(step, max(3, args.repeats // 3), sync=sync)
            rows.append(f"| train step {width}, batch 8 x 4096 (fwd + CSCE + bwd + Adam) | {ms:.0f} |")
    print("\n".join(rows))


if __name__ == "__main__":
    main()
