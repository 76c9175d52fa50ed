"""Benchmark: reading real PCD frames, ours (`simstairs.io.read_cloud`) vs Open3D
(run by hand, prints a table).

    python benchmarks/readers.py [--repeats 7] [--rev GIT_REV]

Files: the real Kinect v2 frame of shared/realdata (512x424 organized, DATA binary), the same
frame rewritten as DATA binary_compressed (by pypcd4, in a temporary folder), and the ANYmal
elevation-map cloud (DATA binary_compressed, as published). For each reader: the first call
in this process (imports and any one-off start included) and the median of `--repeats` warm
calls. `--rev` also times the PCD reader of an older revision of this repository (its
`simstairs/io/pcd.py`, or `simstairs/dataset/pcd.py` before the move, loaded from git), e.g.
the hand-written LZF one.
"""

from __future__ import annotations

import argparse
import importlib.util
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
REAL = ROOT.parent / "shared" / "realdata"
FILES = {"kinect_v2 binary": REAL / "shiaoming-stair-perception" / "0001_cloud.pcd",
         "anymal binary_compressed": REAL / "ori-drs-plane_seg" / "06.pcd"}


def cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def timed(fn, path: Path, repeats: int) -> tuple[float, float, int]:
    t0 = time.perf_counter()
    n = fn(path)
    first = time.perf_counter() - t0
    warm = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn(path)
        warm.append(time.perf_counter() - t0)
    return first, float(np.median(warm)), n


def old_reader(rev: str):
    for path in ("simstairs/io/pcd.py", "simstairs/dataset/pcd.py"):  # before and after the move
        got = subprocess.run(["git", "-C", str(ROOT), "show", f"{rev}:{path}"],
                             capture_output=True, text=True)
        if got.returncode == 0:
            break
    else:
        raise SystemExit(f"--rev {rev}: no PCD reader found ({got.stderr.strip()})")
    # the old module's imports, at today's paths (the helpers it uses kept their names)
    src = (got.stdout.replace("simstairs.dataset.readers", "simstairs.io.cloud")
           .replace("simstairs.io_utils", "simstairs.io.files"))
    tmp = Path(tempfile.mkdtemp()) / "pcd_old.py"
    tmp.write_text(src)
    spec = importlib.util.spec_from_file_location("pcd_old", tmp)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)  # type: ignore[union-attr]
    return lambda p: mod.read_pcd(p).num_points


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--rev", default="", help="also time this git revision's PCD reader")
    a = ap.parse_args()
    missing = [str(p) for p in FILES.values() if not p.exists()]
    if missing:
        print(f"real data absent: {missing}", file=sys.stderr)
        return 1
    tmp = Path(tempfile.mkdtemp())
    from pypcd4 import Encoding, PointCloud

    comp = tmp / "kinect_v2_binary_compressed.pcd"
    PointCloud.from_path(FILES["kinect_v2 binary"]).save(comp, encoding=Encoding.BINARY_COMPRESSED)
    files = {"kinect_v2 binary": FILES["kinect_v2 binary"],
             "kinect_v2 binary_compressed (rewritten)": comp,
             "anymal binary_compressed": FILES["anymal binary_compressed"]}

    def ours(p):
        from simstairs.io import read_cloud

        return read_cloud(p).num_points

    def open3d(p):
        import open3d as o3d

        pts = np.asarray(o3d.io.read_point_cloud(str(p)).points)
        return int((np.isfinite(pts).all(1) & (pts != 0).any(1)).sum())

    readers = {"simstairs read_cloud": ours, "Open3D read_point_cloud": open3d}
    if a.rev:
        readers[f"simstairs at {a.rev}"] = old_reader(a.rev)
    print(f"machine: {cpu_name()}, {platform.system()} {platform.machine()}, "
          f"python {platform.python_version()}; median of {a.repeats} warm calls")
    print()
    print("| file | MB | points (valid) | reader | first call s | warm s |")
    print("|---|---|---|---|---|---|")
    for name, p in files.items():
        mb = p.stat().st_size / 1e6
        for rname, fn in readers.items():
            first, warm, n = timed(fn, p, a.repeats)
            print(f"| {name} | {mb:.2f} | {n} | {rname} | {first:.3f} | {warm:.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
