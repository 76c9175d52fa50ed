"""Benchmark: labeled 10k-point clouds per second at 848x480 (run by hand, prints a table).

    python benchmarks/generate.py [--n 48]

For each backend (mujoco GL, mj_multiRay, Open3D RaycastingScene as the peer), measures the
per-stage medians in one process, interleaved on the same views: the render; noise + pick +
labels (`make_cloud`: the noise at the picked pixels only); the same keeping the whole noisy
frame (the noise on every pixel, as `keep_depth=true` does); and the end-to-end throughput of
`simstairs generate` with 1 and 2 worker processes.
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import tempfile
import time

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")

from simstairs.dataset.generate import GenerateConfig, SampleMaker, run  # noqa: E402
from simstairs.sensor.cloud import make_cloud  # noqa: E402
from simstairs.sensor.config import sensor_preset  # noqa: E402


def stage_times(backend: str, n: int, repeats: int = 3) -> dict[str, float]:
    """Per-frame medians (ms) on n generated views, each stage `repeats` times, interleaved:
    the render; noise + pick + labels (`make_cloud`, the noise evaluated at the picked pixels);
    the same with the whole noisy frame kept (`keep_depth=True`, the noise on every pixel)."""
    from simstairs.sensor.viewpoint import Viewpoint

    cfg = GenerateConfig(backend=backend, sensor=sensor_preset("d455"), keep_depth=False)
    m = SampleMaker(cfg)
    m.make(0)
    t = {"render": [], "cloud": [], "cloud_whole": []}
    for i in range(1, n + 1):
        spec, sm, truth = m._scene(i)
        s = m.make(i)
        vp = Viewpoint(s.cloud.T_world_cam, s.cloud.approach, s.cloud.stand_k, False, 0, 0, 0,
                       0, 0)
        for _ in range(repeats):
            t0 = time.perf_counter()
            out = m._renderer.render(vp.T_world_cam)
            t1 = time.perf_counter()
            make_cloud(out, sm, truth, vp, cfg.sensor.noise, 0.095, 10000,
                       np.random.default_rng(i))
            t2 = time.perf_counter()
            make_cloud(out, sm, truth, vp, cfg.sensor.noise, 0.095, 10000,
                       np.random.default_rng(i), keep_depth=True)
            t3 = time.perf_counter()
            t["render"].append(t1 - t0)
            t["cloud"].append(t2 - t1)
            t["cloud_whole"].append(t3 - t2)
    m.close()
    return {k: 1000 * float(np.median(v)) for k, v in t.items()}


def _timed_run(backend: str, workers: int, n: int) -> float:
    out = tempfile.mkdtemp(prefix="simstairs-bench-")
    try:
        cfg = GenerateConfig(n=n, out=out, workers=workers, shard_size=4, backend=backend,
                             sensor=sensor_preset("d455"), keep_depth=False, progress=False)
        t0 = time.perf_counter()
        run(cfg)
        return time.perf_counter() - t0
    finally:
        shutil.rmtree(out, ignore_errors=True)


def throughput(backend: str, workers: int, n: int) -> tuple[float, float]:
    """(clouds/s of a whole n-cloud run incl. pool start-up, steady-state clouds/s from the
    difference of an n- and an n/4-cloud run, which cancels the start-up)."""
    small = max(4 * workers, n // 4)
    t_small = _timed_run(backend, workers, small)
    t_full = _timed_run(backend, workers, n)
    return n / t_full, (n - small) / max(1e-9, t_full - t_small)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=48, help="clouds per throughput run")
    ap.add_argument("--frames", type=int, default=20, help="frames for the stage medians")
    ap.add_argument("--backends", default="mujoco,multiray,open3d")
    a = ap.parse_args()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cpus, "
          f"{platform.platform()}")
    print(f"848x480, 10,000 points a cloud, d455 noise; stage medians over {a.frames} frames, "
          f"throughput over {a.n} clouds (incl. pool start-up and view resampling)\n")
    print("| backend | render ms | noise + pick + labels ms (x render) | the same, whole noisy "
          "frame kept ms (x render) | clouds/s 1 worker (whole run / steady) | clouds/s 2 "
          "workers (whole run / steady) |")
    print("|---|---|---|---|---|---|")
    for b in a.backends.split(","):
        st = stage_times(b, a.frames)
        t1 = throughput(b, 1, a.n)
        t2 = throughput(b, 2, a.n)
        r = st["render"]
        print(f"| {b} | {r:.1f} | {st['cloud']:.1f} ({st['cloud'] / r:.2f}x) | "
              f"{st['cloud_whole']:.1f} ({st['cloud_whole'] / r:.2f}x) | "
              f"{t1[0]:.1f} / {t1[1]:.1f} | {t2[0]:.1f} / {t2[1]:.1f} |", flush=True)


if __name__ == "__main__":
    main()
