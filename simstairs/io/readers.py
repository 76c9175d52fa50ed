"""Readers for the point clouds users really have: one front door, `read_cloud`.

    read_cloud(path, *, up=None, index=0, intr=None, ...) -> InputCloud

dispatches on the path:

- `.pcd` — PCD v0.7, DATA ascii / binary / binary_compressed (`pcd.py`: our header checks,
  pypcd4 decodes the binary bodies);
- `.ply` — ascii / binary_little_endian / binary_big_endian, the `vertex` element (`ply.py`:
  our header checks, plyfile decodes the vertices);
- `.txt` — the paper's `X Y Z R G B Label Nx Ny Nz`, or `X Y Z`, or `X Y Z R G B` (`txt.py`);
- `.npz` — one of our dataset shards (`index` picks the sample);
- a folder — one of our dataset folders (`SimDataset(path)[index]`);
- `.png` (16-bit, millimetres) / `.npy` (float metres or integer millimetres) depth images,
  which need `intr=` (`depth.py`, `read_depth_image`).

Every reader returns an `InputCloud` with invalid points (all-zero xyz, NaN or inf) dropped
and counted, and raises `ReadError` (a ValueError naming the file and what is wrong) for a
missing, unreadable, truncated or corrupt file, or one whose values cannot be a cloud
(`check_plausible`): never silently wrong data.

The cloud type, the error and the shared checks are in `simstairs.io.cloud`; the format
modules import them from there, and this module imports the format modules.
Our own shards and dataset folders are read through `simstairs.dataset` (imported when such
a path is read: `simstairs.dataset` writes its files with `simstairs.io.files`).
"""

from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

from simstairs.io.cloud import InputCloud, ReadError, finish
from simstairs.io.depth import attitude_to_up, read_depth_image
from simstairs.io.pcd import read_pcd
from simstairs.io.ply import read_ply
from simstairs.io.txt import read_txt

if TYPE_CHECKING:  # pragma: no cover
    from simstairs.dataset.format import Sample
    from simstairs.sensor.camera import Intrinsics

__all__ = ["DEPTH_SUFFIXES", "SUFFIXES", "attitude_to_up", "from_sample", "read_cloud",
           "read_depth_image"]

# ---------------------------------------------------------------------------------------------
# Our own data


def from_sample(path, s: "Sample", *, up=None) -> InputCloud:
    """An InputCloud of one of our samples (camera frame, paper labels, up from `up_cam`)."""
    c = s.cloud
    return finish(path, c.points, labels=c.label, normals=c.normals,
                  fields={"cls": c.cls, "step": c.step, "flying": c.flying, "pixels": c.pixels},
                  up=c.up_cam if up is None else up, frame="camera", sample=s)


def _read_ours(path: Path, index: int, up) -> InputCloud:
    from simstairs.dataset.format import ShardError, read_shard
    from simstairs.dataset.store import SimDataset

    try:
        notes: tuple[str, ...] = ()
        if path.is_dir():
            # one sample, addressed by its manifest index: it is read when its shard is
            # there, whatever else is missing (said in the notes)
            ds = SimDataset(path, allow_partial=True)
            total = ds.check.n if ds.check.n is not None else len(ds)
            if not -total <= index < total:
                raise IndexError(f"{path}: index={index} out of range for a dataset of "
                                 f"{total} samples")
            s = ds.by_index(index % total)
            notes = ds.notes
        else:
            samples = read_shard(path)
            if not -len(samples) <= index < len(samples):
                raise IndexError(f"{path}: index={index} out of range for a shard of "
                                 f"{len(samples)} samples")
            s = samples[index]
    except ShardError as e:
        raise ReadError(str(e)) from e
    return replace(from_sample(path, s, up=up), notes=notes)


# ---------------------------------------------------------------------------------------------
# Front door

DEPTH_SUFFIXES = (".png", ".npy")
SUFFIXES = (".pcd", ".ply", ".txt", ".npz") + DEPTH_SUFFIXES


def read_cloud(path: str | os.PathLike, *, up=None, index: int = 0, intr: "Intrinsics | None" = None,
               depth_scale_m: float = 0.001, attitude=None, frame: str | None = None) -> InputCloud:
    """Read a point cloud file, one of our shards / dataset folders, or a depth image.

    up: optional (3,) gravity-up in the cloud's frame (overrides a sample's `up_cam`).
    index: which sample of a `.npz` shard or a dataset folder.
    intr, depth_scale_m, attitude: for `.png` / `.npy` depth images (see `read_depth_image`).
    frame: optional override of InputCloud.frame for files in a frame the caller knows.
    Raises ReadError naming the file for anything unreadable, ValueError for bad arguments.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if p.is_dir():
        return _read_ours(p, index, up)
    if not p.exists():
        raise ReadError(f"{p}: no such file or dataset folder")
    if suffix == ".npz":
        return _read_ours(p, index, up)
    if suffix in DEPTH_SUFFIXES:
        if intr is None:
            raise ValueError(f"{p}: a depth image needs intr= (simstairs.sensor.camera.Intrinsics)")
        return read_depth_image(p, intr, depth_scale_m=depth_scale_m, up=up, attitude=attitude)
    reader = {".pcd": read_pcd, ".ply": read_ply, ".txt": read_txt}.get(suffix)
    if reader is None:
        raise ReadError(f"{p}: unknown suffix {p.suffix!r}; readable: {', '.join(SUFFIXES)} "
                        f"or a dataset folder")
    return reader(p, up=up, frame=frame)
