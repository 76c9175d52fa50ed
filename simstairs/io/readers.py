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

The format modules import `ReadError` / `InputCloud` from here, so this module imports them
lazily (inside functions; `write_pcd` etc. are re-exported through a module `__getattr__`).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from simstairs.dataset.format import Sample
    from simstairs.sensor.camera import Intrinsics

__all__ = [
    "InputCloud",
    "ReadError",
    "attitude_to_up",
    "read_cloud",
    "read_depth_image",
    "read_pcd",
    "read_ply",
    "read_txt",
    "write_pcd",
    "lzf_compress",
    "lzf_decompress",
]

# Frames an InputCloud can be in (see InputCloud.frame).
FRAMES = ("camera", "file", "unknown")


class ReadError(ValueError):
    """A file that cannot be read as a point cloud; the message names the file and the problem."""


@dataclass(frozen=True)
class InputCloud:
    """A point cloud read from a file, with invalid points removed.

    points: (N, 3) float64, metres, in the frame named by `frame`.
    labels: (N,) int16 paper label (step index on treads, else 0), or None when the file has
        none (our samples, the TXT Label column, a PLY/PCD integer `label` field).
    normals: (N, 3) float64 or None.  colors: (N, 3) uint8 RGB or None.
    fields: every other per-point field, name -> (N,) or (N, k) array in the file's dtype
        (e.g. PCD `intensity`, PLY `cls`/`step`, `alpha`; our samples: `cls`, `step`,
        `flying`, `pixels`).
    up: (3,) float64 unit gravity-up vector in the cloud's frame, or None (given by the
        caller, from a sample's `up_cam`, or from an IMU attitude for depth images).
    frame: "camera" — the camera optical frame (x right, y down, z forward): our samples and
        depth images; "file" — the file's own frame, with `up` given by the caller;
        "unknown" — the file's own frame, nothing known about it.
    source: the path read.
    num_invalid_dropped: points removed because their xyz was all zero, NaN or inf.
    notes: what the reader noticed and let pass (e.g. padding after a PCD body).
    organized_shape: (height, width) of an organized cloud (PCD HEIGHT > 1, depth images),
        numpy order; the kept points' positions in it are `file_index` (row = i // width).
    file_index: (N,) int64 index of each kept point among the file's points (its row-major
        pixel index for organized clouds).
    sample: for our shards/datasets, the `format.Sample` (its `.cloud` is the LabeledCloud
        with `.truth`; its arrays are NOT filtered).
    """

    points: np.ndarray
    labels: np.ndarray | None = None
    normals: np.ndarray | None = None
    colors: np.ndarray | None = None
    fields: dict[str, np.ndarray] = field(default_factory=dict)
    up: np.ndarray | None = None
    frame: str = "unknown"
    source: str = ""
    num_invalid_dropped: int = 0
    organized_shape: tuple[int, int] | None = None
    file_index: np.ndarray | None = None
    sample: "Sample | None" = None
    #: what the reader noticed and let pass (e.g. zero padding after a PCD body)
    notes: tuple[str, ...] = ()

    @property
    def num_points(self) -> int:
        return len(self.points)

    @property
    def truth(self):
        """The sample's StairTruth (camera frame) for our data, else None."""
        return None if self.sample is None else self.sample.cloud.truth


# ---------------------------------------------------------------------------------------------
# Shared helpers used by the format modules


def check_up(up, name: str = "up") -> np.ndarray | None:
    """Validate and normalise an up vector: (3,) finite, non-zero -> unit float64 copy."""
    if up is None:
        return None
    u = np.array(up, dtype=np.float64).reshape(-1)
    n = float(np.linalg.norm(u)) if u.shape == (3,) and np.isfinite(u).all() else 0.0
    if n < 1e-9:
        raise ValueError(f"{name} must be a finite non-zero 3-vector, got {up!r}")
    return u / n


def as_label(values: np.ndarray) -> np.ndarray | None:
    """`values` as int16 paper labels if they are integers that fit int16, else None."""
    v = np.asarray(values)
    if v.ndim != 1:
        return None
    if np.issubdtype(v.dtype, np.floating):
        if not np.isfinite(v).all() or not np.array_equal(v, np.round(v)):
            return None
    elif not np.issubdtype(v.dtype, np.integer):
        return None
    if len(v) and (v.min() < np.iinfo(np.int16).min or v.max() > np.iinfo(np.int16).max):
        return None
    return v.astype(np.int16)


def as_colors(path, name: str, values: np.ndarray) -> np.ndarray:
    """(N, 3) colour channels -> uint8. Integers must be 0-255; floats 0-1 are scaled by 255
    (some tools write them that way); anything else is refused rather than guessed."""
    v = np.asarray(values)
    if np.issubdtype(v.dtype, np.integer):
        if len(v) and (v.min() < 0 or v.max() > 255):
            raise ReadError(f"{path}: colour {name} has values outside 0-255 "
                            f"(min {v.min()}, max {v.max()})")
        return v.astype(np.uint8)
    v = v.astype(np.float64)
    fin = v[np.isfinite(v).all(axis=1)] if v.ndim == 2 else v
    if len(fin) == 0:
        return np.zeros(v.shape, np.uint8)
    if fin.min() >= 0 and fin.max() <= 1 and not np.array_equal(fin, np.round(fin)):
        return np.round(np.nan_to_num(v) * 255).astype(np.uint8)
    if fin.min() >= 0 and fin.max() <= 255 and np.array_equal(fin, np.round(fin)):
        return np.nan_to_num(v).astype(np.uint8)
    raise ReadError(f"{path}: colour {name} is neither integers 0-255 nor fractions 0-1 "
                    f"(min {fin.min():g}, max {fin.max():g})")


#: coordinates beyond this (m) are not a local capture in metres: a misread file
MAX_ABS_COORD_M = 1e5
#: a cloud whose every coordinate is below this is a misread file (denormal floats)
MIN_MAX_COORD_M = 1e-20


def check_plausible(path, pts: np.ndarray) -> None:
    """ReadError naming the file when its valid points (N, 3) cannot be a real cloud: a value
    beyond 1e5 (100 km), or every value below 1e-20 in magnitude. Such numbers come from
    bytes read as the wrong type (a wrong DATA / format line, byte order or field TYPE)."""
    if not len(pts):
        return
    a = np.abs(pts)
    amax = float(a.max())
    if amax > MAX_ABS_COORD_M:
        i = int(np.argmax(a.max(axis=1)))
        raise ReadError(f"{path}: implausible coordinates: |value| up to {amax:.3g} "
                        f"(point {i} of the valid ones), beyond {MAX_ABS_COORD_M:g} m: a misread "
                        f"file (wrong DATA or format line, byte order or field type?) or not a "
                        f"local cloud (georeferenced: shift it to a local origin first)")
    if amax < MIN_MAX_COORD_M:
        raise ReadError(f"{path}: implausible coordinates: every |value| of the {len(pts)} "
                        f"points is below {MIN_MAX_COORD_M:g} (largest {amax:.3g}): a misread "
                        f"file (wrong DATA or format line, byte order or field type?)")


def finish(path, points, *, labels=None, normals=None, colors=None, fields=None, up=None,
           frame: str | None = None, organized_shape=None, sample=None, notes=()) -> InputCloud:
    """Drop invalid points (xyz all zero, NaN or inf), keeping every per-point array aligned,
    check the rest are plausible (`check_plausible`) and build the InputCloud. `frame` None
    means "file" when `up` is given, else "unknown"."""
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ReadError(f"{path}: points have shape {pts.shape}, expected (N, 3)")
    n = len(pts)
    fields = dict(fields or {})
    arrays = {"labels": labels, "normals": normals, "colors": colors}
    for k, a in list(arrays.items()) + list(fields.items()):
        if a is not None and len(a) != n:
            raise ReadError(f"{path}: {k} has {len(a)} entries for {n} points")
    # An all-zero xyz is how PCL / Kinect / RealSense drivers mark "no return" pixels.
    valid = np.isfinite(pts).all(axis=1) & (pts != 0).any(axis=1)
    keep = None if valid.all() else np.flatnonzero(valid)
    sel = (lambda a: a) if keep is None else (lambda a: a[keep])
    check_plausible(path, sel(pts))
    up = check_up(up)
    if frame is None:
        frame = "unknown" if up is None else "file"
    if frame not in FRAMES:
        raise ValueError(f"frame must be one of {FRAMES}, got {frame!r}")
    return InputCloud(
        points=np.ascontiguousarray(sel(pts)),
        labels=None if labels is None else sel(np.asarray(labels, np.int16)),
        normals=None if normals is None else np.ascontiguousarray(sel(np.asarray(normals, np.float64))),
        colors=None if colors is None else sel(np.asarray(colors, np.uint8)),
        # copies: never read-only views of the file's buffer
        fields={k: np.array(sel(np.asarray(v))) for k, v in fields.items()},
        up=up, frame=frame, source=str(path), num_invalid_dropped=int(n - valid.sum()),
        organized_shape=None if organized_shape is None else tuple(int(s) for s in organized_shape),
        file_index=np.arange(n, dtype=np.int64) if keep is None else keep.astype(np.int64),
        sample=sample, notes=tuple(notes))


#: a cloud in metres of what a robot's depth camera or lidar sees near it: beyond these
#: (median range from the sensor, robust extent) it is in other units
MAX_MEDIAN_RANGE_M = 50.0
MAX_EXTENT_M = 1000.0
MIN_EXTENT_M = 0.01


def check_metric_units(cloud: "InputCloud", scale: float = 1.0, field_name: str = "scale") -> None:
    """ValueError naming the file when its points (after `scale`) cannot be metres: median
    range from the origin (the sensor, for camera-frame clouds) over 50 m or a robust extent
    (1st-99th percentile, largest axis) over 1 km, which millimetres give (hint scale=0.001),
    or an extent under 1 cm. Also an error when no valid point is left."""
    check_metric_points(cloud.points, cloud.source, cloud.num_invalid_dropped, scale, field_name)


def check_metric_points(pts: np.ndarray, source: str = "", num_dropped: int = 0,
                        scale: float = 1.0, field_name: str = "scale") -> None:
    """`check_metric_units` of points (N, 3) read from `source` (num_dropped: invalid ones
    left out)."""
    src = source or "the cloud"
    if len(pts) == 0:
        total = num_dropped
        raise ValueError(f"{src}: no valid points: all {total} of its points were dropped "
                         f"(xyz all zero, NaN or inf)" if total else f"{src}: no points")
    if len(pts) < 10:
        return
    med = float(np.median(np.linalg.norm(pts, axis=1)))
    lo, hi = np.percentile(pts, [1, 99], axis=0)
    ext = float((hi - lo).max())
    what = f"median range {med:.4g} m, extent {ext:.4g} m"
    given = "" if scale == 1.0 else f" (after {field_name}={scale:g})"
    if med > MAX_MEDIAN_RANGE_M or ext > MAX_EXTENT_M:
        hint = ""
        for k, unit in ((0.001, "millimetres"), (0.01, "centimetres")):
            if med * k <= MAX_MEDIAN_RANGE_M and ext * k <= MAX_EXTENT_M:
                hint = f"; if it is in {unit}, set {field_name}={scale * k:g}"
                break
        raise ValueError(f"{src}: implausible for metres{given}: {what} (a depth camera or "
                         f"lidar near a stair sees within {MAX_MEDIAN_RANGE_M:g} m){hint}")
    if ext < MIN_EXTENT_M:
        raise ValueError(f"{src}: implausible for metres{given}: {what}, under "
                         f"{MIN_EXTENT_M * 100:g} cm across (a misread file, or other units: "
                         f"set {field_name}= to the metres per unit)")


def read_bytes(path) -> bytes:
    """The whole file, or a ReadError naming it (missing, a folder, no permission ...)."""
    p = Path(path)
    try:
        return p.read_bytes()
    except FileNotFoundError:
        raise ReadError(f"{p}: no such file") from None
    except IsADirectoryError:
        raise ReadError(f"{p}: is a folder, not a file") from None
    except OSError as e:
        raise ReadError(f"{p}: cannot read ({e.strerror or e})") from e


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
    if suffix == ".pcd":
        from simstairs.dataset.pcd import read_pcd as reader
    elif suffix == ".ply":
        from simstairs.dataset.ply import read_ply as reader
    elif suffix == ".txt":
        from simstairs.dataset.txt import read_txt as reader
    else:
        raise ReadError(f"{p}: unknown suffix {p.suffix!r}; readable: {', '.join(SUFFIXES)} "
                        f"or a dataset folder")
    return reader(p, up=up, frame=frame)


def read_depth_image(path, intr, depth_scale_m: float = 0.001, up=None, attitude=None) -> InputCloud:
    """A depth image back-projected to a cloud in the camera optical frame; see `depth.py`."""
    from simstairs.dataset.depth import read_depth_image as f

    return f(path, intr, depth_scale_m=depth_scale_m, up=up, attitude=attitude)


def attitude_to_up(roll_deg: float, pitch_deg: float) -> np.ndarray:
    """Gravity-up in the camera optical frame from an IMU attitude; see `depth.py`."""
    from simstairs.dataset.depth import attitude_to_up as f

    return f(roll_deg, pitch_deg)


_LAZY = {"read_pcd": "pcd", "write_pcd": "pcd", "lzf_compress": "pcd", "lzf_decompress": "pcd",
         "read_ply": "ply", "read_txt": "txt"}


def __getattr__(name: str) -> Any:
    # Re-exports of the format modules, imported on first use (they import this module).
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f"simstairs.dataset.{_LAZY[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
