"""PLY reader and writer. The reader: ascii, binary_little_endian and binary_big_endian, the
`vertex` element.

The vertex element may have any fixed-size properties (char/int8, uchar/uint8, short/int16,
ushort/uint16, int/int32, uint/uint32, float/float32, double/float64): `x y z` are the points,
`nx ny nz` the normals, `red green blue` the colours, an integer `label` the paper labels,
and every other property goes to InputCloud.fields under its own name (e.g. our `cls`,
`step`). Other elements (faces, edges ...) are skipped; list properties in the vertex
element are refused. Writing: `write_ply` (a LabeledCloud) and `write_ply_arrays`.

The header is parsed and checked here (clear messages naming the file and line); the vertex
data are decoded by `plyfile`. The data must match the header: an ascii file with more data
lines than its elements declare, or a binary file with bytes after its last element, is an
error (never the first N vertices kept silently).
"""

from __future__ import annotations

import io
import os
import re
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from simstairs.io.cloud import InputCloud, ReadError, as_colors, as_label, finish, read_bytes

if TYPE_CHECKING:  # pragma: no cover
    from simstairs.sensor.cloud import LabeledCloud

__all__ = ["read_ply", "write_ply", "write_ply_arrays"]

_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2",
          "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4",
          "uint32": "u4", "float": "f4", "float32": "f4", "double": "f8", "float64": "f8"}
_FORMATS = {"ascii": None, "binary_little_endian": "<", "binary_big_endian": ">"}
_NORMALS = (("nx", "ny", "nz"), ("normal_x", "normal_y", "normal_z"))
_COLORS = (("red", "green", "blue"), ("r", "g", "b"), ("diffuse_red", "diffuse_green", "diffuse_blue"))


def _header(path, buf: bytes):
    """(format, [(element name, count, [(prop name, type | (count type, item type))])],
    data offset, header line count)."""
    if not buf.startswith(b"ply"):
        raise ReadError(f"{path}: not a PLY file (does not start with 'ply')")
    m = re.search(rb"\nend_header[ \t]*\r?(\n|$)", buf)
    if m is None:
        raise ReadError(f"{path}: corrupt header: no end_header line")
    end, start = m.start() + 1, m.end()
    try:
        lines = buf[:end].decode("ascii").splitlines()
    except UnicodeDecodeError:
        raise ReadError(f"{path}: corrupt header (not text)") from None
    fmt, elements = None, []
    for i, line in enumerate(lines[1:], start=2):
        t = line.split()
        if not t or t[0] in ("comment", "obj_info"):
            continue
        bad = f"{path}: corrupt header: line {i}: {line.strip()[:60]!r}"
        if t[0] == "format":
            if len(t) != 3 or t[1] not in _FORMATS:
                raise ReadError(f"{bad} (format must be one of {', '.join(_FORMATS)})")
            fmt = t[1]
        elif t[0] == "element":
            if len(t) != 3 or not t[2].isdigit():
                raise ReadError(bad)
            elements.append((t[1], int(t[2]), []))
        elif t[0] == "property":
            if not elements:
                raise ReadError(f"{bad} (property before any element)")
            if len(t) == 5 and t[1] == "list" and t[2] in _TYPES and t[3] in _TYPES:
                elements[-1][2].append((t[4], (_TYPES[t[2]], _TYPES[t[3]])))
            elif len(t) == 3 and t[1] in _TYPES:
                if t[2] in [p for p, _ in elements[-1][2]]:
                    raise ReadError(f"{bad} (property given twice)")
                elements[-1][2].append((t[2], _TYPES[t[1]]))
            else:
                raise ReadError(f"{bad} (unknown property type)")
        else:
            raise ReadError(bad)
    if fmt is None:
        raise ReadError(f"{path}: corrupt header: no format line")
    return fmt, elements, start, len(lines) + 1


def _skip_binary(path, buf, off: int, name: str, count: int, props, bo: str) -> int:
    """Byte offset after `count` instances of an element; ReadError if the file ends first."""
    def item(t):
        return np.dtype(t).itemsize

    if all(isinstance(t, str) for _, t in props):
        end = off + count * sum(item(t) for _, t in props)
    elif count == 0:
        end = off
    else:
        # Fast path for lists of one length in every instance (triangle meshes): take the
        # lengths of the first instance, then check them in all instances with one view.
        pos, lens = off, []
        for _, t in props:
            if isinstance(t, str):
                pos += item(t)
                continue
            if pos + item(t[0]) > len(buf):
                raise ReadError(f"{path}: truncated inside element {name!r}")
            k = int(np.frombuffer(buf, bo + t[0], 1, pos)[0])
            lens.append((pos - off, t[0], k))
            pos += item(t[0]) + k * item(t[1])
        size = pos - off
        uniform = off + count * size <= len(buf) and all(
            (np.ndarray((count,), bo + ct, buf, off + rel, (size,)) == k).all()
            for rel, ct, k in lens)
        if uniform:
            end = off + count * size
        else:  # lists of varying lengths: walk them
            end = off
            for _ in range(count):
                for _, t in props:
                    if isinstance(t, str):
                        end += item(t)
                        continue
                    if end + item(t[0]) > len(buf):
                        raise ReadError(f"{path}: truncated inside element {name!r}")
                    end += item(t[0]) + int(np.frombuffer(buf, bo + t[0], 1, end)[0]) * item(t[1])
    if end > len(buf):
        raise ReadError(f"{path}: truncated: element {name!r} ends at byte {end}, the file "
                        f"has {len(buf)}")
    return end


_PLY_NAME = {"i1": "char", "u1": "uchar", "i2": "short", "u2": "ushort", "i4": "int",
             "u4": "uint", "f4": "float", "f8": "double"}


def _plyfile_vertices(path, fmt: str, n: int, props, data: bytes, line_no=None):
    """The vertex properties of `data` (exactly the vertex element's lines or bytes), decoded
    by plyfile under a header of that element alone; ReadError naming the file (and, for
    ascii, the line) otherwise."""
    import plyfile

    head = "\n".join(["ply", f"format {fmt} 1.0", f"element vertex {n}"]
                     + [f"property {_PLY_NAME[t]} {name}" for name, t in props]
                     + ["end_header"]) + "\n"
    try:
        rec = plyfile.PlyData.read(io.BytesIO(head.encode() + data))["vertex"].data
    except (plyfile.PlyParseError, ValueError, OverflowError) as e:
        row = getattr(e, "row", None)
        prop = getattr(e, "prop", None)
        where = (f"line {line_no[row]}" if line_no is not None and row is not None
                 and 0 <= row < len(line_no) else "vertex data")
        what = f"property {prop.name!r}: " if prop is not None else ""
        msg = getattr(e, "message", None) or str(e)
        raise ReadError(f"{path}: {where}: {what}unreadable vertex data ({msg})") from None
    # native byte order, so downstream numpy code never sees '>' dtypes
    return {name: np.asarray(rec[name]).astype(np.dtype(t)) for name, t in props}


def _read_vertices(path, buf, fmt, elements, start, nlines) -> dict[str, np.ndarray]:
    names = [e[0] for e in elements]
    if "vertex" not in names:
        raise ReadError(f"{path}: no vertex element (elements: {', '.join(names) or 'none'})")
    vi = names.index("vertex")
    _, n, props = elements[vi]
    if any(not isinstance(t, str) for _, t in props):
        raise ReadError(f"{path}: list properties in the vertex element are not supported")
    if fmt == "ascii":
        lines = buf[start:].split(b"\n")
        data = [i for i, line in enumerate(lines) if line.strip()]  # one per element instance
        skip = sum(e[1] for e in elements[:vi])
        total = sum(e[1] for e in elements)
        if len(data) < skip + n:
            raise ReadError(f"{path}: truncated: {max(len(data) - skip, 0)} vertex lines, "
                            f"header says {n}")
        if len(data) > total:
            declared = ", ".join(f"{e[0]} {e[1]}" for e in elements)
            raise ReadError(f"{path}: corrupt: {len(data)} data lines, but the header declares "
                            f"{total} ({declared}): line {nlines + 1 + data[total]} and the "
                            f"{len(data) - total - 1} after it are in no element (more vertex "
                            f"lines than 'element vertex {n}'?)")
        rows = data[skip:skip + n]
        line_no = [nlines + 1 + i for i in rows]
        for i, ln in zip(rows, line_no):
            k = len(lines[i].split())
            if k != len(props):
                raise ReadError(f"{path}: line {ln}: {k} values, vertex has {len(props)} "
                                f"properties")
        body = b"\n".join(lines[i] for i in rows) + b"\n"
        return _plyfile_vertices(path, fmt, n, props, body, line_no)
    bo = _FORMATS[fmt]
    off = start
    for name, count, eprops in elements[:vi]:
        off = _skip_binary(path, buf, off, name, count, eprops, bo)
    dt = np.dtype([(name, bo + t) for name, t in props])
    need = n * dt.itemsize
    if len(buf) - off < need:
        raise ReadError(f"{path}: truncated: {n} vertices of {dt.itemsize} bytes need {need} "
                        f"bytes, the file has {max(len(buf) - off, 0)}")
    end = off + need
    for name, count, eprops in elements[vi + 1:]:  # not used, but a short file is broken
        end = _skip_binary(path, buf, end, name, count, eprops, bo)
    if len(buf) > end and (len(buf) - end > 4096 or buf[end:].strip(b"\0 \t\r\n")):
        raise ReadError(f"{path}: corrupt: {len(buf) - end} bytes after the last element the "
                        f"header declares ({', '.join(f'{e[0]} {e[1]}' for e in elements)})")
    return _plyfile_vertices(path, fmt, n, props, buf[off:end])


def read_ply(path: str | os.PathLike, *, up=None, frame: str | None = None) -> InputCloud:
    """Read the vertex element of a PLY file into an InputCloud (points (N, 3) float64).

    Invalid points (all zero, NaN, inf) are dropped. Raises ReadError naming the file for a
    missing, truncated or corrupt file.
    """
    p = Path(path)
    buf = read_bytes(p)
    cols = _read_vertices(p, buf, *_header(p, buf))
    for k in "xyz":
        if k not in cols:
            raise ReadError(f"{p}: vertex has no {k!r} property (properties: {', '.join(cols)})")
    pts = np.column_stack([cols.pop(k).astype(np.float64) for k in "xyz"])
    normals = colors = labels = None
    for names in _NORMALS:
        if all(k in cols for k in names):
            normals = np.column_stack([cols.pop(k) for k in names])
            break
    for names in _COLORS:
        if all(k in cols for k in names):
            colors = as_colors(p, "/".join(names), np.column_stack([cols.pop(k) for k in names]))
            break
    if "label" in cols:
        labels = as_label(cols["label"])
        if labels is not None:
            del cols["label"]
    return finish(p, pts, labels=labels, normals=normals, colors=colors, fields=cols, up=up,
                  frame=frame)


# ---------------------------------------------------------------------------------------------
# Writing


def write_ply(path: str | os.PathLike, cloud: "LabeledCloud") -> Path:
    """Binary little-endian PLY: x y z nx ny nz (float32), label (paper label), cls, step."""
    return write_ply_arrays(path, cloud.points, cloud.normals, cloud.label, cloud.cls, cloud.step)


def write_ply_arrays(path: str | os.PathLike, points: np.ndarray, normals: np.ndarray,
                     label: np.ndarray, cls: np.ndarray | None = None,
                     step: np.ndarray | None = None) -> Path:
    """The PLY of `write_ply` from arrays: points/normals (N, 3), label (N,) paper label,
    cls (N,) uint8 and step (N,) int16 (0 where unknown)."""
    from simstairs.io.files import atomic_write_bytes

    n = len(points)
    for name, a in (("normals", normals), ("label", label), ("cls", cls), ("step", step)):
        if a is not None and len(a) != n:
            raise ValueError(f"{name} has {len(a)} rows, points has {n}")
    dt = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("nx", "<f4"), ("ny", "<f4"),
                   ("nz", "<f4"), ("label", "<i2"), ("cls", "u1"), ("step", "<i2")])
    rec = np.zeros(n, dt)
    for i, k in enumerate("xyz"):
        rec[k] = points[:, i]
        rec["n" + k] = normals[:, i]
    rec["label"] = label
    rec["cls"] = 0 if cls is None else cls
    rec["step"] = 0 if step is None else step
    header = ["ply", "format binary_little_endian 1.0",
              "comment simstairs labeled cloud, camera optical frame, metres",
              f"element vertex {n}"]
    ply_type = {"f": "float", "i": "short", "u": "uchar"}
    header += [f"property {ply_type[dt[name].kind]} {name}" for name in dt.names]
    return atomic_write_bytes(path, ("\n".join(header) + "\nend_header\n").encode() + rec.tobytes())
