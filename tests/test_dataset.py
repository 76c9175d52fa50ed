"""Dataset generation: determinism, resume, atomic shards, formats, bad inputs."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from simstairs.cli import compose, main
from simstairs.config import ConfigError
from simstairs.dataset.format import ShardError, read_shard
from simstairs.dataset.generate import GenerateConfig, GenerationError, run
from simstairs.dataset.store import SimDataset
from simstairs.io.ply import write_ply
from simstairs.io.txt import write_paper_txt
from simstairs.sensor.config import sensor_preset


def _cfg(out, **kw):
    base = dict(n=6, shard_size=2, n_points=2000, out=str(out), progress=False,
                sensor=sensor_preset("d455"))
    base.update(kw)
    return GenerateConfig(**base)


def _digest(folder):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.glob("shard-*.npz"))}


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("ref")
    run(_cfg(out))
    return out


def test_same_seed_same_bytes_any_worker_count(reference, tmp_path):
    run(_cfg(tmp_path / "w2", workers=2))
    assert _digest(reference) == _digest(tmp_path / "w2")
    assert (reference / "manifest.csv").read_bytes() == (tmp_path / "w2" / "manifest.csv").read_bytes()
    run(_cfg(tmp_path / "s1", seed=1))
    assert _digest(tmp_path / "s1") != _digest(reference)


def test_resume_skips_complete_shards_and_redoes_broken_ones(reference, tmp_path):
    out = tmp_path / "r"
    run(_cfg(out))
    # a killed run: one shard never renamed (temporary file left), one truncated, one missing
    (out / "shard-00001.npz").rename(out / ".shard-00001.npz.tmp123")
    data = (out / "shard-00002.npz").read_bytes()
    (out / "shard-00002.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(ShardError, match="shard-00002.npz: unreadable or truncated"):
        read_shard(out / "shard-00002.npz")
    res = run(_cfg(out))
    assert res["shards_skipped"] == 1 and res["samples"] == 6
    assert _digest(out) == _digest(reference)
    with pytest.raises(ValueError, match="another config"):
        run(_cfg(out, n_points=1000))


def test_dataset_contents_manifest_and_config(reference):
    ds = SimDataset(reference)
    assert len(ds) == 6
    s = ds[5]
    c = s.cloud
    assert c.points.shape == (2000, 3) and c.points.dtype == np.float32
    assert c.cls.shape == c.step.shape == (2000,) and c.normals.shape == (2000, 3)
    assert c.depth_mm.shape == (480, 848) and c.truth.frame == "camera"
    assert s.meta["index"] == 5 and "spec" in s.meta and "viewpoint" in s.meta
    assert c.num_visible_treads >= 1
    # the paper's label: step on treads only
    assert set(np.unique(c.label[c.cls != 2])) <= {0}
    rows = (reference / "manifest.csv").read_text().splitlines()
    assert len(rows) == 7 and rows[0].startswith("index,shard,seed,kind")
    yaml = (reference / "dataset.yaml").read_text()
    assert "versions:" in yaml and "mujoco" in yaml and "n_points: 2000" in yaml
    with pytest.raises(IndexError, match="index=6"):
        ds[6]


def test_ply_and_paper_txt_round_trip(reference, tmp_path, o3d):
    c = SimDataset(reference)[0].cloud
    ply = write_ply(tmp_path / "c.ply", c)
    pcd = o3d.io.read_point_cloud(str(ply))
    np.testing.assert_allclose(np.asarray(pcd.points), c.points, atol=1e-6)
    np.testing.assert_allclose(np.asarray(pcd.normals), c.normals, atol=1e-6)
    header = ply.read_bytes().split(b"end_header\n")[0].decode()
    for field in ("label", "cls", "step", "nx"):
        assert f" {field}\n" in header + "\n"
    body = ply.read_bytes().split(b"end_header\n")[1]
    dt = np.dtype([("xyz", "<f4", 3), ("n", "<f4", 3), ("label", "<i2"), ("cls", "u1"), ("step", "<i2")])
    rec = np.frombuffer(body, dt)
    np.testing.assert_array_equal(rec["label"], c.label)
    np.testing.assert_array_equal(rec["cls"], c.cls)
    txt = write_paper_txt(tmp_path / "c.txt", c)
    t = np.loadtxt(txt)
    assert t.shape == (2000, 10)
    np.testing.assert_allclose(t[:, :3], c.points, atol=1e-6)
    np.testing.assert_array_equal(t[:, 6].astype(int), c.label)
    np.testing.assert_allclose(t[:, 7:], c.normals, atol=1e-6)


def test_bad_inputs(tmp_path, capsys):
    with pytest.raises(ConfigError, match="nosuchkey"):
        compose("generate", ["nosuchkey=3"])
    with pytest.raises(ConfigError, match="bogus"):
        compose("generate", ["+sensor.noise.bogus=1"])
    f = tmp_path / "file"
    f.write_text("")
    with pytest.raises(ValueError, match="out=.*not a writable folder"):
        run(_cfg(f / "sub"))
    with pytest.raises(ValueError, match="n_points=500000 is more than the 848x480"):
        run(_cfg(tmp_path / "big", n=1, n_points=500000))
    with pytest.raises(GenerationError, match="kept n_points=400000 valid pixels"):
        run(_cfg(tmp_path / "big", n=1, n_points=400000))
    with pytest.raises(ValueError, match="backend must be one of"):
        run(_cfg(tmp_path / "b", backend="vulkan"))
    assert main(["generate", f"out={f}/x", "n=1"]) == 2
    assert "not a writable folder" in capsys.readouterr().err


def test_cli_generate_and_view(tmp_path):
    out = tmp_path / "d"
    assert main(["generate", "n=2", "shard_size=2", "n_points=3000", f"out={out}",
                 "sensor=d455_harsh", "stairs=industrial_open", "progress=false"]) == 0
    png = tmp_path / "v.png"
    assert main(["view", f"path={out}", "index=1", f"out={png}"]) == 0
    from PIL import Image

    img = np.asarray(Image.open(png))
    assert img.shape[0] > 300 and img.std() > 10
    s = SimDataset(out)[1]
    assert s.meta["spec"]["open_risers"] is True


def test_ray_executor_matches_local_pool(reference, tmp_path):
    pytest.importorskip("ray", reason="Ray is the optional extra simstairs[ray]")
    out = tmp_path / "ray"
    res = run(_cfg(out, executor="ray", workers=2))
    assert res["samples"] == 6
    assert _digest(out) == _digest(reference)
    assert (out / "manifest.csv").read_bytes() == (reference / "manifest.csv").read_bytes()
    with pytest.raises(ValueError, match="executor must be one of"):
        run(_cfg(tmp_path / "x", executor="dask"))


def test_views_only_count_treads_inside_the_sensor_range():
    """Seed 101 sample 378 once failed a 2000-cloud run ('larger than the 0 valid pixels'):
    its view stood 0.1-0.3 m from a riser, whose tread pixels the D455 cannot measure (min
    range 0.4 m). The view check now counts tread pixels inside the sensor's range only."""
    from simstairs.dataset.generate import SampleMaker
    from simstairs.sensor.cloud import ahead_tread_pixels
    from simstairs.sensor.viewpoint import Viewpoint

    cfg = GenerateConfig(seed=101, out="unused", progress=False)
    maker = SampleMaker(cfg)
    s = maker.make(378)
    assert len(s.cloud.points) == cfg.n_points
    _, sm, _ = maker._cur
    d = s.meta["viewpoint"]
    vp = Viewpoint(np.array(d["T_world_cam"]), d["approach"], d["stand_k"], d["on_stair"],
                   d["height_m"], 0.0, 0.0, 0.0, d["distance_m"])
    out = maker._renderer.render(vp.T_world_cam)
    noise = cfg.sensor.noise
    inside = ahead_tread_pixels(out, sm, vp, (noise.min_range_m, noise.max_range_m))
    assert inside >= cfg.viewpoint.min_tread_pixels
    total = ahead_tread_pixels(out, sm, vp)
    near = ahead_tread_pixels(out, sm, vp, (0.0, np.nextafter(noise.min_range_m, 0)))
    far = ahead_tread_pixels(out, sm, vp, (np.nextafter(noise.max_range_m, 99), np.inf))
    assert near + inside + far == total
    maker.close()


def test_mixed_sensor_draws_a_camera_per_frame(tmp_path):
    out = tmp_path / "mixed"
    run(_cfg(out, n=6, shard_size=6, seed=3, sensor=sensor_preset("mixed")))
    ds = SimDataset(out)
    seen = set()
    for s in ds:
        c = s.cloud
        preset = s.meta["sensor_preset"]
        cam = sensor_preset(preset).camera
        seen.add(preset)
        assert s.meta["sensor"] == cam.name and c.intr.width == cam.width
        assert c.depth_mm.shape == (cam.height, cam.width)  # one member per image size
        # the mounting jitter is in the stored pose: its up agrees with the stored pitch
        pitch = np.degrees(np.arcsin(np.clip(-c.up_cam[2], -1, 1)))
        assert abs(pitch - s.meta["viewpoint"]["pitch_deg"]) < 0.5
    assert len(seen) >= 2
    run(_cfg(tmp_path / "again", n=6, shard_size=6, seed=3, sensor=sensor_preset("mixed")))
    assert _digest(out) == _digest(tmp_path / "again")


def test_a_kind_mapping_is_the_given_one_in_every_worker(tmp_path):
    """`stairs.kind_weights={u_turn: 1.0}` draws u-turns only: the workers rebuild the
    config from its YAML, and a merge into the defaults had added the default kinds back
    (a spiral-only set came out 60 % other kinds)."""
    from simstairs.config import to_schema
    from simstairs.procgen.spec import StairRanges

    cfg = _cfg(tmp_path / "u", n=4, stairs=StairRanges(kind_weights={"u_turn": 1.0}))
    run(cfg)
    ds = SimDataset(tmp_path / "u")
    assert {ds[i].meta["spec"]["kind"] for i in range(len(ds))} == {"u_turn"}
    got = to_schema(GenerateConfig, {"stairs": {"kind_weights": {"spiral": 1}}})
    assert got.stairs.kind_weights == {"spiral": 1.0}
    assert to_schema(GenerateConfig, {}).stairs.kind_weights == StairRanges().kind_weights
