"""Benchmark of stair modeling alone (no segmentation), run by hand:

    python3 benchmarks/modeling.py [--repeats 200] [--trials 100] [--rev GIT_REV]

1. Plane fit back ends (numpy RANSAC vs Open3D segment_plane) on 500-3000 point treads
   with 20 % uniform outliers and 3 mm noise: median time, normal error, failures.
2. `model_stairs` on a ~10k-point analytic frame (5 steps, risers, floor, 3 mm noise,
   camera 1.2 m high, 35 deg down, 20 deg yaw) for each plane method, and the core alone
   (the paper's estimator, no refinements): median / p95 time and the ratio to the first
   row. `--rev` also times the `model_stairs` of an older revision of this repository on
   the same frame, in a subprocess on a temporary git worktree.
Prints markdown tables naming the machine. Target: <= 10 ms median per frame.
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
from simstairs.modeling import ModelingConfig, model_stairs  # noqa: E402
from simstairs.modeling.planes import fit_plane  # noqa: E402
from simstairs.testing.synthetic import analytic_stair_cloud  # noqa: E402


def _methods() -> list[str]:
    try:
        import open3d  # noqa: F401
    except (ImportError, OSError):  # absent, or a broken install (its system library missing)
        return ["numpy"]
    return ["numpy", "open3d"]


def _machine() -> str:
    proc = platform.processor() or platform.machine()
    model = ""
    try:
        with open("/proc/cpuinfo") as fh:
            model = next((ln.split(":", 1)[1].strip() for ln in fh
                          if ln.startswith("model name")), "")
    except OSError:
        pass
    return (f"{model or proc} ({platform.machine()}), {os.cpu_count()} logical CPUs, "
            f"{platform.system()} {platform.release()}, Python {platform.python_version()}, "
            f"numpy {np.__version__}")


def _rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def bench_plane_fit(trials: int) -> list[str]:
    rows = ["| points | method | median ms | median err deg | max err deg | failures (> 2 deg) |",
            "|---:|---|---:|---:|---:|---:|"]
    for n in (500, 1000, 3000):
        for method in _methods():
            rng = np.random.default_rng(n)
            fit_plane(rng.normal(size=(n, 3)), dist_m=0.01, iters=100, rng=rng, method=method)
            times, errs = [], []
            for _ in range(trials):
                q = _rotation(rng)
                pts = np.c_[rng.uniform(-0.5, 0.5, n), rng.uniform(-0.15, 0.15, n),
                            rng.normal(0.0, 0.003, n)]
                k = n // 5
                pts[:k] = rng.uniform(-0.5, 0.5, (k, 3))
                pts = pts @ q.T + [0.2, 0.4, 2.0]
                t = time.perf_counter()
                fit = fit_plane(pts, dist_m=0.01, iters=100, rng=rng, method=method)
                times.append(time.perf_counter() - t)
                errs.append(np.degrees(np.arccos(min(1.0, abs(float(fit.normal @ q[:, 2]))))))
            errs = np.asarray(errs)
            rows.append(f"| {n} | {method} | {np.median(times) * 1e3:.3f} | {np.median(errs):.3f} "
                        f"| {errs.max():.3f} | {int((errs > 2).sum())}/{trials} |")
    return rows


def bench_frame(repeats: int) -> list[str]:
    cloud = analytic_stair_cloud(noise_m=0.003, yaw_deg=20, pitch_deg=35,
                                 rng=np.random.default_rng(0))
    rows = ["| plane_method | points | median ms | p95 ms | plane_fit ms | correction "
            "| h err mm | d err mm |",
            "|---|---:|---:|---:|---:|---|---:|---:|"]
    variants = [(m, ModelingConfig(plane_method=m)) for m in _methods()]
    variants.append(("numpy, core only (estimator=paper, refine=[])",
                     ModelingConfig(estimator="paper", refine=[])))
    first = None
    for method, cfg in variants:
        for i in range(5):  # warm-up (imports, caches)
            model_stairs(cloud.points, cloud.labels, cfg=cfg, rng=np.random.default_rng(i))
        totals, fits = [], []
        for i in range(repeats):
            t = time.perf_counter()
            m = model_stairs(cloud.points, cloud.labels, cfg=cfg, rng=np.random.default_rng(i))
            totals.append(time.perf_counter() - t)
            fits.append(m.timing_s["plane_fit"])
        first = first or float(np.median(totals))
        rows.append(f"| {method} | {len(cloud.points)} | {np.median(totals) * 1e3:.2f} "
                    f"({np.median(totals) / first:.2f}x) "
                    f"| {np.percentile(totals, 95) * 1e3:.2f} | {np.median(fits) * 1e3:.2f} "
                    f"| {m.correction_method} | {abs(m.step_height_m - cloud.rise_m) * 1e3:.2f} "
                    f"| {abs(m.step_depth_m - cloud.going_m) * 1e3:.2f} |")
    return rows


_OLD = """
import sys, time, numpy as np
sys.path.insert(0, sys.argv[1])
from simstairs.modeling import model_stairs
try:
    from simstairs.testing.synthetic import analytic_stair_cloud
except ImportError:  # a revision from before simstairs.testing
    from simstairs.modeling.synthetic import analytic_stair_cloud
c = analytic_stair_cloud(noise_m=0.003, yaw_deg=20, pitch_deg=35, rng=np.random.default_rng(0))
for i in range(5):
    model_stairs(c.points, c.labels, rng=np.random.default_rng(i))
t = []
for i in range(int(sys.argv[2])):
    t0 = time.perf_counter()
    model_stairs(c.points, c.labels, rng=np.random.default_rng(i))
    t.append(time.perf_counter() - t0)
print(np.median(t), np.percentile(t, 95))
"""


def bench_rev(rev: str, repeats: int, reference_s: float) -> str:
    """One table row: the default `model_stairs` of revision `rev` on the analytic frame."""
    import subprocess
    import tempfile

    root = Path(__file__).resolve().parents[1]
    with tempfile.TemporaryDirectory() as tmp:
        tree = Path(tmp) / "tree"
        subprocess.run(["git", "-C", str(root), "worktree", "add", "--detach", str(tree), rev],
                       check=True, capture_output=True)
        try:
            out = subprocess.run([sys.executable, "-c", _OLD, str(tree), str(repeats)],
                                 check=True, capture_output=True, text=True).stdout.split()
        finally:
            subprocess.run(["git", "-C", str(root), "worktree", "remove", "--force", str(tree)],
                           capture_output=True)
    med, p95 = float(out[0]), float(out[1])
    return (f"| numpy, revision {rev} | - | {med * 1e3:.2f} ({med / reference_s:.2f}x) | "
            f"{p95 * 1e3:.2f} | - | - | - | - |")


def bench_pipeline(frames: int) -> list[str]:
    """Baseline segmentation + modeling on generated d455 frames (10k points), with the
    sample's gravity-up (IMU) and with up estimated from the cloud."""
    import os

    os.environ.setdefault("MUJOCO_GL", "egl")
    from simstairs.baselines import segment_baseline
    from simstairs.dataset.generate import GenerateConfig, SampleMaker
    from simstairs.sensor.config import sensor_preset

    maker = SampleMaker(GenerateConfig(seed=4242, sensor=sensor_preset("d455"), keep_depth=False))
    clouds = [maker.make(i).cloud for i in range(frames + 3)]
    rows = ["| variant | frames | segment median ms | modeling median ms | total median ms "
            "| total p95 ms |", "|---|---:|---:|---:|---:|---:|"]
    for name, use_up in (("baseline, IMU up", True), ("baseline, up estimated", False)):
        seg, mod, tot = [], [], []
        for i, c in enumerate(clouds):
            pts = c.points.astype(np.float64)
            up = c.up_cam if use_up else None
            t0 = time.perf_counter()
            lab = segment_baseline(pts, up=up, rng=np.random.default_rng(i))
            t1 = time.perf_counter()
            model_stairs(pts, lab, up=up, camera_frame=True)
            t2 = time.perf_counter()
            if i >= 3:
                seg.append(t1 - t0)
                mod.append(t2 - t1)
                tot.append(t2 - t0)
        rows.append(f"| {name} | {len(tot)} | {np.median(seg) * 1e3:.1f} | "
                    f"{np.median(mod) * 1e3:.1f} | {np.median(tot) * 1e3:.1f} | "
                    f"{np.percentile(tot, 95) * 1e3:.1f} |")
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=200, help="model_stairs runs per method")
    ap.add_argument("--trials", type=int, default=100, help="plane fits per size and method")
    ap.add_argument("--frames", type=int, default=30, help="generated frames for the pipeline")
    ap.add_argument("--rev", default="", help="also time this git revision's model_stairs")
    args = ap.parse_args()
    print(f"Machine: {_machine()}\n")
    print("Plane fit, 20 % outliers, 3 mm noise, dist 0.01 m, <= 100 hypotheses:\n")
    print("\n".join(bench_plane_fit(args.trials)))
    print("\nmodel_stairs on one analytic frame (defaults otherwise):\n")
    rows = bench_frame(args.repeats)
    if args.rev:
        ref = float(rows[2].split("|")[3].split()[0]) / 1e3
        rows.append(bench_rev(args.rev, args.repeats, ref))
    print("\n".join(rows))
    print("\nBaseline segmentation + modeling, generated d455 frames of 10k points:\n")
    print("\n".join(bench_pipeline(args.frames)))


if __name__ == "__main__":
    main()
