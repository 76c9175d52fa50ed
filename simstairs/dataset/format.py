"""Our shard format (read + write). PLY and the paper's TXT: `simstairs.io.ply`, `.txt`.

A shard `shard-00012.npz` is a zip of `.npy` arrays (readable with `numpy.load`) holding K
samples of equal point count N, plus `meta.npy`: one JSON string per sample (spec,
viewpoint, truth in the camera frame, visible centres, seeds). Members are written with a
fixed timestamp, so one seed gives byte-identical shards. Shards are written under a
temporary name and renamed when complete: a shard with its final name is always whole.
"""

from __future__ import annotations

import io
import json
import os
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from simstairs.procgen.truth import StairTruth
from simstairs.sensor.camera import Intrinsics
from simstairs.sensor.cloud import LabeledCloud

FORMAT_VERSION = 1
_ZIP_TIME = (1980, 1, 1, 0, 0, 0)


class ShardError(ValueError):
    """An unreadable, truncated or inconsistent shard (names the file)."""


@dataclass(frozen=True)
class Sample:
    """A cloud plus its per-sample metadata (spec, viewpoint, seeds; JSON-able dict)."""

    cloud: LabeledCloud
    meta: dict[str, Any]


def _nan_to_none(x):
    if isinstance(x, float) and x != x:
        return None
    if isinstance(x, list):
        return [_nan_to_none(v) for v in x]
    if isinstance(x, dict):
        return {k: _nan_to_none(v) for k, v in x.items()}
    return x


def _cloud_meta(c: LabeledCloud, meta: dict[str, Any]) -> str:
    d = {"meta": meta, "truth": c.truth.to_dict(), "approach": c.approach, "stand_k": c.stand_k,
         "visible_center": c.visible_center.tolist(), "visible_count": c.visible_count.tolist(),
         "intr": [c.intr.width, c.intr.height, c.intr.fx, c.intr.fy, c.intr.cx, c.intr.cy]}
    return json.dumps(_nan_to_none(d), sort_keys=True, allow_nan=False)


def write_shard(path: str | os.PathLike, samples: list[Sample]) -> Path:
    """Write samples (equal point counts) to `path` atomically (temporary name, then rename)."""
    from simstairs.io.files import atomic_write_bytes

    return atomic_write_bytes(path, shard_bytes(samples, Path(path)))


def shard_bytes(samples: list[Sample], path: str | os.PathLike = "shard") -> bytes:
    """The bytes of a shard of `samples` (what `write_shard` writes; `path` names it in errors)."""
    if not samples:
        raise ShardError(f"{path}: no samples to write")
    n = {s.cloud.num_points for s in samples}
    if len(n) != 1:
        raise ShardError(f"{path}: samples have different point counts {sorted(n)}")
    cs = [s.cloud for s in samples]
    arrays = {
        "format_version": np.array(FORMAT_VERSION),
        "points": np.stack([c.points for c in cs]), "cls": np.stack([c.cls for c in cs]),
        "step": np.stack([c.step for c in cs]), "normals": np.stack([c.normals for c in cs]),
        "pixels": np.stack([c.pixels for c in cs]), "flying": np.stack([c.flying for c in cs]),
        "T_world_cam": np.stack([c.T_world_cam for c in cs]),
        "up_cam": np.stack([c.up_cam for c in cs]),
        "meta": np.array([_cloud_meta(c, s.meta) for c, s in zip(cs, samples)]),
    }
    if all(c.depth_mm is not None for c in cs):
        if len({c.depth_mm.shape for c in cs}) == 1:
            arrays["depth_mm"] = np.stack([c.depth_mm for c in cs])
        else:  # cameras of several image sizes (sensor=mixed): one member per sample
            arrays.update({f"depth_mm.{i}": c.depth_mm for i, c in enumerate(cs)})
    return _zip_arrays(arrays)


def _zip_arrays(arrays: dict[str, np.ndarray]) -> bytes:
    """A .npz (zip of .npy) with fixed member timestamps, so equal arrays give equal bytes."""
    buf_zip = io.BytesIO()
    with zipfile.ZipFile(buf_zip, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=1) as zf:
        for name, arr in arrays.items():
            info = zipfile.ZipInfo(name + ".npy", date_time=_ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.ascontiguousarray(arr) if arr.ndim else arr,
                                      allow_pickle=False)
            zf.writestr(info, buf.getvalue(), compresslevel=1)
    return buf_zip.getvalue()


def read_shard(path: str | os.PathLike) -> list[Sample]:
    """All samples of a shard; a clear `ShardError` for a missing, truncated or corrupt file."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            a = {k: z[k] for k in z.files}
    except FileNotFoundError:
        raise ShardError(f"{path}: no such shard") from None
    except Exception as e:  # zipfile.BadZipFile, ValueError, EOFError, zlib.error ...
        raise ShardError(f"{path}: unreadable or truncated shard ({type(e).__name__}: {e})") from e
    need = ("format_version", "points", "cls", "step", "normals", "pixels", "flying",
            "T_world_cam", "up_cam", "meta")
    missing = [k for k in need if k not in a]
    if missing:
        raise ShardError(f"{path}: missing arrays {missing}")
    if int(a["format_version"]) != FORMAT_VERSION:
        raise ShardError(f"{path}: format_version {int(a['format_version'])}, expected {FORMAT_VERSION}")
    K = len(a["meta"])
    for k in need[1:]:
        if len(a[k]) != K:
            raise ShardError(f"{path}: array {k!r} has {len(a[k])} samples, meta has {K}")
    out = []
    for i in range(K):
        d = json.loads(str(a["meta"][i]))
        w, h, fx, fy, cx, cy = d["intr"]
        vc = np.array([[np.nan if x is None else x for x in row] for row in d["visible_center"]],
                      float).reshape(-1, 3)
        cloud = LabeledCloud(
            points=a["points"][i], cls=a["cls"][i], step=a["step"][i], normals=a["normals"][i],
            pixels=a["pixels"][i], flying=a["flying"][i], T_world_cam=a["T_world_cam"][i],
            up_cam=a["up_cam"][i], intr=Intrinsics(int(w), int(h), fx, fy, cx, cy),
            truth=StairTruth.from_dict(d["truth"]), visible_center=vc,
            visible_count=np.asarray(d["visible_count"], np.int64), approach=d["approach"],
            stand_k=int(d["stand_k"]),
            depth_mm=a["depth_mm"][i] if "depth_mm" in a else a.get(f"depth_mm.{i}"))
        out.append(Sample(cloud, d["meta"]))
    return out
