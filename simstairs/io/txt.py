"""The paper's text format, and plain XYZ / XYZRGB text clouds.

One point a line, whitespace- (or comma-) separated columns:

    10 columns: X Y Z R G B Label Nx Ny Nz   (the paper's; Label = step index on treads, else 0)
     6 columns: X Y Z R G B
     3 columns: X Y Z

X Y Z in metres; R G B integers 0-255 (fractions 0-1 are scaled by 255). Blank lines and
lines starting with `#` or `//` (CloudCompare's header) are skipped. Every line must have
the same number of columns: a wrong line is reported with the file and line number.

Our writers: `write_paper_txt` (a LabeledCloud) and `write_txt_arrays`.
"""

from __future__ import annotations

import io
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from simstairs.io.cloud import InputCloud, ReadError, as_colors, finish, read_bytes

if TYPE_CHECKING:  # pragma: no cover
    from simstairs.sensor.cloud import LabeledCloud

__all__ = ["read_txt", "write_paper_txt", "write_txt_arrays"]

_LAYOUTS = {3: "X Y Z", 6: "X Y Z R G B", 10: "X Y Z R G B Label Nx Ny Nz"}


def read_txt(path: str | os.PathLike, *, up=None, frame: str | None = None) -> InputCloud:
    """Read a text cloud (see the module docstring) into an InputCloud.

    points (N, 3) float64; colors (N, 3) uint8 (6 and 10 columns); labels (N,) int16 and
    normals (N, 3) float64 (10 columns). Invalid points (all zero, NaN, inf) are dropped.
    Raises ReadError naming the file (and the line) for anything that does not fit.
    """
    p = Path(path)
    buf = read_bytes(p)
    try:
        text = buf.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ReadError(f"{p}: not a text file (undecodable byte at offset {e.start})") from None
    rows, line_no = [], []
    ncols = None
    for i, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s or s.startswith("#") or s.startswith("//"):
            continue
        t = s.replace(",", " ").split()
        if ncols is None:
            ncols = len(t)
            if ncols not in _LAYOUTS:
                raise ReadError(f"{p}: line {i}: {ncols} columns; expected one of "
                                + "; ".join(f"{k} ({v})" for k, v in _LAYOUTS.items()))
        elif len(t) != ncols:
            raise ReadError(f"{p}: line {i}: {len(t)} columns, expected {ncols} like the lines "
                            f"before it ({_LAYOUTS[ncols]})")
        rows.append(t)
        line_no.append(i)
    if ncols is None:
        raise ReadError(f"{p}: no points (empty file or only comments)")
    try:
        tab = np.array(rows, dtype=np.float64)
    except ValueError:
        for t, i in zip(rows, line_no):
            for j, v in enumerate(t):
                try:
                    float(v)
                except ValueError:
                    raise ReadError(f"{p}: line {i}: column {j + 1} ({v[:20]!r}) is not a "
                                    f"number") from None
        raise
    colors = labels = normals = None
    if ncols >= 6:
        colors = as_colors(p, "R G B", tab[:, 3:6])
    if ncols == 10:
        lab = tab[:, 6]
        bad = np.flatnonzero(~np.isfinite(lab) | (lab != np.round(lab)) | (np.abs(lab) > 32767))
        if len(bad):
            raise ReadError(f"{p}: line {line_no[bad[0]]}: Label {lab[bad[0]]:g} is not an "
                            f"integer step index")
        labels = lab.astype(np.int16)
        normals = tab[:, 7:10]
    return finish(p, tab[:, :3], labels=labels, normals=normals, colors=colors, up=up,
                  frame=frame)


# ---------------------------------------------------------------------------------------------
# Writing


def write_paper_txt(path: str | os.PathLike, cloud: "LabeledCloud", rgb: np.ndarray | None = None) -> Path:
    """The paper's text format, one point a line: `X Y Z R G B Label Nx Ny Nz`
    (Label = step index on treads, else 0; RGB 0-255, grey when not given)."""
    return write_txt_arrays(path, cloud.points, cloud.label, cloud.normals, rgb)


def write_txt_arrays(path: str | os.PathLike, points: np.ndarray, label: np.ndarray,
                     normals: np.ndarray, rgb: np.ndarray | None = None) -> Path:
    """The paper's TXT from arrays (see `write_paper_txt`)."""
    from simstairs.io.files import atomic_write_bytes

    n = len(points)
    if rgb is None:
        rgb = np.full((n, 3), 128, np.uint8)
    rgb = np.asarray(rgb)
    if rgb.shape != (n, 3):
        raise ValueError(f"rgb must have shape ({n}, 3), got {rgb.shape}")
    buf = io.StringIO()
    table = np.column_stack([points, rgb, label, normals]).astype(np.float64)
    np.savetxt(buf, table, fmt=["%.6f"] * 3 + ["%d"] * 4 + ["%.6f"] * 3)
    return atomic_write_bytes(path, buf.getvalue().encode())
