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
from simstairs.io.files import atomic_write_bytes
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
    import simstairs.io.files as iu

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
    from simstairs.procgen.spec import StairRanges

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
    from simstairs.io import ReadError, read_cloud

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
    from simstairs.io.pcd import write_pcd
    from simstairs.io import ReadError, read_cloud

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
    from simstairs.io import ReadError, read_cloud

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


# --- 4. datasets are checked whole ------------------------------------------------------------


def _copy(src, dst):
    import shutil

    shutil.copytree(src, dst)
    return dst


def test_gapped_dataset_is_an_error_naming_the_shard_unless_allow_partial(tiny_reference, tmp_path):
    from simstairs.apps.view import ViewConfig, run as view
    from simstairs.dataset.format import ShardError
    from simstairs.dataset.store import SimDataset
    from simstairs.eval.evaluate import EvalConfig, run as evaluate

    d = _copy(tiny_reference, tmp_path / "gap")
    (d / "shard-00002.npz").unlink()
    msg = r"incomplete dataset: .*1 of 4 shards missing: shard-00002.npz \(samples 4-5\).*allow_partial=true"
    with pytest.raises(ShardError, match=msg):
        SimDataset(d)
    with pytest.raises(ShardError, match=msg):  # eval reads through SimDataset
        evaluate(EvalConfig(dataset=[str(d)], out=str(tmp_path / "ev"), progress=False))
    with pytest.raises(ShardError, match=msg):
        view(ViewConfig(path=str(d), index=6, out=str(tmp_path / "v.png")))
    ds = SimDataset(d, allow_partial=True)
    assert len(ds) == 6 and "shard-00002.npz" in ds.notes[0]
    # index= is the manifest index: sample 6, not the 6th sample present (8)
    assert ds.by_index(6).meta["index"] == 6 and ds[4].meta["index"] == 6
    with pytest.raises(IndexError, match=r"index=4 is not in the folder \(in shard-00002.npz"):
        ds.by_index(4)
    res = view(ViewConfig(path=str(d), index=6, out=str(tmp_path / "v.png"), allow_partial=True))
    assert res["png"].is_file() and "shard-00002.npz" in res["note"]


def test_interrupted_dataset_without_manifest_is_an_error(tiny_reference, tmp_path):
    from simstairs.dataset.format import ShardError
    from simstairs.dataset.store import SimDataset
    from simstairs.nn.train import DataConfig, SourceConfig, load_data

    d = _copy(tiny_reference, tmp_path / "cut")
    (d / "manifest.csv").unlink()
    (d / "shard-00003.npz").unlink()
    with pytest.raises(ShardError, match=r"shard-00003.npz \(samples 6-7\).*no manifest.csv"):
        SimDataset(d)
    with pytest.raises(ValueError, match=r"data.sources\[0\]: incomplete dataset"):
        load_data(DataConfig(sources=[SourceConfig(str(d))], val_fraction=0.0), seed=0)
    tr, _ = load_data(DataConfig(sources=[SourceConfig(str(d), allow_partial=True)],
                                 val_fraction=0.0), seed=0)
    assert len(tr[0]) == 6
    ds = SimDataset(d, allow_partial=True)
    assert ds.by_index(5).meta["index"] == 5
    # predict input=FOLDER index=k reads sample k when its shard is there
    from simstairs.io import read_cloud

    c = read_cloud(d, index=5)
    assert c.sample.meta["index"] == 5 and "no manifest.csv" in " ".join(c.notes)
    with pytest.raises(IndexError, match="index=7 is not in the folder"):
        read_cloud(d, index=7)


# --- 3. units ---------------------------------------------------------------------------------


def test_cloud_in_millimetres_is_refused_with_a_hint_and_scale_fixes_it(tiny_reference, tmp_path):
    from simstairs.apps.label import LabelConfig, run as label
    from simstairs.apps.predict import PredictConfig, run as predict
    from simstairs.apps.realism import RealismConfig, run as realism
    from simstairs.io.txt import write_txt_arrays
    from simstairs.io.pcd import write_pcd
    from simstairs.dataset.store import SimDataset

    ds = SimDataset(tiny_reference)
    i = next(k for k in range(len(ds)) if ds[k].cloud.num_visible_treads >= 2)
    c = ds[i].cloud
    mm = write_txt_arrays(tmp_path / "mm.txt", c.points * 1000, c.label, c.normals)
    hint = r"mm.txt: implausible for metres: median range \d+ m.*set scale=0.001"
    out = tmp_path / "m.json"
    with pytest.raises(ValueError, match=hint):
        predict(PredictConfig(input=str(mm), segmenter="oracle", up=c.up_cam.tolist(), out=str(out)))
    assert not out.exists()
    res = predict(PredictConfig(input=str(mm), segmenter="oracle", up=c.up_cam.tolist(),
                                out=str(out), scale=0.001, cam_height_m=0.0))
    m = predict(PredictConfig(input=str(write_txt_arrays(tmp_path / "m.txt", c.points, c.label,
                                                         c.normals)),
                              segmenter="oracle", up=c.up_cam.tolist(), out=str(tmp_path / "r.json")))
    assert res["step_height_m"] == pytest.approx(m["step_height_m"], abs=1e-3)
    with pytest.raises(ValueError, match=hint):
        label(LabelConfig(input=str(mm), out=str(tmp_path / "lab"), up=c.up_cam.tolist()))
    assert not (tmp_path / "lab").exists()
    pcd = write_pcd(tmp_path / "mm.pcd", c.points * 1000, data="binary")
    with pytest.raises(ValueError, match=r"mm.pcd: implausible for metres.*scale=0.001"):
        realism(RealismConfig(real=str(pcd), up=c.up_cam.tolist(), attitude=None,
                              fx=None, fy=None, cx=None, cy=None, width=None, height=None,
                              sim=str(tiny_reference), out=str(tmp_path / "re")))
    with pytest.raises(ValueError, match="scale must be a positive number"):
        predict(PredictConfig(input=str(mm), scale=-1.0, out=str(out)))


# --- 5. validation before side effects, clear messages ----------------------------------------


def test_predict_checks_out_png_and_max_points_before_computing(tiny_reference, tmp_path, monkeypatch):
    import simstairs.apps.predict as pr

    calls = []
    monkeypatch.setattr(pr, "predict_cloud", lambda *a, **k: calls.append(1) or (_ for _ in ()).throw(
        AssertionError("computed before the checks")))
    base = dict(input=str(tiny_reference), segmenter="oracle")
    folder = tmp_path / "existing"
    folder.mkdir()
    with pytest.raises(ValueError, match=r"out='.*existing' is a folder; give a file name"):
        pr.run(pr.PredictConfig(**base, out=str(folder)))
    assert list(folder.iterdir()) == [] and not list(tmp_path.glob(".*tmp*"))
    blocker = tmp_path / "afile"
    blocker.write_text("x")
    with pytest.raises(ValueError, match=r"png='.*afile/m.png' cannot be written: '.*afile' is a file"):
        pr.run(pr.PredictConfig(**base, out=str(tmp_path / "m.json"), png=str(blocker / "m.png")))
    assert not (tmp_path / "m.json").exists()
    with pytest.raises(ValueError, match=r"max_points must be an integer >= 0 \(0 = every point\), got -5"):
        pr.run(pr.PredictConfig(**base, out=str(tmp_path / "m.json"), max_points=-5))
    assert calls == []


def test_predict_empty_and_all_nan_clouds_name_the_file_and_the_count(tmp_path):
    from simstairs.apps.predict import PredictConfig, run as predict
    from simstairs.io.pcd import write_pcd

    f = write_pcd(tmp_path / "nan.pcd", np.full((100, 3), np.nan), data="binary")
    with pytest.raises(ValueError, match=r"nan.pcd: no valid points: all 100 of its points were "
                                         r"dropped \(xyz all zero, NaN or inf\)"):
        predict(PredictConfig(input=str(f), out=str(tmp_path / "m.json")))
    f = write_pcd(tmp_path / "empty.pcd", np.zeros((0, 3)), data="ascii")
    with pytest.raises(ValueError, match=r"empty.pcd: no points"):
        predict(PredictConfig(input=str(f), out=str(tmp_path / "m.json")))


def test_checkpoint_with_a_segmenter_that_has_none_gives_a_note(tiny_reference, tmp_path):
    import json

    from simstairs.apps.predict import PredictConfig, run as predict

    res = predict(PredictConfig(input=str(tiny_reference), segmenter="oracle",
                                checkpoint="net.pt", out=str(tmp_path / "m.json")))
    assert "checkpoint='net.pt' is not used: segmenter='oracle'" in res["note"]
    assert "is not used" in json.loads((tmp_path / "m.json").read_text())["input"]["notes"][0]
    # label says so too, in its JSON
    from simstairs.apps.label import LabelConfig, run as label

    paths = label(LabelConfig(input=str(tiny_reference), segmenter="oracle", checkpoint="net.pt",
                              out=str(tmp_path / "lab")))
    notes = json.loads(open(paths["json"]).read())["input"]["notes"]
    assert any("checkpoint='net.pt' is not used" in n for n in notes)


def test_unknown_key_is_named_with_the_valid_keys_not_a_plus_suggestion(tmp_path):
    from simstairs.cli import compose, main
    from simstairs.config import ConfigError

    with pytest.raises(ConfigError, match=r"unknown key 'foo' .*valid keys: .*max_points") as e:
        compose("predict", ["foo=1"])
    assert "+foo" not in str(e.value)
    with pytest.raises(ConfigError, match=r"unknown key 'stairs.bogus'.*valid keys under stairs: "
                                          r".*open_riser_prob"):
        compose("generate", ["stairs.bogus=1"])
    # a schema key that the YAML preset does not list can be set
    assert compose("predict", ["scale=0.001"]).scale == 0.001
    assert compose("view", ["allow_partial=true"]).allow_partial is True
    assert main(["predict", "foo=1"]) == 2


def test_depth_image_from_the_cli(tmp_path):
    from PIL import Image

    from simstairs.apps.predict import PredictConfig, run as predict
    from simstairs.cli import compose

    h, w = 48, 64
    v = np.arange(h)[:, None].repeat(w, 1)
    z = 1.0 + 0.02 * v  # a floor seen at an angle, metres
    png = tmp_path / "d.png"
    Image.fromarray(np.round(z * 1000).astype(np.uint16)).save(png)
    with pytest.raises(ValueError, match=r"input='.*d.png': a depth image needs intrinsics: set "
                                         r"fx, fy, cx, cy .*camera="):
        predict(PredictConfig(input=str(png), out=str(tmp_path / "m.json")))
    cfg = compose("predict", [f"input={png}", "fx=50", "fy=50", "cx=31.5", "cy=23.5",
                              f"out={tmp_path / 'm.json'}", "segmenter=baseline"])
    predict(cfg)
    import json

    d = json.loads((tmp_path / "m.json").read_text())
    assert d["input"]["frame"] == "camera" and d["input"]["num_points_file"] == h * w
    np.save(tmp_path / "d.npy", z)
    cfg = compose("predict", [f"input={tmp_path / 'd.npy'}", "camera=d455",
                              f"out={tmp_path / 'n.json'}"])
    with pytest.raises(ValueError, match=r"d.npy: depth image has shape \(48, 64\), intrinsics "
                                         r"expect"):
        predict(cfg)


# --- 6. timings -------------------------------------------------------------------------------


def test_one_off_costs_are_setup_not_segment(tiny_reference, tmp_path, monkeypatch):
    import json
    import time

    import simstairs.apps.predict as pr

    monkeypatch.setattr(pr, "_warm_up", lambda *a, **k: time.sleep(0.3))
    pr.run(pr.PredictConfig(input=str(tiny_reference), segmenter="oracle", out=str(tmp_path / "m.json")))
    t = json.loads((tmp_path / "m.json").read_text())["timing_s"]
    assert t["setup"] >= 0.3 and t["segment"] < 0.1 and "read" in t


@pytest.mark.requires_open3d
def test_warm_up_imports_open3d_for_the_baseline_normals():
    import sys

    import simstairs.apps.predict as pr
    from simstairs.baselines import BaselineConfig

    pr._warm_up("baseline", None, BaselineConfig(), None)
    assert "open3d" in sys.modules  # the baseline's normals import it on first use
