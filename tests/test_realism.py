"""Sim-to-real statistics (simstairs.sim2real.stats, .report) and noise calibration
(simstairs.sim2real.calibrate)."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from simstairs.io import ReadError, attitude_to_up
from simstairs.sim2real import (CalibrateConfig, CaptureConfig, StatsConfig, calibrate,
                                cloud_stats, compare, depth_stats, load_capture, merge_stats,
                                write_preset)
from simstairs.sensor.camera import CameraConfig, Intrinsics
from simstairs.sensor.config import SensorConfig, sensor_config, sensor_preset
from simstairs.sensor.noise import NoiseConfig, apply_noise

REALDATA = Path(__file__).resolve().parents[1].parent / "shared" / "realdata"
KINECT = REALDATA / "shiaoming-stair-perception" / "0001_depth.png"
ROOT = Path(__file__).resolve().parents[1]


def _floor(intr: Intrinsics, up: np.ndarray, height: float, zmax: float = 8.0) -> np.ndarray:
    """Clean z-depth of an infinite floor `height` below the camera."""
    den = intr.pixel_rays().reshape(-1, 3) @ up
    z = np.where(den < -1e-6, -height / np.minimum(den, -1e-6), 0.0).reshape(intr.shape)
    z[z > zmax] = 0.0
    return z.astype(np.float32)


def _only_noise(sigma_d: float) -> NoiseConfig:
    return NoiseConfig(sigma_d_px_range=(sigma_d, sigma_d), undulation_px=0.0, subpixel_px=0.0,
                       depth_unit_m=0.0, min_range_m=0.1, max_range_m=20.0,
                       max_disparity_px=math.inf, stereo_shadow=False, left_band=False,
                       flying_pixels_prob=0.0, dropout_fraction=0.0, material_dropout={})


def test_stats_recover_known_depth_noise():
    intr = Intrinsics(320, 240, 250.0, 250.0, 159.5, 119.5)
    up = attitude_to_up(0.0, 35.0)
    B, sd = 0.1, 0.15
    nd = apply_noise(_floor(intr, up, 0.8), intr, B, _only_noise(sd), np.random.default_rng(1))
    s = depth_stats(nd.depth_m, intr, up=up, rng=np.random.default_rng(0))
    assert json.dumps(s)  # JSON-ready (no NaN, no arrays)
    edges = np.array(s["range_bins_m"])
    z = nd.depth_m[nd.depth_m > 0].astype(float)
    b = np.searchsorted(edges, z, side="right") - 1
    checked = 0
    for i in range(len(edges) - 1):
        sel = b == i
        if sel.sum() < 1000 or edges[i + 1] > 3.5:
            continue
        # sigma_z = z^2 sigma_d / (f B), RMS over the bin's pixels
        expect = math.sqrt(np.mean((z[sel] ** 2 * sd / (intr.fx * B)) ** 2))
        plane, local = s["plane_noise_m"][i], s["organized"]["local_noise_m"][i]
        assert plane == pytest.approx(expect, rel=0.15), (edges[i], plane, expect)
        assert local == pytest.approx(expect, rel=0.15), (edges[i], local, expect)
        checked += 1
    assert checked >= 5
    o = s["organized"]
    assert o["hole_fraction"] < 0.005 and o["flying_fraction"] < 0.005
    assert len(s["planes"]) == 1 and s["planes"][0]["tilt_deg"] < 1.0
    # a frame compared with itself is a perfect match; merging two halves adds the counts
    d = compare(s, s)
    assert d["score"] == pytest.approx(0.0, abs=1e-12)
    m = merge_stats([s, s])
    assert m["plane_count"] == [2 * c for c in s["plane_count"]]
    assert m["plane_noise_m"] == pytest.approx(s["plane_noise_m"])


def test_stats_see_dropout_and_flying_pixels():
    intr = Intrinsics(320, 240, 250.0, 250.0, 159.5, 119.5)
    up = attitude_to_up(0.0, 35.0)
    z = _floor(intr, up, 0.8)
    z[60:180, 100:200] = np.where(z[60:180, 100:200] > 0, 1.2, 0)  # a box face in front
    nc = replace(_only_noise(0.08), dropout_fraction=0.05, dropout_blob_scale_px=3.0,
                 flying_pixels_prob=0.5)
    nd = apply_noise(z, intr, 0.1, nc, np.random.default_rng(2))
    s = depth_stats(nd.depth_m, intr, up=up, rng=np.random.default_rng(0))
    o = s["organized"]
    assert o["hole_fraction"] == pytest.approx(0.05, rel=0.3)
    assert o["flying_px"] > 50 and o["edge_px"] > o["flying_px"]
    clean = depth_stats(z, intr, up=up, rng=np.random.default_rng(0))
    assert clean["organized"]["hole_fraction"] < 0.001
    assert clean["organized"]["flying_px"] == 0


def _toy_camera() -> CameraConfig:
    f = 160 / math.tan(math.radians(35))
    return CameraConfig(name="toy", width=320, height=240, hfov_deg=70.0,
                        vfov_deg=2 * math.degrees(math.atan(120 / f)), baseline_m=0.1,
                        min_range_m=0.3, max_range_m=5.0)


def _capture(tmp_path, noise, cam, seed=5):
    """A simulated 'real' depth PNG of a staircase, its intrinsics and up."""
    from PIL import Image

    from simstairs.procgen.spec import StairRanges
    from simstairs.dataset.generate import GenerateConfig, SampleMaker
    from simstairs.sensor.viewpoint import ViewpointConfig

    vp = ViewpointConfig(approach_weights={"ascending": 1.0}, height_m=[0.7, 0.7],
                         pitch_deg=[30, 30], aim=False, roll_deg=[0, 0], yaw_deg=[0, 0],
                         distance_m=[0.8, 0.8], lateral_frac=[0, 0], min_tread_pixels=300)
    g = GenerateConfig(n=1, seed=seed, n_points=500, keep_depth=True, progress=False,
                       sensor=SensorConfig(camera=cam, noise=noise), viewpoint=vp,
                       stairs=StairRanges(num_steps=[6, 6], kind_weights={"straight": 1.0},
                                          open_riser_prob=0.0))
    m = SampleMaker(g)
    try:
        c = m.make(0).cloud
    finally:
        m.close()
    path = tmp_path / "capture.png"
    Image.fromarray(c.depth_mm).save(path)
    return path, c.intr, c.up_cam


def test_calibration_recovers_known_noise(tmp_path):
    cam = _toy_camera()
    # the base preset gives every unfitted field; small dropout blobs so that one frame holds
    # enough of them for its dropout fraction to be close to the parameter
    base = replace(sensor_preset("d455").noise, dropout_blob_scale_px=3.0)
    base_yaml = write_preset(tmp_path / "base.yaml", SensorConfig(camera=cam, noise=base),
                             tof=False)
    truth = replace(base, sigma_d_px_range=(0.12, 0.12), dropout_fraction=0.06,
                    stereo_shadow=False, left_band=False, subpixel_px=0.0,
                    max_disparity_px=math.inf, min_range_m=0.3, max_range_m=5.0,
                    material_dropout={k: 0.0 for k in base.material_dropout})
    png, intr, up = _capture(tmp_path, truth, cam)
    cfg = CalibrateConfig(real=str(png), fx=intr.fx, fy=intr.fy, cx=intr.cx, cy=intr.cy,
                          up=up.tolist(), fit=["sigma_d", "dropout_fraction"], n_views=2,
                          max_evals=30, min_range_m=0.3, max_range_m=5.0, name="toy",
                          base_sensor=str(base_yaml), stats=StatsConfig(max_points=20000),
                          out=str(tmp_path / "cal"))
    res = calibrate(load_capture(cfg), cfg)
    assert res.params["sigma_d"] == pytest.approx(0.12, rel=0.2)
    assert res.params["dropout_fraction"] == pytest.approx(0.06, rel=0.2)
    assert res.loss_after < res.loss_before
    n = res.sensor.noise
    assert n.sigma_d_px_range[0] == n.sigma_d_px_range[1] == res.params["sigma_d"]
    assert not n.stereo_shadow and not n.left_band  # tof=True
    # the preset file is a valid sensor preset equal to the result
    p = write_preset(tmp_path / "toy.yaml", res.sensor, params=res.params)
    back = sensor_config(p)
    assert back.camera.width == 320 and back.noise.dropout_fraction == pytest.approx(
        res.params["dropout_fraction"], rel=1e-5)
    assert "time-of-flight" in p.read_text()


def _register(monkeypatch):
    from simstairs import cli

    assert {"realism", "calibrate"} <= set(cli.COMMANDS)
    return cli


def test_realism_cli_writes_json_and_pngs(tmp_path, monkeypatch):
    from PIL import Image

    from simstairs.dataset.generate import GenerateConfig, run as generate
    from simstairs.dataset.store import SimDataset

    ds = tmp_path / "ds"
    sensor = SensorConfig(camera=_toy_camera(), noise=sensor_preset("d455").noise)
    generate(GenerateConfig(n=2, shard_size=2, n_points=1000, out=str(ds), progress=False,
                            sensor=sensor, seed=3))
    c = SimDataset(ds)[1].cloud
    png = tmp_path / "real.png"
    Image.fromarray(c.depth_mm).save(png)
    i = c.intr
    cli = _register(monkeypatch)
    out = tmp_path / "rep"
    args = ["realism", f"real={png}", f"sim={ds}", f"fx={i.fx}", f"fy={i.fy}", f"cx={i.cx}",
            f"cy={i.cy}", "width=null", "height=null", "attitude=null",
            "up=[" + ",".join(f"{x:.6f}" for x in c.up_cam) + "]", f"out={out}",
            "stats.max_points=20000"]
    assert cli.main(args) == 0
    doc = json.loads((out / "realism.json").read_text())
    assert {"real", "sim", "distances"} <= set(doc)
    assert doc["sim"]["frames"] == 2 and doc["real"]["organized"]["shape"] == [240, 320]
    assert doc["distances"]["local_noise_m"]["bins"] >= 3
    for name in ("realism.png", "depth.png"):
        assert (out / name).stat().st_size > 10000
    # the same file read through the Kinect defaults' schema: bad inputs are clear
    assert cli.main(["realism", f"real={png}", f"sim={ds}", "fx=null", "fy=null", "cx=null",
                     "cy=null", "attitude=null", f"out={out}"]) == 2


def test_bad_inputs_name_the_field(tmp_path):
    png = tmp_path / "d.png"
    from PIL import Image

    Image.fromarray(np.full((24, 32), 1500, np.uint16)).save(png)
    with pytest.raises(ValueError, match="needs intrinsics: set fx, fy, cx, cy"):
        load_capture(CaptureConfig(real=str(png)))
    with pytest.raises(ValueError, match="incomplete: set cy"):
        load_capture(CaptureConfig(real=str(png), fx=30.0, fy=30.0, cx=15.5))
    with pytest.raises(ValueError, match="no sensor preset"):
        load_capture(CaptureConfig(real=str(png), camera="nosuch"))
    with pytest.raises(ReadError, match="intrinsics expect"):
        load_capture(CaptureConfig(real=str(png), fx=30.0, fy=30.0, cx=15.5, cy=11.5,
                                   width=64, height=48))
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"not a png at all")
    with pytest.raises(ReadError, match="bad.png"):
        load_capture(CaptureConfig(real=str(bad), fx=30.0, fy=30.0, cx=15.5, cy=11.5))
    with pytest.raises(ReadError, match="no such file"):
        load_capture(CaptureConfig(real=str(tmp_path / "missing.png"), fx=1.0, fy=1.0, cx=0.0,
                                   cy=0.0))
    with pytest.raises(ValueError, match="real: no capture"):
        load_capture(CaptureConfig())
    with pytest.raises(ValueError, match="up= or attitude="):
        load_capture(CaptureConfig(real=str(png), up=[0, -1, 0], attitude=[0, 20]))
    ok = load_capture(CaptureConfig(real=str(png), fx=30.0, fy=30.0, cx=15.5, cy=11.5))
    assert ok.depth_m.shape == (24, 32) and ok.intr.width == 32  # size from the image
    # clouds that are not in a camera frame need up
    from simstairs.io.pcd import write_pcd

    pcd = tmp_path / "c.pcd"
    write_pcd(pcd, np.random.default_rng(0).normal(size=(50, 3)))
    with pytest.raises(ValueError, match="give up="):
        load_capture(CaptureConfig(real=str(pcd)))
    # the statistics' own arguments
    with pytest.raises(ValueError, match="no valid"):
        cloud_stats(np.zeros((5, 3)))
    with pytest.raises(ValueError, match="points must have shape"):
        cloud_stats(np.zeros((5, 2)))
    with pytest.raises(ValueError, match="intr="):
        cloud_stats(None, organized=np.ones((4, 4)))
    with pytest.raises(ValueError, match="up is None"):
        cloud_stats(np.ones((10, 3)), optical=False)
    with pytest.raises(ValueError, match="StatsConfig.range_bins_m"):
        StatsConfig(range_bins_m=[1.0, 0.5])
    # empty / missing simulated datasets
    from simstairs.apps.realism import sim_stats

    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="sim="):
        sim_stats(str(tmp_path / "empty"), 4, StatsConfig(), 0)
    with pytest.raises(ValueError, match="sim: no simulated dataset"):
        sim_stats("", 4, StatsConfig(), 0)
    # calibration config and captures without a depth image
    cap = load_capture(CaptureConfig(real=str(png), fx=30.0, fy=30.0, cx=15.5, cy=11.5))
    with pytest.raises(ValueError, match="CalibrateConfig.fit: unknown parameter 'gain'"):
        calibrate(cap, CalibrateConfig(real=str(png), fit=["gain"]))
    with pytest.raises(ValueError, match="base_sensor='nosuch'"):
        calibrate(cap, CalibrateConfig(real=str(png), base_sensor="nosuch"))
    with pytest.raises(ValueError, match="calibration needs a depth image"):
        calibrate(replace(cap, depth_m=None), CalibrateConfig(real=str(png)))


def test_kinect_v2_capture_and_preset():
    if not KINECT.is_file():
        pytest.skip(f"real Kinect v2 capture not found at {KINECT} (../shared/realdata absent)")
    from omegaconf import OmegaConf

    from simstairs.apps.realism import RealismConfig
    from simstairs.config import to_schema

    cfg = to_schema(RealismConfig, OmegaConf.load(ROOT / "conf" / "realism.yaml"))
    cfg.real = str(KINECT)
    cap = load_capture(cfg)
    assert cap.depth_m.shape == (424, 512)
    s = cloud_stats(cap.points, up=cap.up, organized=cap.depth_m, intr=cap.intr,
                    rng=np.random.default_rng(0), cfg=StatsConfig(max_points=20000))
    o = s["organized"]
    assert o["invalid_fraction"] == pytest.approx(0.114, abs=0.002)
    edges = s["range_bins_m"]
    near = [v for lo, v in zip(edges, o["local_noise_m"]) if 0.6 <= lo < 1.25]
    assert all(0.0005 < v < 0.003 for v in near)  # ~1.3 mm ToF pixel noise at 0.6-1.25 m
    assert len(s["planes"]) >= 4  # floor and treads
    assert s["up_refine_deg"] < 5.0
    preset = ROOT / "conf" / "sensor" / "kinect_v2.yaml"
    sc = sensor_config(preset)
    assert (sc.camera.width, sc.camera.height) == (512, 424)
    assert not sc.noise.stereo_shadow and not sc.noise.left_band
    lo, hi = sc.noise.sigma_d_px_range
    assert lo == hi > 0
