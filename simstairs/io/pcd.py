"""PCD v0.7 (Point Cloud Library) reader and writer.

The header is parsed and checked here (clear messages naming the file); the binary and
binary_compressed bodies are decoded by `pypcd4` (LZF in C through python-lzf), after the
byte counts are checked against the header (a binary_compressed body with a COUNT > 1 field
is split here: pypcd4 lays such a field out as k separate fields, not as PCL writes it);
ascii bodies are parsed here, because PCL
prints a TYPE F `rgb` as its unsigned integer bits, which pypcd4's `np.loadtxt` would read
as a float value (wrong colours), and it splits on single spaces only.

Header lines, in this order in files PCL writes (we accept any order):

    VERSION 0.7 / FIELDS x y z rgb / SIZE 4 4 4 4 / TYPE F F F U / COUNT 1 1 1 1 /
    WIDTH w / HEIGHT h / VIEWPOINT tx ty tz qw qx qy qz / POINTS w*h / DATA ascii|binary|binary_compressed

- ascii: one point a line, the fields' values in order (a COUNT-k field gives k values).
- binary: WIDTH*HEIGHT packed little-endian records (array of structs). The body must have
  exactly that many bytes: missing ones are "truncated"; extra ones are an error (e.g. an
  ascii body under a `DATA binary` line, read as floats, would be garbage), except zero
  bytes up to a page (4096) past the data, a known padding, which gives a note.
- binary_compressed: uint32 compressed size, uint32 uncompressed size, then LZF data that
  decompresses to the fields laid out one after another (struct of arrays: all x, all y ...);
  bytes past the compressed data follow the same rule.

Fields named `_` are PCL's padding and are skipped. `rgb` / `rgba` hold colour packed in a
32-bit word 0xAARRGGBB (TYPE F or U: the same bits) and become InputCloud.colors (alpha goes
to fields["alpha"]); `normal_x normal_y normal_z` become normals; an integer `label` field
becomes labels; every other field is kept in InputCloud.fields. HEIGHT > 1 is an organized
cloud (organized_shape = (HEIGHT, WIDTH)). VIEWPOINT is checked but not applied (as PCL and
Open3D do: the points are stored in the file's frame).
"""

from __future__ import annotations

import io
import os
import re
import struct
from pathlib import Path

import numpy as np

from simstairs.io.cloud import InputCloud, ReadError, as_label, finish, read_bytes

__all__ = ["lzf_compress", "lzf_decompress", "read_pcd", "write_pcd"]

#: zero bytes past the data up to this many are padding (a note), not an error
PAD_MAX = 4096
_TEXT = frozenset(b"0123456789+-.eEnaifNAIF \t\r\n")

_KEYS = ("VERSION", "FIELDS", "SIZE", "TYPE", "COUNT", "WIDTH", "HEIGHT", "VIEWPOINT", "POINTS",
         "DATA")
_DATA_KINDS = ("ascii", "binary", "binary_compressed")
_DTYPES = {("F", 4): "<f4", ("F", 8): "<f8", ("I", 1): "i1", ("I", 2): "<i2", ("I", 4): "<i4",
           ("I", 8): "<i8", ("U", 1): "u1", ("U", 2): "<u2", ("U", 4): "<u4", ("U", 8): "<u8"}
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_RESERVED = ("x", "y", "z", "rgb", "rgba", "normal_x", "normal_y", "normal_z")

# ---------------------------------------------------------------------------------------------
# LZF (liblzf's format, as PCL uses it): python-lzf's C codec (pypcd4's dependency), with
# our checks and messages.


def lzf_decompress(data: bytes, size: int) -> bytes:
    """Decompress LZF `data` that must expand to exactly `size` bytes.

    Raises ValueError (with what is wrong) on corrupt input or a size mismatch."""
    import lzf

    if size == 0:
        if data:
            raise ValueError("corrupt LZF data: output overflows the uncompressed size 0")
        return b""
    try:
        raw = lzf.decompress(bytes(data), size)
    except ValueError:
        raise ValueError("corrupt LZF data: not a valid LZF stream (a back reference before "
                         "the start of the output, or the input ends inside a token)") from None
    if raw is None:
        raise ValueError(f"corrupt LZF data: output overflows the uncompressed size {size}")
    if len(raw) != size:
        raise ValueError(f"LZF data expands to {len(raw)} bytes, expected {size}")
    return raw


def lzf_compress(data: bytes) -> bytes:
    """LZF-compress `data` (liblzf through python-lzf); b"" for empty data."""
    import lzf

    if not data:
        return b""
    # the worst case of LZF: one control byte per 32 literals
    return lzf.compress(bytes(data), len(data) + len(data) // 32 + 16)


# ---------------------------------------------------------------------------------------------
# Reading


def _header(path, buf: bytes):
    """Parse the header: (dict of key -> list of tokens, byte offset of the data, line count)."""
    h: dict[str, list[str]] = {}
    pos = 0
    lineno = 0
    while True:
        end = buf.find(b"\n", pos)
        if end < 0:
            if "DATA" not in h:
                what = "not a PCD file" if not h else "corrupt header"
                raise ReadError(f"{path}: {what}: no DATA line")
            end = len(buf)
        lineno += 1
        try:
            line = buf[pos:end].decode("ascii").strip()
        except UnicodeDecodeError:
            raise ReadError(f"{path}: not a PCD file or corrupt header (line {lineno} is not "
                            f"text)") from None
        pos = end + 1
        if not line or line.startswith("#"):
            continue
        key, *vals = line.split()
        key = key.upper()
        if key == "COLUMNS":  # PCD v0.5 name for FIELDS
            key = "FIELDS"
        if key not in _KEYS:
            if not h:
                raise ReadError(f"{path}: not a PCD file (line {lineno} starts {key!r})")
            raise ReadError(f"{path}: corrupt header: unknown line {lineno}: {line[:60]!r}")
        if key in h:
            raise ReadError(f"{path}: corrupt header: {key} given twice (line {lineno})")
        h[key] = vals
        if key == "DATA":
            return h, min(pos, len(buf)), lineno


def _layout(path, h):
    """[(name, dtype, count)] from FIELDS/SIZE/TYPE/COUNT, and the point count."""
    for k in ("FIELDS", "SIZE", "TYPE", "WIDTH", "HEIGHT", "DATA"):
        if k not in h:
            raise ReadError(f"{path}: corrupt header: no {k} line")
    names, sizes, types = h["FIELDS"], h["SIZE"], h["TYPE"]
    counts = h.get("COUNT", ["1"] * len(names))
    if not names or not len(names) == len(sizes) == len(types) == len(counts):
        raise ReadError(f"{path}: corrupt header: FIELDS ({len(names)}), SIZE ({len(sizes)}), "
                        f"TYPE ({len(types)}) and COUNT ({len(counts)}) differ in length")

    def integer(key, s, lo=0):
        try:
            v = int(s)
        except ValueError:
            v = lo - 1
        if v < lo:
            raise ReadError(f"{path}: corrupt header: {key} {s!r} is not an integer >= {lo}")
        return v

    layout = []
    seen = set()
    for name, s, t, c in zip(names, sizes, types, counts):
        dt = _DTYPES.get((t.upper(), integer("SIZE", s, 1)))
        if dt is None:
            raise ReadError(f"{path}: corrupt header: field {name!r} has TYPE {t} SIZE {s}")
        if name != "_" and name in seen:
            raise ReadError(f"{path}: corrupt header: field {name!r} given twice")
        seen.add(name)
        layout.append((name, np.dtype(dt), integer("COUNT", c, 1)))
    w, hh = integer("WIDTH", h["WIDTH"][0] if h["WIDTH"] else ""), \
        integer("HEIGHT", h["HEIGHT"][0] if h["HEIGHT"] else "")
    n = w * hh
    if "POINTS" in h:
        p = integer("POINTS", h["POINTS"][0] if h["POINTS"] else "")
        if p != n:
            raise ReadError(f"{path}: corrupt header: POINTS {p} but WIDTH x HEIGHT = "
                            f"{w} x {hh} = {n}")
    if "VIEWPOINT" in h:
        try:
            ok = len([float(v) for v in h["VIEWPOINT"]]) == 7
        except ValueError:
            ok = False
        if not ok:
            raise ReadError(f"{path}: corrupt header: VIEWPOINT needs 7 numbers, got "
                            f"{' '.join(h['VIEWPOINT'])!r}")
    kind = h["DATA"][0].lower() if h["DATA"] else ""
    if kind not in _DATA_KINDS:
        raise ReadError(f"{path}: corrupt header: DATA {kind!r}, expected one of {_DATA_KINDS}")
    return layout, n, w, hh, kind


def _struct_dtype(layout) -> np.dtype:
    return np.dtype([(name if name != "_" else f"_pad{i}", dt, (c,) if c > 1 else ())
                     for i, (name, dt, c) in enumerate(layout)])


def _parse_ascii(path, body: bytes, layout, n: int, first_line: int) -> dict[str, np.ndarray]:
    try:
        text = body.decode("ascii")
    except UnicodeDecodeError as e:
        raise ReadError(f"{path}: DATA ascii has non-text bytes at data offset {e.start}") from None
    ncols = sum(c for _, _, c in layout)
    # every line must have exactly ncols values: a short line would shift all later points
    rows, line_no = [], []
    for i, line in enumerate(text.split("\n")):
        t = line.split()
        if not t:
            continue
        if len(t) != ncols:
            raise ReadError(f"{path}: line {first_line + i}: {len(t)} values, expected {ncols} "
                            f"({' '.join(nm for nm, _, _ in layout)})")
        rows.append(t)
        line_no.append(first_line + i)
    if len(rows) != n:
        what = "truncated" if len(rows) < n else "corrupt"
        raise ReadError(f"{path}: {what}: {len(rows)} points in DATA ascii, header says {n}")
    tab = np.array(rows, dtype=str).reshape(n, ncols)
    cols: dict[str, np.ndarray] = {}
    j = 0
    for name, dt, c in layout:
        block = tab[:, j:j + c]
        j += c
        if name == "_":
            continue
        try:
            if dt.kind == "f" and name in ("rgb", "rgba") and dt.itemsize == 4:
                # PCL writes packed colour as an unsigned integer even for TYPE F; others
                # print the float whose bits are the colour. Accept both.
                isint = np.char.isdigit(block)
                bits = np.zeros(block.shape, np.uint32)
                bits[isint] = block[isint].astype(np.uint64).astype(np.uint32)
                bits[~isint] = block[~isint].astype(np.float64).astype(np.float32).view(np.uint32)
                arr = bits.view(np.float32)
            elif dt.kind == "f":
                arr = block.astype(np.float64).astype(dt)
            else:
                arr = block.astype(np.int64 if dt.kind == "i" else np.uint64)
                info = np.iinfo(dt)
                if arr.size and (arr.min() < info.min or arr.max() > info.max):
                    raise ValueError(f"a value outside the range of {dt}")
                arr = arr.astype(dt)
        except (ValueError, OverflowError) as e:
            bad = _first_bad(block, dt)
            where = f"line {line_no[bad]}" if bad is not None else "DATA ascii"
            raise ReadError(f"{path}: {where}: field {name!r} ({dt}) has an unreadable value "
                            f"({e})") from None
        cols[name] = arr[:, 0] if c == 1 else arr
    return cols


def _first_bad(block, dt):
    """Row of the first value in `block` that does not parse as `dt` (for the message)."""
    for i, row in enumerate(block):
        for s in row:
            try:
                v = float(s) if dt.kind == "f" else int(s)
                if dt.kind != "f" and not np.iinfo(dt).min <= v <= np.iinfo(dt).max:
                    return i
            except ValueError:
                return i
    return None


def _looks_ascii(body: bytes) -> bool:
    head = body[:4096]
    return len(head) > 0 and all(c in _TEXT for c in head)


def _check_excess(path, kind: str, body: bytes, used: int, what: str, notes: list[str]) -> None:
    """Bytes past the data: zero padding up to PAD_MAX is a note, anything else an error."""
    extra = len(body) - used
    if extra <= 0:
        return
    tail = body[used:]
    if extra <= PAD_MAX and not tail.strip(b"\0"):
        notes.append(f"{path}: {extra} zero bytes of padding after the DATA {kind} body "
                     f"(ignored)")
        return
    hint = ""
    if _looks_ascii(body):
        hint = ("; the body is ascii text: the header's DATA line is wrong (the file is "
                "DATA ascii?)")
    raise ReadError(f"{path}: corrupt: DATA {kind} body has {len(body)} bytes, but {what}: "
                    f"{extra} bytes too many, and not zero padding{hint}")


def _pypcd4_columns(path, layout, n: int, w: int, hh: int, kind: str, body: bytes):
    """The fields of a checked binary / binary_compressed body, decoded by pypcd4."""
    from pypcd4 import PointCloud

    # a canonical v0.7 header for what our parser read (pypcd4 takes only v0.7 headers)
    header = ("VERSION 0.7\n"
              f"FIELDS {' '.join(nm for nm, _, _ in layout)}\n"
              f"SIZE {' '.join(str(dt.itemsize) for _, dt, _ in layout)}\n"
              f"TYPE {' '.join({'f': 'F', 'i': 'I', 'u': 'U'}[dt.kind] for _, dt, _ in layout)}\n"
              f"COUNT {' '.join(str(c) for _, _, c in layout)}\n"
              f"WIDTH {w}\nHEIGHT {hh}\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA {kind}\n")
    try:
        rec = PointCloud.from_fileobj(io.BytesIO(header.encode() + body)).pc_data
    except Exception as e:  # lzf's ValueError, pypcd4's RuntimeError, pydantic's errors
        raise ReadError(f"{path}: corrupt DATA {kind} body ({type(e).__name__}: {e})") from e
    cols: dict[str, np.ndarray] = {}
    for name, dt, c in layout:
        if name == "_":
            continue
        if c == 1:
            arr = rec[name]
        else:  # pypcd4 splits a COUNT-k field into name__0000 .. name__{k-1}
            arr = np.stack([rec[f"{name}__{i:04d}"] for i in range(c)], axis=1)
        cols[name] = np.asarray(arr).astype(dt, copy=False)
    return cols


def _parse_pcd(path, buf: bytes, notes: list[str] | None = None):
    notes = [] if notes is None else notes
    h, start, nlines = _header(path, buf)
    layout, n, w, hh, kind = _layout(path, h)
    sdt = _struct_dtype(layout)
    body = buf[start:]
    body_len = len(body)
    fields = " ".join(nm for nm, _, _ in layout)
    if kind == "ascii":
        cols = _parse_ascii(path, body, layout, n, nlines + 1)
    elif kind == "binary":
        need = n * sdt.itemsize
        if body_len < need:
            raise ReadError(f"{path}: truncated: DATA binary needs {need} bytes for {n} points "
                            f"of {sdt.itemsize} bytes, the file has {body_len}")
        _check_excess(path, kind, body, need, f"the header's {n} points of {sdt.itemsize} "
                      f"bytes ({fields}) need {need}", notes)
        cols = _pypcd4_columns(path, layout, n, w, hh, kind, body[:need])
    else:
        if body_len < 8:
            raise ReadError(f"{path}: truncated: DATA binary_compressed has no size words")
        csize, usize = struct.unpack_from("<II", buf, start)
        need = n * sdt.itemsize
        if usize != need:
            raise ReadError(f"{path}: corrupt: uncompressed size {usize} bytes, but {n} points "
                            f"of {sdt.itemsize} bytes need {need}")
        if body_len - 8 < csize:
            raise ReadError(f"{path}: truncated: compressed size {csize} bytes, the file has "
                            f"{body_len - 8} after the size words")
        _check_excess(path, kind, body, 8 + csize, f"its size words say 8 + {csize}", notes)
        if n == 0:
            cols = {nm: np.zeros((0, c) if c > 1 else 0, dt) for nm, dt, c in layout if nm != "_"}
        elif any(c > 1 for _, _, c in layout):
            # pypcd4 lays a COUNT-k field out as k fields of n values each, where PCL (and
            # Open3D) write n points of k values: decode those here, with the same C LZF
            try:
                raw = lzf_decompress(buf[start + 8:start + 8 + csize], usize)
            except ValueError as e:
                raise ReadError(f"{path}: {e}") from None
            cols, off = {}, 0
            for name, dt, c in layout:  # struct of arrays: each field's n values in turn
                arr = np.frombuffer(raw, dt, count=n * c, offset=off)
                off += n * c * dt.itemsize
                if name != "_":
                    cols[name] = arr if c == 1 else arr.reshape(n, c)
        else:
            try:
                cols = _pypcd4_columns(path, layout, n, w, hh, kind, body[:8 + csize])
            except ReadError:
                try:  # say what is wrong with the LZF stream, in our words
                    lzf_decompress(buf[start + 8:start + 8 + csize], usize)
                except ValueError as e:
                    raise ReadError(f"{path}: {e}") from None
                raise
    return cols, layout, n, w, hh


def read_pcd(path: str | os.PathLike, *, up=None, frame: str | None = None) -> InputCloud:
    """Read a PCD file (v0.7; v0.5 `COLUMNS` accepted) into an InputCloud.

    points (N, 3) float64 from x y z; invalid points (all zero, NaN, inf) dropped.
    Raises ReadError naming the file for a missing, truncated or corrupt file.
    """
    p = Path(path)
    notes: list[str] = []
    cols, layout, n, w, hh = _parse_pcd(p, read_bytes(p), notes)
    counts = {nm: c for nm, _, c in layout}
    for k in "xyz":
        if k not in cols or counts[k] != 1:
            raise ReadError(f"{p}: no single-valued field {k!r} (fields: "
                            f"{' '.join(nm for nm, _, _ in layout)})")
    pts = np.column_stack([cols.pop(k).astype(np.float64) for k in "xyz"])
    normals = None
    if all(k in cols and counts[k] == 1 for k in ("normal_x", "normal_y", "normal_z")):
        normals = np.column_stack([cols.pop(k) for k in ("normal_x", "normal_y", "normal_z")])
    colors = None
    for k in ("rgb", "rgba"):
        if k in cols and counts[k] == 1 and cols[k].dtype.itemsize == 4:
            bits = np.ascontiguousarray(cols.pop(k)).view(np.uint32)
            colors = np.column_stack([(bits >> 16) & 255, (bits >> 8) & 255, bits & 255]
                                     ).astype(np.uint8)
            if k == "rgba":
                cols["alpha"] = (bits >> 24).astype(np.uint8)
            break
    labels = None
    if "label" in cols and counts["label"] == 1:
        labels = as_label(cols["label"])
        if labels is not None:
            del cols["label"]
    return finish(p, pts, labels=labels, normals=normals, colors=colors, fields=cols, up=up,
                  frame=frame, organized_shape=(hh, w) if hh > 1 else None, notes=notes)


# ---------------------------------------------------------------------------------------------
# Writing


def _pcd_type(path, name: str, a: np.ndarray) -> tuple[np.ndarray, str, int]:
    if a.dtype == bool:
        a = a.astype(np.uint8)
    kind = {"f": "F", "i": "I", "u": "U"}.get(a.dtype.kind)
    if kind is None or (kind == "F" and a.dtype.itemsize not in (4, 8)):
        raise ValueError(f"{path}: field {name!r} has dtype {a.dtype}; PCD stores float32/64, "
                         f"(u)int8-64 or bool")
    return a.astype(a.dtype.newbyteorder("<")), kind, a.dtype.itemsize


def write_pcd(path: str | os.PathLike, points, fields: dict | None = None, data: str = "ascii",
              colors=None, *, normals=None, organized_shape: tuple[int, int] | None = None,
              xyz_dtype=np.float32) -> Path:
    """Write a PCD v0.7 file that PCL and Open3D read.

    points: (N, 3) metres, written as `xyz_dtype` (float32, PCL's usual, or float64).
    fields: optional name -> (N,) or (N, k) array (float32/64, (u)int8-64, bool), e.g.
        `intensity`, `label`; a (N, k) array becomes a COUNT-k field.
    colors: optional (N, 3) uint8 RGB, written as the packed `rgb` field (TYPE U, 0x00RRGGBB).
    normals: optional (N, 3), written as normal_x normal_y normal_z.
    data: "ascii", "binary" or "binary_compressed" (LZF).
    organized_shape: (height, width) with height * width == N, for an organized cloud.
    Written atomically (temporary name, then rename). Returns the path.
    """
    from simstairs.io.files import atomic_write_bytes

    p = Path(path)
    if data not in _DATA_KINDS:
        raise ValueError(f"data must be one of {_DATA_KINDS}, got {data!r}")
    pts = np.asarray(points)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must have shape (N, 3), got {pts.shape}")
    n = len(pts)
    cols: list[tuple[str, np.ndarray]] = [(k, pts[:, i].astype(xyz_dtype)) for i, k in enumerate("xyz")]
    if normals is not None:
        nr = np.asarray(normals, np.float32)
        if nr.shape != (n, 3):
            raise ValueError(f"normals must have shape ({n}, 3), got {nr.shape}")
        cols += [(f"normal_{k}", nr[:, i]) for i, k in enumerate("xyz")]
    if colors is not None:
        c = np.asarray(colors)
        if (c.shape != (n, 3) or not np.issubdtype(c.dtype, np.integer)
                or (c.size and (c.min() < 0 or c.max() > 255))):
            raise ValueError(f"colors must be ({n}, 3) integers 0-255 (e.g. uint8), got "
                             f"{c.dtype} {c.shape}")
        c = c.astype(np.uint32)
        cols.append(("rgb", (c[:, 0] << 16) | (c[:, 1] << 8) | c[:, 2]))
    for name, a in (fields or {}).items():
        a = np.asarray(a)
        if not _NAME.match(name) or name in _RESERVED:
            raise ValueError(f"field name {name!r} is not allowed (reserved or not an identifier)")
        if a.ndim not in (1, 2) or len(a) != n:
            raise ValueError(f"field {name!r} must have shape ({n},) or ({n}, k), got {a.shape}")
        cols.append((name, a))
    if organized_shape is None:
        height, width = 1, n
    else:
        height, width = (int(s) for s in organized_shape)
        if height * width != n:
            raise ValueError(f"organized_shape {organized_shape} does not hold {n} points")
    typed = [(name, *_pcd_type(p, name, a)) for name, a in cols]
    counts = [1 if a.ndim == 1 else a.shape[1] for _, a, _, _ in typed]
    header = ("# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n"
              f"FIELDS {' '.join(nm for nm, _, _, _ in typed)}\n"
              f"SIZE {' '.join(str(s) for _, _, _, s in typed)}\n"
              f"TYPE {' '.join(t for _, _, t, _ in typed)}\n"
              f"COUNT {' '.join(map(str, counts))}\n"
              f"WIDTH {width}\nHEIGHT {height}\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA {data}\n")
    if data == "ascii":
        blocks, fmts = [], []
        for _, a, t, s in typed:
            a2 = a.reshape(n, a.shape[1] if a.ndim == 2 else 1)  # (n=0 too)
            blocks.append(a2.astype(np.float64) if t == "F" else a2)
            # 9 / 17 significant digits make float32 / float64 round-trip exactly
            fmts += [("%.9g" if s == 4 else "%.17g") if t == "F" else "%d"] * a2.shape[1]
        buf = io.StringIO()
        if n:
            table = np.empty((n, len(fmts)), dtype=object)
            j = 0
            for b in blocks:
                table[:, j:j + b.shape[1]] = b
                j += b.shape[1]
            np.savetxt(buf, table, fmt=fmts)
        body = buf.getvalue().encode()
    else:
        sdt = np.dtype([(nm, a.dtype, (c,) if a.ndim == 2 else ())
                        for (nm, a, _, _), c in zip(typed, counts)])
        if data == "binary":
            rec = np.empty(n, sdt)
            for nm, a, _, _ in typed:
                rec[nm] = a
            body = rec.tobytes()
        else:
            raw = b"".join(np.ascontiguousarray(a).tobytes() for _, a, _, _ in typed)
            comp = lzf_compress(raw) if raw else b""
            body = struct.pack("<II", len(comp), len(raw)) + comp
    return atomic_write_bytes(p, header.encode() + body)
