"""Benchmark of the cloud-only gravity-up estimate (`simstairs.baselines.up`), run by hand:

    python benchmarks/up_estimate.py DATASET [DATASET ...] [--max-samples 100]

Per dataset (our generated samples, which store the exact up in the camera frame): the
estimate's angular error against that up (median, p95, max, share over 5 deg), the share
that fell back to the camera's -y, and the median time per frame, beside the time of the
camera-frame normals alone (the largest part) as the peer. Prints a markdown table naming
the machine.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # also runs from a bare checkout
from benchmarks.readers import cpu_name  # noqa: E402
from simstairs.baselines.config import BaselineConfig  # noqa: E402
from simstairs.baselines.planes import estimate_normals, voxel_downsample  # noqa: E402
from simstairs.baselines.up import UP_VOXEL_M, estimate_cloud_up  # noqa: E402
from simstairs.dataset.store import SimDataset  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("datasets", nargs="+")
    ap.add_argument("--max-samples", type=int, default=100)
    args = ap.parse_args()
    print(f"machine: {cpu_name()}, {__import__('os').cpu_count()} logical CPUs\n")
    print("| dataset | frames | median err deg | p95 err deg | max err deg | > 5 deg % "
          "| camera fallback % | median ms | normals ms (peer) |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    cfg = BaselineConfig()
    for path in args.datasets:
        ds = SimDataset(path)
        n = min(len(ds), args.max_samples)
        errs, times, peer, fallback = [], [], [], 0
        for i in range(n):
            c = ds[i].cloud
            pts = c.points.astype(np.float64)
            t = time.perf_counter()
            est = estimate_cloud_up(pts, rng=np.random.default_rng(i))
            times.append(time.perf_counter() - t)
            t = time.perf_counter()
            estimate_normals(voxel_downsample(pts, UP_VOXEL_M)[0], cfg)
            peer.append(time.perf_counter() - t)
            truth = np.asarray(c.up_cam, dtype=np.float64)
            cos = float(est.up @ truth / np.linalg.norm(truth))
            errs.append(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))
            fallback += est.source != "estimated"
        e = np.asarray(errs)
        print(f"| {Path(path).name} | {n} | {np.median(e):.2f} | {np.percentile(e, 95):.2f} "
              f"| {e.max():.2f} | {100 * np.mean(e > 5):.1f} | {100 * fallback / n:.1f} "
              f"| {1e3 * np.median(times):.1f} | {1e3 * np.median(peer):.1f} |")


if __name__ == "__main__":
    main()
