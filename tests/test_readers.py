"""Point-cloud readers: round trips, Open3D cross-checks, the real captures, bad files."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from simstairs.io import InputCloud, ReadError, attitude_to_up, read_cloud, read_depth_image
from simstairs.io.pcd import lzf_compress, lzf_decompress, read_pcd, write_pcd
from simstairs.io.ply import write_ply
from simstairs.io.txt import write_paper_txt
from simstairs.sensor.camera import Intrinsics

REAL = Path(__file__).resolve().parents[1].parent / "shared" / "realdata"
KINECT = REAL / "shiaoming-stair-perception"
ANYMAL = REAL / "ori-drs-plane_seg"
# fitted in shared/realdata/README.md (Kinect v2 depth, not published by the source)
KINECT_INTR = Intrinsics(512, 424, 365.3, 365.3, 254.7, 208.6)


def _need(path: Path) -> Path:
    if not path.exists():
        pytest.skip(f"real data {path} is absent (the shared/realdata folder beside the repo)")
    return path


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    from simstairs.dataset.generate import GenerateConfig, run
    from simstairs.sensor.config import sensor_preset

    out = tmp_path_factory.mktemp("ds")
    run(GenerateConfig(n=3, shard_size=2, n_points=800, out=str(out), progress=False,
                       sensor=sensor_preset("d455")))
    return out


def _cloud_arrays(n=60, seed=0):
    rng = np.random.default_rng(seed)
    pts = rng.normal(size=(n, 3)) * [1.0, 0.5, 2.0] + [0, 0, 3]
    pts[4] = 0.0  # a no-return point, as PCL / drivers write them
    pts[7, 1] = np.nan
    pts[9, 2] = np.inf
    fields = {"intensity": rng.random(n).astype(np.float32),
              "hist": rng.random((n, 3)),  # COUNT 3, float64, not last: offsets matter
              "label": rng.integers(0, 6, n).astype(np.int16),
              "ring": rng.integers(0, 255, n).astype(np.uint8)}
    colors = rng.integers(0, 256, (n, 3)).astype(np.uint8)
    normals = rng.normal(size=(n, 3)).astype(np.float32)
    return pts, fields, colors, normals


VALID = np.setdiff1d(np.arange(60), [4, 7, 9])


# ---------------------------------------------------------------------------------------------
# Our own data


def test_shard_and_folder(dataset):
    from simstairs.dataset.store import SimDataset

    s = SimDataset(dataset)[2]
    for path, index in ((dataset, 2), (dataset / "shard-00001.npz", 0)):
        c = read_cloud(path, index=index)
        assert isinstance(c, InputCloud) and c.frame == "camera" and c.num_invalid_dropped == 0
        np.testing.assert_array_equal(c.points, s.cloud.points.astype(np.float64))
        np.testing.assert_array_equal(c.labels, s.cloud.label)
        np.testing.assert_array_equal(c.fields["cls"], s.cloud.cls)
        np.testing.assert_allclose(c.up, s.cloud.up_cam, atol=1e-12)
        assert c.sample.meta["index"] == 2 and c.truth.frame == "camera"
    assert c.labels.dtype == np.int16 and c.points.dtype == np.float64
    up = read_cloud(dataset, index=0, up=[0, 0, 2]).up
    np.testing.assert_array_equal(up, [0, 0, 1])  # the caller's, normalised
    with pytest.raises(IndexError, match="index=3 out of range"):
        read_cloud(dataset, index=3)
    with pytest.raises(IndexError, match="shard-00000.npz: index=2"):
        read_cloud(dataset / "shard-00000.npz", index=2)


def test_ply_round_trip_ours_and_open3d(dataset, tmp_path):
    from simstairs.dataset.store import SimDataset

    lc = SimDataset(dataset)[0].cloud
    c = read_cloud(write_ply(tmp_path / "c.ply", lc))
    np.testing.assert_array_equal(c.points, lc.points.astype(np.float64))
    np.testing.assert_array_equal(c.normals, lc.normals.astype(np.float64))
    np.testing.assert_array_equal(c.labels, lc.label)
    np.testing.assert_array_equal(c.fields["cls"], lc.cls)
    np.testing.assert_array_equal(c.fields["step"], lc.step)
    assert c.frame == "unknown" and c.up is None and c.colors is None
    assert read_cloud(tmp_path / "c.ply", up=lc.up_cam).frame == "file"
    assert lc.label.any(), "the sample should have labelled treads"


def _ply(path, fmt, pts, colors, inten, faces=True):
    n = len(pts)
    head = ["ply", f"format {fmt} 1.0", "comment test", f"element vertex {n}",
            "property double x", "property double y", "property double z",
            "property uchar red", "property uchar green", "property uchar blue",
            "property float intensity", "element face 2",
            "property list uchar int vertex_indices", "end_header"]
    if not faces:
        head = head[:-3] + head[-1:]
    head = ("\n".join(head) + "\n").encode()
    if fmt == "ascii":
        body = "".join(f"{p[0]!r} {p[1]!r} {p[2]!r} {c[0]} {c[1]} {c[2]} {i!r}\n"
                       for p, c, i in zip(pts.tolist(), colors.tolist(), inten.tolist()))
        body += "3 0 1 2\n3 1 2 3\n" if faces else ""
        data = head + body.encode()
    else:
        bo = "<" if fmt == "binary_little_endian" else ">"
        dt = np.dtype([("p", bo + "f8", 3), ("c", "u1", 3), ("i", bo + "f4")])
        rec = np.empty(n, dt)
        rec["p"], rec["c"], rec["i"] = pts, colors, inten
        face = struct.pack(bo + "Biii", 3, 0, 1, 2) * 2 if faces else b""
        data = head + rec.tobytes() + face
    path.write_bytes(data)
    return path


@pytest.mark.parametrize("fmt", ["ascii", "binary_little_endian", "binary_big_endian"])
def test_ply_formats_with_faces(tmp_path, fmt, o3d):
    pts, fields, colors, _ = _cloud_arrays()
    f = _ply(tmp_path / "m.ply", fmt, pts, colors, fields["intensity"])
    c = read_cloud(f)
    assert c.num_invalid_dropped == 3 and c.num_points == 57
    np.testing.assert_array_equal(c.points, pts[VALID])
    np.testing.assert_array_equal(c.colors, colors[VALID])
    np.testing.assert_array_equal(c.fields["intensity"], fields["intensity"][VALID])
    assert c.fields["intensity"].dtype.byteorder in "=|"  # native order for big-endian files
    finite = pts.copy()
    finite[np.isinf(pts).any(1)] = 0.0  # Open3D's ascii PLY parser refuses "inf"
    ref = o3d.io.read_point_cloud(str(_ply(tmp_path / "v.ply", fmt, finite, colors,
                                           fields["intensity"], faces=False)))
    o = np.asarray(ref.points)
    np.testing.assert_allclose(c.points, o[np.isfinite(o).all(1) & (o != 0).any(1)], atol=1e-12)


# ---------------------------------------------------------------------------------------------
# TXT


def test_paper_txt_round_trip(dataset, tmp_path):
    from simstairs.dataset.store import SimDataset

    lc = SimDataset(dataset)[1].cloud
    rgb = np.random.default_rng(1).integers(0, 256, (lc.num_points, 3)).astype(np.uint8)
    c = read_cloud(write_paper_txt(tmp_path / "c.txt", lc, rgb))
    np.testing.assert_allclose(c.points, lc.points, atol=5e-7)
    np.testing.assert_allclose(c.normals, lc.normals, atol=5e-7)
    np.testing.assert_array_equal(c.labels, lc.label)
    np.testing.assert_array_equal(c.colors, rgb)


def test_plain_txt_columns_and_errors(tmp_path):
    f = tmp_path / "a.txt"
    f.write_text("# X Y Z\n1 2 3\n\n0 0 0\n4,5,6\nnan 1 1\n")
    c = read_cloud(f)
    np.testing.assert_array_equal(c.points, [[1, 2, 3], [4, 5, 6]])
    assert c.num_invalid_dropped == 2 and c.colors is None and c.labels is None
    f.write_text("//X Y Z R G B\n1 2 3 10 20 30\n4 5 6 0 0 255\n")
    np.testing.assert_array_equal(read_cloud(f).colors, [[10, 20, 30], [0, 0, 255]])
    f.write_text("1 2 3 0.5 0.25 1.0\n4 5 6 0.1 0 0\n")  # fractions 0-1
    np.testing.assert_array_equal(read_cloud(f).colors, [[128, 64, 255], [26, 0, 0]])
    cases = {"1 2 3\n4 5 6\n7 8\n": r"a.txt: line 3: 2 columns, expected 3",
             "1 2 3 4\n": r"a.txt: line 1: 4 columns; expected one of 3",
             "1 2 3\n4 x 6\n": r"a.txt: line 2: column 2 \('x'\) is not a number",
             "1 2 3 9 9 9 1.5 0 0 1\n": r"a.txt: line 1: Label 1.5 is not an integer",
             "1 2 3 300 0 0\n": r"a.txt: colour R G B is neither integers 0-255",
             "# nothing\n": r"a.txt: no points"}
    for text, msg in cases.items():
        f.write_text(text)
        with pytest.raises(ReadError, match=msg):
            read_cloud(f)


# ---------------------------------------------------------------------------------------------
# PCD


@pytest.mark.parametrize("data", ["ascii", "binary", "binary_compressed"])
@pytest.mark.parametrize("organized", [False, True])
def test_pcd_round_trip_and_open3d(tmp_path, data, organized, o3d):
    pts, fields, colors, normals = _cloud_arrays()
    f = write_pcd(tmp_path / "a.pcd", pts, fields, data=data, colors=colors, normals=normals,
                  organized_shape=(6, 10) if organized else None)
    c = read_cloud(f)
    assert c.num_invalid_dropped == 3 and c.num_points == 57
    np.testing.assert_array_equal(c.file_index, VALID)
    np.testing.assert_array_equal(c.points, pts[VALID].astype(np.float32))
    np.testing.assert_array_equal(c.normals, normals[VALID])
    np.testing.assert_array_equal(c.colors, colors[VALID])
    np.testing.assert_array_equal(c.labels, fields["label"][VALID])
    for k in ("intensity", "ring", "hist"):
        np.testing.assert_array_equal(c.fields[k], fields[k][VALID])
        assert c.fields[k].dtype == fields[k].dtype
    assert c.fields["hist"].shape == (57, 3)
    assert c.organized_shape == ((6, 10) if organized else None)
    # Open3D reads our files: the same points, colours and normals
    o = o3d.io.read_point_cloud(str(f))
    op = np.asarray(o.points)
    ok = np.isfinite(op).all(1) & (op != 0).any(1)
    np.testing.assert_allclose(op[ok], c.points, atol=1e-6)
    np.testing.assert_allclose(np.asarray(o.colors)[ok] * 255, c.colors, atol=1e-9)
    np.testing.assert_allclose(np.asarray(o.normals)[ok], c.normals, atol=1e-6)


@pytest.mark.parametrize("ascii_, compressed", [(True, False), (False, False), (False, True)])
def test_pcd_written_by_open3d(tmp_path, ascii_, compressed, o3d):
    pts, _, colors, normals = _cloud_arrays(seed=3)
    pts = pts[VALID]
    o = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    o.colors = o3d.utility.Vector3dVector(colors[VALID] / 255.0)
    o.normals = o3d.utility.Vector3dVector(normals[VALID].astype(np.float64))
    f = tmp_path / "o.pcd"
    assert o3d.io.write_point_cloud(str(f), o, write_ascii=ascii_, compressed=compressed)
    c = read_pcd(f)
    np.testing.assert_allclose(c.points, pts, atol=1e-6)
    np.testing.assert_array_equal(c.colors, colors[VALID])
    np.testing.assert_allclose(c.normals, normals[VALID], atol=1e-6)


def test_pcd_ascii_rgb_as_pcl_writes_it(tmp_path):
    # PCL prints a TYPE F rgb as its unsigned integer bits; others print the float itself
    f = tmp_path / "a.pcd"
    bits = (10 << 16) | (20 << 8) | 30
    as_float = np.array([bits], np.uint32).view(np.float32)[0]
    f.write_text("VERSION 0.7\nFIELDS x y z _ rgb\nSIZE 4 4 4 1 4\nTYPE F F F U F\n"
                 "COUNT 1 1 1 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n"
                 f"1 2 3 0 {bits}\n4 5 6 0 {float(as_float)!r}\n")
    c = read_pcd(f)
    np.testing.assert_array_equal(c.colors, [[10, 20, 30], [10, 20, 30]])
    assert c.fields == {}  # the `_` padding field is skipped


def test_lzf_known_stream_and_round_trips():
    # literal run "abc", then a back reference of 3 bytes, 3 back; then an overlapping
    # reference (offset 1, length 9) that repeats the last byte
    stream = bytes([2]) + b"abc" + bytes([1 << 5, 2]) + bytes([(7 << 5), 0, 0])
    assert lzf_decompress(stream, 15) == b"abcabc" + b"c" * 9
    with pytest.raises(ValueError, match="expands to 15 bytes, expected 16"):
        lzf_decompress(stream, 16)
    with pytest.raises(ValueError, match="overflows"):
        lzf_decompress(stream, 10)
    with pytest.raises(ValueError, match="corrupt LZF data"):
        lzf_decompress(bytes([1 << 5, 5]), 10)
    with pytest.raises(ValueError, match="corrupt LZF data"):
        lzf_decompress(bytes([5]) + b"ab", 6)
    rng = np.random.default_rng(0)
    blobs = [b"", b"x", b"ab" * 3000, rng.integers(0, 256, 5000, dtype=np.uint8).tobytes(),
             np.repeat(rng.integers(0, 4, 3000, dtype=np.uint8), 7).tobytes(),
             np.arange(20000, dtype=np.float32).tobytes()]
    for blob in blobs:
        assert lzf_decompress(lzf_compress(blob), len(blob)) == blob
    assert len(lzf_compress(b"ab" * 3000)) < 100  # it really compresses


@settings(max_examples=60, deadline=None)
@given(st.lists(st.sampled_from([b"a", b"b", b"ab", b"\x00" * 5, b"xyz" * 30, b"\xff"]),
                max_size=400))
def test_lzf_round_trip_property(chunks):
    blob = b"".join(chunks)
    assert lzf_decompress(lzf_compress(blob), len(blob)) == blob


# ---------------------------------------------------------------------------------------------
# The real captures


def test_real_anymal_binary_compressed(o3d):
    f = _need(ANYMAL / "06.pcd")
    c = read_cloud(f)
    assert c.num_points == 107772 and c.num_invalid_dropped == 0 and c.organized_shape is None
    o = np.asarray(o3d.io.read_point_cloud(str(f)).points)
    np.testing.assert_allclose(c.points, o, atol=1e-6)
    # pypcd4's decoding agrees with the raw LZF stream
    buf = f.read_bytes()
    start = buf.index(b"DATA binary_compressed\n") + 23
    csize, usize = struct.unpack_from("<II", buf, start)
    assert usize == 107772 * 16
    raw = lzf_decompress(buf[start + 8:start + 8 + csize], usize)
    np.testing.assert_array_equal(np.frombuffer(raw, "<f4", 107772), c.points[:, 0])
    # an elevation map, z up, the stair ascending along +x (README): z spans its risers
    assert 1.0 < np.ptp(c.points[:, 2]) < 2.0 and np.ptp(c.points[:, 0]) > 3.0


def test_real_kinect_binary_organized(o3d):
    f = _need(KINECT / "0001_cloud.pcd")
    c = read_cloud(f)
    assert c.organized_shape == (424, 512)
    assert c.num_invalid_dropped == 109 and c.num_points == 512 * 424 - 109
    o3 = o3d.io.read_point_cloud(str(f))
    o = np.asarray(o3.points)
    ok = (o != 0).any(1) & np.isfinite(o).all(1)
    assert (~ok).sum() == 109
    np.testing.assert_allclose(c.points, o[ok], atol=1e-6)
    np.testing.assert_allclose(c.colors, np.asarray(o3.colors)[ok] * 255, atol=1e-9)
    assert set(np.unique(c.fields["alpha"])) == {255}


def _kabsch(a, b):
    """R, t minimising |R a + t - b| over matched rows of a and b (N, 3)."""
    ca, cb = a.mean(0), b.mean(0)
    u, _, vt = np.linalg.svd((a - ca).T @ (b - cb))
    d = np.diag([1.0, 1.0, np.sign(np.linalg.det(vt.T @ u.T))])
    r = vt.T @ d @ u.T
    return r, cb - r @ ca


def test_real_kinect_depth_png_reproduces_the_cloud():
    f = _need(KINECT / "0001_depth.png")
    # the IMU line of 0001_imu.txt: pitch 26.96 deg (looking down), roll 0.12 deg
    d = read_cloud(f, intr=KINECT_INTR, attitude=(0.12, 26.96))
    c = read_cloud(KINECT / "0001_cloud.pcd")
    assert d.frame == "camera" and d.organized_shape == (424, 512)
    assert d.num_points + d.num_invalid_dropped == 512 * 424 and d.num_points > 150000
    common, ia, ib = np.intersect1d(d.file_index, c.file_index, return_indices=True)
    assert len(common) > 150000
    a, b = d.points[ia], c.points[ib]
    r, t = _kabsch(a, b)
    res = np.linalg.norm(a @ r.T + t - b, axis=1)
    assert res.max() < 1e-3 and np.median(res) < 4e-4  # mm quantisation of the PNG
    assert np.linalg.norm(t) < 1e-3  # a pure rotation: both clouds are centred on the sensor
    # the cloud's frame has +x along gravity: our IMU convention maps up to -x
    np.testing.assert_allclose(r @ d.up, [-1, 0, 0], atol=2e-3)


# ---------------------------------------------------------------------------------------------
# Depth images


def test_attitude_convention():
    np.testing.assert_allclose(attitude_to_up(0, 0), [0, -1, 0], atol=1e-15)
    np.testing.assert_allclose(attitude_to_up(0, 90), [0, 0, -1], atol=1e-15)  # looking down
    np.testing.assert_allclose(attitude_to_up(90, 0), [-1, 0, 0], atol=1e-15)  # right side down
    np.testing.assert_allclose(np.linalg.norm(attitude_to_up(13, -37)), 1.0)
    with pytest.raises(ValueError, match="pitch_deg must be a finite"):
        attitude_to_up(0, float("nan"))


def _synthetic_depth():
    intr = Intrinsics(64, 48, 50.0, 52.0, 31.7, 23.2)
    v, u = np.mgrid[0:48, 0:64]
    z = 1.5 + 0.01 * u + 0.02 * v  # a tilted plane ...
    z[10:20, 30:40] = 0.9  # ... with a box in front
    z[0, :5] = 0  # no return
    return intr, z


def test_depth_png_and_npy_reproduce_a_known_cloud(tmp_path):
    from PIL import Image

    intr, z = _synthetic_depth()
    truth = intr.backproject(z).reshape(-1, 3)
    keep = z.reshape(-1) > 0
    mm = np.round(z * 1000).astype(np.uint16)
    Image.fromarray(mm).save(tmp_path / "d.png")
    np.save(tmp_path / "mm.npy", mm)
    zf = z.astype(np.float32)
    zf[1, 1] = np.nan  # float images mark no return with NaN (or 0, or negative)
    zf[1, 2] = -1.0
    np.save(tmp_path / "m.npy", zf)
    for name, atol, dropped in (("d.png", 5e-4, 5), ("mm.npy", 5e-4, 5), ("m.npy", 1e-6, 7)):
        c = read_cloud(tmp_path / name, intr=intr, up=[0, -1, 0])
        assert c.num_invalid_dropped == dropped and c.frame == "camera"
        sel = keep & np.isin(np.arange(z.size), c.file_index)
        assert sel.sum() == c.num_points
        np.testing.assert_allclose(c.points, truth[sel], atol=atol)
        np.testing.assert_array_equal(c.fields["pixels"][:, 0], c.file_index % 64)
        np.testing.assert_array_equal(c.up, [0, -1, 0])
    # depth_scale_m: the same PNG in units of 0.5 mm gives half the depth
    half = read_depth_image(tmp_path / "d.png", intr, depth_scale_m=0.0005)
    np.testing.assert_allclose(half.points, truth[keep] / 2, atol=3e-4)
    with pytest.raises(ValueError, match="needs intr="):
        read_cloud(tmp_path / "d.png")
    with pytest.raises(ReadError, match=r"d.png: depth image has shape \(48, 64\), intrinsics "
                                        r"expect \(height, width\) = \(64, 48\)"):
        read_cloud(tmp_path / "d.png", intr=Intrinsics(48, 64, 50, 50, 24, 32))
    Image.fromarray((mm // 20).astype(np.uint8)).save(tmp_path / "l.png")
    with pytest.raises(ReadError, match="l.png: not a 16-bit depth image"):
        read_cloud(tmp_path / "l.png", intr=intr)


# ---------------------------------------------------------------------------------------------
# Bad files: every failure names the file


def _truncate(f: Path, keep: int) -> Path:
    f.write_bytes(f.read_bytes()[:keep])
    return f


def test_missing_unknown_and_folders(tmp_path):
    for name in ("no.pcd", "no.ply", "no.txt", "no.npz", "no.png", "no"):
        with pytest.raises(ReadError, match=f"{name}: no such file"):
            read_cloud(tmp_path / name)
    (tmp_path / "a.las").write_bytes(b"LASF")
    with pytest.raises(ReadError, match=r"a.las: unknown suffix '.las'"):
        read_cloud(tmp_path / "a.las")
    (tmp_path / "empty").mkdir()
    with pytest.raises(ReadError, match="empty: no shard"):
        read_cloud(tmp_path / "empty")


def test_truncated_and_corrupt_pcd(tmp_path):
    pts, fields, colors, _ = _cloud_arrays()
    for data in ("ascii", "binary", "binary_compressed"):
        f = write_pcd(tmp_path / f"{data}.pcd", pts, fields, data=data, colors=colors)
        size = f.stat().st_size
        _truncate(f, size - 40)
        with pytest.raises(ReadError, match=f"{data}.pcd: (truncated|line)"):
            read_pcd(f)
    f = write_pcd(tmp_path / "c.pcd", pts, data="binary_compressed")
    raw = bytearray(f.read_bytes())
    start = raw.index(b"DATA binary_compressed\n") + 23
    raw[start + 8] = 0xFF  # the first token becomes a reference before the start
    f.write_bytes(bytes(raw))
    with pytest.raises(ReadError, match="c.pcd: corrupt LZF data"):
        read_pcd(f)
    raw = bytearray(write_pcd(f, pts, data="binary_compressed").read_bytes())
    raw[start + 4:start + 8] = struct.pack("<I", 60 * 12 + 4)
    f.write_bytes(bytes(raw))
    with pytest.raises(ReadError, match="c.pcd: corrupt: uncompressed size 724 bytes, but 60 "
                                        "points of 12 bytes need 720"):
        read_pcd(f)
    good = write_pcd(tmp_path / "g.pcd", pts[:2], data="ascii").read_text()
    bad_headers = {
        "FIELDS x y z": "FIELDS x y",  # counts differ
        "TYPE F F F": "TYPE F F Q",
        "POINTS 2": "POINTS 3",
        "DATA ascii": "DATA zipped",
        "WIDTH 2": "WIDTH two",
        "VERSION 0.7": "VERSION 0.7\nBOGUS 1",
    }
    for old, new in bad_headers.items():
        (tmp_path / "h.pcd").write_text(good.replace(old, new))
        with pytest.raises(ReadError, match="h.pcd: corrupt header"):
            read_pcd(tmp_path / "h.pcd")
    (tmp_path / "h.pcd").write_text(good.split("DATA")[0])
    with pytest.raises(ReadError, match="h.pcd: corrupt header: no DATA line"):
        read_pcd(tmp_path / "h.pcd")
    (tmp_path / "h.pcd").write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(100))
    with pytest.raises(ReadError, match="h.pcd: not a PCD file"):
        read_pcd(tmp_path / "h.pcd")
    (tmp_path / "h.pcd").write_text(good.replace("FIELDS x y z", "FIELDS a b c"))
    with pytest.raises(ReadError, match="h.pcd: no single-valued field 'x'"):
        read_pcd(tmp_path / "h.pcd")
    lines = good.splitlines()
    lines[-1] = lines[-1] + " 7"
    (tmp_path / "h.pcd").write_text("\n".join(lines) + "\n")
    with pytest.raises(ReadError, match=f"h.pcd: line {len(lines)}: 4 values, expected 3"):
        read_pcd(tmp_path / "h.pcd")


def test_truncated_and_corrupt_ply_png_npy_shard(dataset, tmp_path):
    pts, fields, colors, _ = _cloud_arrays()
    for fmt in ("ascii", "binary_little_endian"):
        f = _ply(tmp_path / f"{fmt}.ply", fmt, pts, colors, fields["intensity"], faces=False)
        _truncate(f, f.stat().st_size - 100)
        with pytest.raises(ReadError, match=f"{fmt}.ply: truncated"):
            read_cloud(f)
    f = _ply(tmp_path / "f.ply", "binary_little_endian", pts, colors, fields["intensity"])
    _truncate(f, f.stat().st_size - 3)  # inside the faces: the header promised more
    with pytest.raises(ReadError, match="f.ply: truncated"):
        read_cloud(f)
    good = _ply(tmp_path / "g.ply", "ascii", pts[:3], colors[:3], fields["intensity"][:3]).read_text()
    for old, new, msg in (("format ascii", "format zip", "corrupt header: line 2"),
                          ("property double x", "property quad x", "unknown property type"),
                          ("end_header", "end_hdr", "no end_header"),
                          ("ply\n", "plx\n", "not a PLY file"),
                          ("property double x", "property double q", "vertex has no 'x'")):
        (tmp_path / "h.ply").write_text(good.replace(old, new, 1))
        with pytest.raises(ReadError, match=f"h.ply: .*{msg}"):
            read_cloud(tmp_path / "h.ply")
    intr, z = _synthetic_depth()
    from PIL import Image

    Image.fromarray(np.round(z * 1000).astype(np.uint16)).save(tmp_path / "d.png")
    _truncate(tmp_path / "d.png", 200)
    with pytest.raises(ReadError, match="d.png: unreadable or truncated image"):
        read_cloud(tmp_path / "d.png", intr=intr)
    np.save(tmp_path / "d.npy", z)
    _truncate(tmp_path / "d.npy", 300)
    with pytest.raises(ReadError, match="d.npy: unreadable or truncated"):
        read_cloud(tmp_path / "d.npy", intr=intr)
    shard = tmp_path / "s.npz"
    shard.write_bytes((dataset / "shard-00000.npz").read_bytes()[:5000])
    with pytest.raises(ReadError, match="s.npz: unreadable or truncated"):
        read_cloud(shard)
