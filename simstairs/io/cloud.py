"""The cloud every reader returns (`InputCloud`), the error they raise (`ReadError`) and the
checks they share: invalid points dropped and counted (`finish`), implausible values refused
(`check_plausible`), an up vector normalised (`check_up`), label and colour columns converted
(`as_label`, `as_colors`), a cloud's units checked against metres (`check_metric_units`).

The format modules (`pcd`, `ply`, `txt`, `depth`) and the front door (`readers.read_cloud`)
import these from here; this module imports none of them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from simstairs.dataset.format import Sample

__all__ = [
    "FRAMES",
    "InputCloud",
    "ReadError",
    "as_colors",
    "as_label",
    "check_metric_points",
    "check_metric_units",
    "check_plausible",
    "check_up",
    "finish",
    "read_bytes",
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

