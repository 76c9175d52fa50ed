"""The paper's text format, and plain XYZ / XYZRGB text clouds.

One point a line, whitespace- (or comma-) separated columns:

    10 columns: X Y Z R G B Label Nx Ny Nz   (the paper's; Label = step index on treads, else 0)
     6 columns: X Y Z R G B
     3 columns: X Y Z

X Y Z in metres; R G B integers 0-255 (fractions 0-1 are scaled by 255). Blank lines and
lines starting with `#` or `//` (CloudCompare's header) are skipped. Every line must have
the same number of columns: a wrong line is reported with the file and line number.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from simstairs.dataset.readers import InputCloud, ReadError, as_colors, finish, read_bytes

__all__ = ["read_txt"]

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
