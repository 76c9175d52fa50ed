"""Reliability: generation survives dead workers and crashes at a rename, configs are checked
before anything is written, readers refuse garbage, datasets are checked whole."""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys

import numpy as np
import pytest

from simstairs.dataset.generate import FAULT_KILL_ENV, GenerateConfig, run
from simstairs.io_utils import atomic_write_bytes
from simstairs.sensor.config import sensor_preset

TINY = ["n=4", "shard_size=2", "n_points=500", "progress=false"]


def _cfg(out, **kw):
    base = dict(n=8, shard_size=2, n_points=500, out=str(out), progress=False,
                sensor=sensor_preset("d455"))
    base.update(kw)
    return GenerateConfig(**base)


def _digest(folder, names=None):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.glob("shard-*.npz")) if names is None or p.name in names}


def _same_shards(out, ref):
    """`out`'s shards (n=4) equal the first ones of the n=8 reference, byte for byte."""
    got = _digest(out)
    assert len(got) == 2 and got == _digest(ref, got)


def _generate(args, env_extra=None, timeout=120):
    """`simstairs generate ARGS` in its own process group, killed whole (workers included)
    if it runs past `timeout`: a hang fails the test instead of hanging it."""
    env = {**os.environ, "MUJOCO_GL": "egl", **(env_extra or {})}
    p = subprocess.Popen([sys.executable, "-m", "simstairs.cli", "generate", *args], env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True)
    try:
        out, err = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        p.communicate()
        pytest.fail(f"generate {' '.join(args)} still running after {timeout} s (hung)")
    return p.returncode, out, err


@pytest.fixture(scope="module")
def tiny_reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("tiny_ref")
    run(_cfg(out))
    return out


# --- 1. a dead worker -------------------------------------------------------------------------


def test_worker_killed_every_time_ends_the_run_naming_the_shard_and_resume_completes(
        tiny_reference, tmp_path):
    out = tmp_path / "d"
    rc, _, err = _generate(TINY + ["workers=2", f"out={out}"], {FAULT_KILL_ENV: "1"})
    assert rc == 2
    assert "shard-00001.npz (samples 2-3)" in err and "died twice" in err and "resume" in err
    # the other shard is written, the lost one is not, and no temporary file is left
    assert sorted(p.name for p in out.glob("shard-*.npz")) == ["shard-00000.npz"]
    assert not list(out.glob(".*tmp*"))
    # a killed worker's half-written temp file (as an older run left it): a resume removes
    # it and completes
    (out / ".shard-00001.npz.tmp999999").write_bytes(b"PK half")
    res = run(_cfg(out, n=4))
    assert res["shards_skipped"] == 1 and res["samples"] == 4
    assert not list(out.glob(".*tmp*"))
    _same_shards(out, tiny_reference)


def test_worker_killed_once_is_retried_in_a_fresh_worker_same_bytes(tiny_reference, tmp_path):
    out = tmp_path / "d"
    once = tmp_path / "killed-once"
    rc, stdout, err = _generate(TINY + ["workers=2", f"out={out}"],
                                {FAULT_KILL_ENV: f"1:{once}"})
    assert once.exists(), "the fault hook did not fire"
    assert rc == 0, err
    assert "samples: 4" in stdout
    assert not list(out.glob(".*tmp*"))
    _same_shards(out, tiny_reference)


# --- 7. atomic writes: fsync, rename, no half-written file ------------------------------------


def test_atomic_write_fsyncs_file_before_rename_and_folder_after(tmp_path, monkeypatch):
    calls = []
    real_fsync, real_replace = os.fsync, os.replace

    def fsync(fd):
        calls.append(("fsync", os.path.isdir(f"/proc/self/fd/{fd}")
                      if os.path.exists(f"/proc/self/fd/{fd}") else None))
        return real_fsync(fd)

    def replace(a, b):
        calls.append(("replace", None))
        return real_replace(a, b)

    monkeypatch.setattr(os, "fsync", fsync)
    monkeypatch.setattr(os, "replace", replace)
    atomic_write_bytes(tmp_path / "f.bin", b"abc")
    assert [c[0] for c in calls] == ["fsync", "replace", "fsync"]
    if calls[0][1] is not None:  # /proc tells a folder from a file
        assert calls[0][1] is False and calls[2][1] is True
    assert (tmp_path / "f.bin").read_bytes() == b"abc"


@pytest.mark.parametrize("fail_at", ["write", "fsync", "replace"])
def test_atomic_write_crash_leaves_old_file_and_no_temp(tmp_path, monkeypatch, fail_at):
    path = tmp_path / "shard-00000.npz"
    path.write_bytes(b"old complete file")

    def boom(*a, **k):
        raise OSError(28, "No space left on device (injected)")

    if fail_at == "replace":
        monkeypatch.setattr(os, "replace", boom)
    elif fail_at == "fsync":
        monkeypatch.setattr(os, "fsync", boom)
    else:
        import builtins

        real_open = builtins.open

        class Half:
            def __init__(self, f):
                self.f = f

            def __enter__(self):
                return self

            def __exit__(self, *a):
                self.f.close()

            def write(self, data):
                self.f.write(data[: len(data) // 2])
                boom()

            def __getattr__(self, k):
                return getattr(self.f, k)

        monkeypatch.setattr(builtins, "open", lambda p, m="r", *a, **k: Half(real_open(p, m, *a, **k))
                            if "w" in m else real_open(p, m, *a, **k))
    with pytest.raises(OSError, match="injected"):
        atomic_write_bytes(path, b"new bytes " * 1000)
    monkeypatch.undo()
    assert path.read_bytes() == b"old complete file"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["shard-00000.npz"]


def test_generate_crash_at_a_shard_rename_leaves_no_complete_looking_shard(
        tiny_reference, tmp_path, monkeypatch):
    import simstairs.io_utils as iu

    out = tmp_path / "d"
    real = os.replace
    n = {"renames": 0}

    def replace(a, b):
        if str(b).endswith("shard-00002.npz"):
            raise OSError(5, "Input/output error (injected at the rename)")
        n["renames"] += 1
        return real(a, b)

    monkeypatch.setattr(iu.os, "replace", replace)
    with pytest.raises(OSError, match="injected"):
        run(_cfg(out))
    monkeypatch.undo()
    names = sorted(p.name for p in out.iterdir())
    assert names == ["dataset.yaml", "shard-00000.npz", "shard-00001.npz"]
    res = run(_cfg(out))
    assert res["shards_skipped"] == 2
    assert _digest(out) == _digest(tiny_reference)


# --- 5. validation before side effects --------------------------------------------------------


def test_rejected_config_leaves_nothing_behind(tmp_path):
    from simstairs.cli import main
    from simstairs.dataset.generate import GenerationError

    out = tmp_path / "new"
    with pytest.raises(ValueError, match=r"open_riser_prob is a probability and must be in \[0, 1\], got 2"):
        run(_cfg(out, stairs=_ranges(open_riser_prob=2.0)))
    assert not out.exists()
    assert main(["generate", f"out={out}", "n=1", "stairs.open_riser_prob=2"]) == 2
    assert not out.exists()
    with pytest.raises(ValueError, match="n_points=500000 is more than the 848x480"):
        run(_cfg(out, n_points=500000))
    assert not out.exists()
    # a failure found only while generating: the folder it made is removed again, so a
    # corrected config can use it
    from simstairs.sensor.viewpoint import ViewpointConfig

    bad_view = ViewpointConfig(min_tread_pixels=10**7, max_tries=1)
    with pytest.raises(GenerationError, match="viewpoint.min_tread_pixels"):
        run(_cfg(out, n=1, viewpoint=bad_view, max_scene_tries=1))
    assert not out.exists()
    assert run(_cfg(out, n=2))["samples"] == 2


def _ranges(**kw):
    from procgen.spec import StairRanges

    return StairRanges(**kw)


def test_resume_refusal_names_the_differing_key(tmp_path):
    out = tmp_path / "d"
    run(_cfg(out, n=2))
    with pytest.raises(ValueError, match=r"differs in n_points: 500 -> 400"):
        run(_cfg(out, n=2, n_points=400))
    with pytest.raises(ValueError, match=r"stairs\.clutter_prob: 0\.5 -> 0\.25"):
        run(_cfg(out, n=2, stairs=_ranges(clutter_prob=0.25)))
    assert run(_cfg(out, n=2, workers=2))["shards_skipped"] == 1  # workers may change


def test_scene_rejected_config_creates_no_folder(tmp_path):
    from simstairs.apps.scene import run as scene
    from simstairs.config import SceneConfig

    for cfg, msg in ((SceneConfig(out=str(tmp_path / "a"), mesh_formats=["stl"]), "unknown format 'stl'"),
                     (SceneConfig(out=str(tmp_path / "a"), stairs=_ranges(clutter_prob=-1.0)),
                      "clutter_prob is a probability")):
        with pytest.raises(ValueError, match=msg):
            scene(cfg)
        assert not (tmp_path / "a").exists()


# --- 2. readers never read garbage ------------------------------------------------------------


def _pcd_header(n, data):
    return (f"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH {n}\n"
            f"HEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA {data}\n").encode()


def test_pcd_binary_header_over_ascii_body_is_an_error(tmp_path):
    from simstairs.dataset.readers import ReadError, read_cloud

    rng = np.random.default_rng(0)
    pts = rng.uniform(-2, 2, (2000, 3)) + [0, 0, 3]
    body = "".join(f"{x:.6f} {y:.6f} {z:.6f}\n" for x, y, z in pts).encode()
    f = tmp_path / "mislabelled.pcd"
    f.write_bytes(_pcd_header(2000, "binary") + body)
    with pytest.raises(ReadError, match=r"mislabelled.pcd: corrupt: DATA binary body has \d+ "
                                        r"bytes, but the header's 2000 points of 12 bytes .* need "
                                        r"24000.*the body is ascii text"):
        read_cloud(f)
    # the same body under the right line reads
    f.write_bytes(_pcd_header(2000, "ascii") + body)
    np.testing.assert_allclose(read_cloud(f).points, pts, atol=1e-6)
    # zero padding past a binary body (up to a page) is a note, not an error
    f.write_bytes(_pcd_header(2000, "binary") + pts.astype("<f4").tobytes() + bytes(100))
    c = read_cloud(f)
    assert c.num_points == 2000 and "100 zero bytes of padding" in c.notes[0]
    f.write_bytes(_pcd_header(2000, "binary") + pts.astype("<f4").tobytes() + b"junk" * 10)
    with pytest.raises(ReadError, match="40 bytes too many, and not zero padding"):
        read_cloud(f)


def test_implausible_values_are_an_error_naming_the_file(tmp_path):
    from simstairs.dataset.pcd import write_pcd
    from simstairs.dataset.readers import ReadError, read_cloud

    rng = np.random.default_rng(1)
    tiny = rng.uniform(1, 2, (500, 3)) * 1e-30  # as bytes of another type read as float32
    f = write_pcd(tmp_path / "tiny.pcd", tiny, data="binary")
    with pytest.raises(ReadError, match=r"tiny.pcd: implausible coordinates: every \|value\| of "
                                        r"the 500 points is below 1e-20"):
        read_cloud(f)
    huge = rng.uniform(-2, 2, (500, 3))
    huge[17] = [3e7, 0, 1]
    f = write_pcd(tmp_path / "huge.pcd", huge, data="binary_compressed")
    with pytest.raises(ReadError, match=r"huge.pcd: implausible coordinates: \|value\| up to 3e\+07 "
                                        r"\(point 17"):
        read_cloud(f)
    (tmp_path / "huge.txt").write_text("1 2 3\n4 5 2e6\n")
    with pytest.raises(ReadError, match="huge.txt: implausible coordinates"):
        read_cloud(tmp_path / "huge.txt")


def test_ascii_ply_with_more_vertex_lines_than_its_header_is_an_error(tmp_path):
    from simstairs.dataset.readers import ReadError, read_cloud

    head = ("ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
            "property float z\nend_header\n")
    f = tmp_path / "extra.ply"
    f.write_text(head + "1 2 3\n4 5 6\n")
    np.testing.assert_array_equal(read_cloud(f).points, [[1, 2, 3], [4, 5, 6]])
    f.write_text(head + "1 2 3\n4 5 6\n7 8 9\n1 1 1\n")
    with pytest.raises(ReadError, match=r"extra.ply: corrupt: 4 data lines, but the header "
                                        r"declares 2 \(vertex 2\): line 10 and the 1 after it"):
        read_cloud(f)
    f.write_text(head + "1 2 3\n4 x 6\n")
    with pytest.raises(ReadError, match=r"extra.ply: line 9: property 'y': unreadable"):
        read_cloud(f)
    binary = head.replace("ascii", "binary_little_endian").encode()
    f.write_bytes(binary + np.arange(6, dtype="<f4").tobytes() + np.ones(300, "<f4").tobytes())
    with pytest.raises(ReadError, match="extra.ply: corrupt: 1200 bytes after the last element"):
        read_cloud(f)
