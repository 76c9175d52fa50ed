"""Tests of the learning-free tread segmenter (simstairs.baselines) on generated clouds with
exact labels, analytic clouds, a floor-only cloud and bad input."""

from __future__ import annotations

import math
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pytest

from simstairs.baselines import BaselineConfig, segment_baseline, segment_baseline_result
from simstairs.dataset.generate import GenerateConfig, SampleMaker
from simstairs.modeling import model_stairs
from simstairs.procgen.spec import StairRanges
from simstairs.sensor.config import sensor_preset
from simstairs.sensor.viewpoint import ViewpointConfig
from simstairs.testing.synthetic import analytic_stair_cloud, camera_rotation

STRAIGHT = dict(kind_weights={"straight": 1.0}, open_riser_prob=0.0)
BIG = 200   # a "visible tread" for the per-tread checks: at least this many points
SEEN = 30   # ... for the truth h / d (as simstairs.eval.truth: consecutive pairs seen)


def _maker(sensor: str, seed: int, **viewpoint) -> SampleMaker:
    return SampleMaker(GenerateConfig(seed=seed, sensor=sensor_preset(sensor), n_points=10000,
                                      stairs=StairRanges(**STRAIGHT),
                                      viewpoint=ViewpointConfig(**viewpoint)))


def _big_treads(c) -> list[int]:
    """True steps k (1-based) with at least BIG points in the cloud."""
    return [k + 1 for k in range(len(c.visible_count))
            if c.visible_count[k] >= BIG and not c.truth.is_landing[k]]


def _true_h_d(c) -> tuple[float, float]:
    """Mean true rise / going over consecutive seen pairs (j, j+1): what Eq. 5/6 measure."""
    seen = (c.visible_count >= SEEN) & ~c.truth.is_landing
    pairs = np.flatnonzero(seen[:-1] & seen[1:])
    if pairs.size == 0:
        return math.nan, math.nan
    going = c.truth.going_m[pairs]
    return (float(np.mean(c.truth.rise_m[pairs + 1])),
            float(np.mean(going)) if np.isfinite(going).all() else math.nan)


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.count_nonzero(a & b) / max(1, np.count_nonzero(a | b)))


def _frames(makers, n: int):
    """Clean straight-stair frames seeing at least two treads with >= BIG points."""
    out = []
    for m in makers:
        for i in range(n):
            c = m.make(i).cloud
            if len(_big_treads(c)) >= 2:
                out.append(c)
    return out


@pytest.fixture(scope="module")
def clean_frames():
    approach = {"ascending": 0.6, "descending": 0.4}
    return _frames([_maker("clean", s, approach_weights=approach) for s in (0, 1, 2)], 20)


@pytest.fixture(scope="module")
def level_frames():
    """Level-ish views (pitch 10-40 deg, roll +-3 deg) for the estimated-up test."""
    vp = dict(approach_weights={"ascending": 0.6, "descending": 0.4}, pitch_deg=[10.0, 40.0],
              roll_deg=[-3.0, 3.0])
    return _frames([_maker("clean", s, **vp) for s in (0, 1, 2)], 20)


def _check_frame(c, labels) -> bool:
    """IoU >= 0.8 and the right order for every big tread; the model's h within 5 mm and
    d within 15 mm of the truth. d is only checked where the truth labels themselves give
    d within 10 mm: Eq. 5 on visible-tread centres is biased wherever treads are partly
    hidden (by 20-70 mm on some of these frames, whatever the labels). Returns whether d
    was checked."""
    assert labels.dtype == np.int16 and labels.shape == (c.points.shape[0],)
    for k in _big_treads(c):
        assert _iou(c.label == k, labels == k) >= 0.8, f"step {k}"
    m = model_stairs(c.points, labels, up=c.up_cam)
    h, d = _true_h_d(c)
    assert m.step_height_m is not None and abs(m.step_height_m - h) <= 0.005
    assert m.direction == ("up" if c.approach == "ascending" else "down")
    if not math.isfinite(d):
        return False
    oracle = model_stairs(c.points, c.label, up=c.up_cam)
    if abs(oracle.step_depth_m - d) > 0.010:
        return False
    assert abs(m.step_depth_m - d) <= 0.015
    return True


# ----------------------------------------------------------------------------- accuracy

def test_clean_frames_with_gravity_up(clean_frames):
    assert len(clean_frames) >= 12
    approaches = {c.approach for c in clean_frames}
    assert approaches == {"ascending", "descending"}
    checked = [_check_frame(c, segment_baseline(c.points, up=c.up_cam)) for c in clean_frames]
    assert sum(checked) >= len(clean_frames) // 2


def test_clean_frames_with_estimated_up(level_frames):
    assert len(level_frames) >= 12
    checked = []
    for c in level_frames:
        res = segment_baseline_result(c.points)
        assert res.up_source == "estimated"
        assert math.degrees(math.acos(min(1.0, float(res.up @ c.up_cam)))) < 0.5
        checked.append(_check_frame(c, res.labels))
    assert sum(checked) >= len(level_frames) // 2


@pytest.mark.requires_open3d
def test_ransac_plane_method(clean_frames):
    """Iterative Open3D segment_plane (tilted winners split back into heights) does as well
    on the first frames."""
    cfg = BaselineConfig(plane_method="ransac")
    checked = [_check_frame(c, segment_baseline(c.points, up=c.up_cam, cfg=cfg))
               for c in clean_frames[:6]]
    assert any(checked), "no frame had its depth checked"


def test_d455_aggregate():
    """20 D455 frames (all approaches incl. on-stair, straight stairs), scored against the
    truth: bounds looser than measured when written (mean IoU of the treads with >= 200
    points 0.93, right tread count in 60 % of frames, median HE 1.4 mm, median DE 5.4 mm
    over the 10 frames with a defined h / d)."""
    m = _maker("d455", 0)
    ious, count_ok, he, de = [], [], [], []
    for i in range(20):
        c = m.make(i).cloud
        labels = segment_baseline(c.points, up=c.up_cam)
        ious += [_iou(c.label == k, labels == k) for k in _big_treads(c)]
        seen = int(((c.visible_count >= SEEN) & ~c.truth.is_landing).sum())
        count_ok.append(len(np.unique(labels[labels > 0])) == seen)
        h, d = _true_h_d(c) if seen >= 2 else (math.nan, math.nan)
        model = model_stairs(c.points, labels, up=c.up_cam)
        if math.isfinite(h) and model.step_height_m is not None:
            he.append(abs(model.step_height_m - h))
        if math.isfinite(d) and model.step_depth_m is not None:
            de.append(abs(model.step_depth_m - d))
    assert len(ious) >= 15 and np.mean(ious) >= 0.8
    assert np.mean(count_ok) >= 0.4
    assert len(he) >= 8 and np.median(he) < 0.010
    assert len(de) >= 8 and np.median(de) < 0.020


@pytest.mark.parametrize("pose", [
    dict(),
    dict(approach="descending"),
    dict(pitch_deg=45, yaw_deg=25, roll_deg=5, lateral_m=0.2),
    dict(approach="descending", pitch_deg=45, yaw_deg=-25, roll_deg=-5),
    dict(walls=True),
    dict(risers=False),
])
def test_analytic_stairs_exact(pose):
    """Ideal stairs (simstairs.testing.synthetic): every label right, with and without up."""
    c = analytic_stair_cloud(rise_m=0.17, going_m=0.30, num_steps=5, **pose)
    for up in (c.up, None):
        labels = segment_baseline(c.points, up=up)
        assert np.mean(labels == c.labels) > 0.995
        for k in range(1, 6):
            assert _iou(c.labels == k, labels == k) > 0.99


# ----------------------------------------------------------------------------- no stairs

def _floor_cloud(n: int = 10000, height_m: float = 1.0, pitch_deg: float = 35.0,
                 roll_deg: float = 4.0, noise_m: float = 0.004, seed: int = 0):
    """A flat floor seen by a pitched camera: (points (N, 3) optical frame, up (3,))."""
    rng = np.random.default_rng(seed)
    R = camera_rotation(0.3, math.radians(pitch_deg), math.radians(roll_deg))  # world <- cam
    fx = 447.0
    u = rng.uniform(-424, 424, 4 * n) / fx
    v = rng.uniform(-240, 240, 4 * n) / fx
    rays = np.stack([u, v, np.ones_like(u)], axis=1)
    down = -(rays @ R.T)[:, 2]                      # world -z component of each ray
    hit = down > 0.05
    t = height_m / down[hit]
    pts = rays[hit] * t[:, None]
    pts = pts[(pts[:, 2] > 0.4) & (pts[:, 2] < 6.0)][:n]
    pts = pts + rng.normal(0.0, noise_m, pts.shape)
    return pts, R.T @ np.array([0.0, 0.0, 1.0])


def test_floor_only_gives_zeros():
    pts, up = _floor_cloud()
    assert pts.shape[0] > 5000
    for u in (up, None):
        labels = segment_baseline(pts, up=u)
        assert labels.shape == (pts.shape[0],) and not labels.any()
    res = segment_baseline_result(pts, up=up)
    assert res.direction == "unknown" and res.rise_m is None


def test_floor_and_wall_give_zeros():
    pts, up = _floor_cloud(seed=1)
    rng = np.random.default_rng(2)
    wall = np.stack([np.full(3000, 1.5), rng.uniform(-1.0, 0.9, 3000), rng.uniform(1, 5, 3000)],
                    axis=1)
    cloud = np.concatenate([pts, wall])
    assert not segment_baseline(cloud, up=up).any()
    assert not segment_baseline(cloud).any()


# ----------------------------------------------------------------------------- behaviour

@pytest.mark.parametrize("plane_method",
                         ["height", pytest.param("ransac", marks=pytest.mark.requires_open3d)])
def test_deterministic_with_seed(clean_frames, plane_method):
    c = clean_frames[0]
    cfg = BaselineConfig(plane_method=plane_method)
    a = segment_baseline(c.points, cfg=cfg, rng=np.random.default_rng(7))
    b = segment_baseline(c.points, cfg=cfg, rng=np.random.default_rng(7))
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(segment_baseline(c.points), segment_baseline(c.points))


def test_float32_and_list_input_agree(clean_frames):
    c = clean_frames[1]
    a = segment_baseline(c.points, up=c.up_cam)
    b = segment_baseline(c.points.astype(np.float64).tolist(), up=list(c.up_cam))
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("approach", ["ascending", "descending"])
def test_result_details(approach):
    c = analytic_stair_cloud(rise_m=0.17, going_m=0.30, num_steps=5, approach=approach,
                             yaw_deg=20.0)
    res = segment_baseline_result(c.points, up=c.up)
    assert res.up_source == "given" and res.direction == c.direction
    assert abs(res.rise_m - 0.17) < 1e-3
    assert float(res.ascent_dir @ c.R_true[2]) > 0.999
    steps = [s for s in res.surfaces if s.role == "step"]
    assert sorted(s.step for s in steps) == [1, 2, 3, 4, 5]
    assert [s.role for s in res.surfaces if s.step == 0] == ["stand"]  # floor / landing
    assert set(res.timing_s) >= {"normals", "planes", "assign", "order", "total"}


def test_voxel_downsampling_still_labels_every_point(clean_frames):
    c = clean_frames[2]
    labels = segment_baseline(c.points, up=c.up_cam, cfg=BaselineConfig(voxel_size_m=0.02))
    assert labels.shape == (c.points.shape[0],)
    for k in _big_treads(c):
        assert _iou(c.label == k, labels == k) >= 0.7


def test_scipy_normals_backend(clean_frames):
    c = clean_frames[3]
    labels = segment_baseline(c.points, up=c.up_cam, cfg=BaselineConfig(normal_backend="scipy"))
    for k in _big_treads(c):
        assert _iou(c.label == k, labels == k) >= 0.8


# ----------------------------------------------------------------------------- bad input

@pytest.mark.parametrize("points, match", [
    (np.zeros((0, 3)), r"points.*empty"),
    (np.zeros((10, 2)), r"points.*shape \(N, 3\).*\(10, 2\)"),
    (np.zeros(30), r"points.*shape"),
    (np.array([[0.0, 0.0, 1.0], [np.nan, 0.0, 1.0]]), r"points must be finite.*row 1"),
    (np.array([[0.0, np.inf, 1.0]]), r"points must be finite"),
    ("abc", r"points"),
])
def test_bad_points(points, match):
    with pytest.raises(ValueError, match=match):
        segment_baseline(points)


@pytest.mark.parametrize("up, match", [
    ([0.0, 1.0], r"up must have shape \(3,\)"),
    ([0.0, 0.0, 0.0], r"up must be a finite non-zero"),
    ([np.nan, -1.0, 0.0], r"up must be a finite non-zero"),
])
def test_bad_up(up, match):
    with pytest.raises(ValueError, match=match):
        segment_baseline(np.ones((50, 3)), up=up)


def test_bad_cfg_and_rng():
    pts = np.ones((50, 3))
    with pytest.raises(ValueError, match=r"BaselineConfig.plane_method"):
        BaselineConfig(plane_method="hough")
    with pytest.raises(ValueError, match=r"BaselineConfig.min_peak_sep_m"):
        BaselineConfig(min_peak_sep_m=0.09)  # not below StairPriors' least rise
    with pytest.raises(ValueError, match=r"unknown BaselineConfig fields: \['nope'\]"):
        segment_baseline(pts, cfg={"nope": 1})
    cfg = BaselineConfig()
    cfg.normal_knn = 0  # plain dataclass: mutation is re-validated on use
    with pytest.raises(ValueError, match=r"BaselineConfig.normal_knn"):
        segment_baseline(pts, cfg=cfg)
    with pytest.raises(ValueError, match=r"rng must be a numpy.random.Generator"):
        segment_baseline(pts, rng=42)


@pytest.mark.requires_open3d  # the "ransac" method is Open3D's segment_plane
def test_mapping_cfg_accepted():
    pts, up = _floor_cloud(n=3000)
    assert not segment_baseline(pts, up=up, cfg={"plane_method": "ransac"}).any()


def test_preset_mirrors_dataclass_defaults():
    from omegaconf import OmegaConf

    path = Path(__file__).resolve().parent.parent / "conf" / "baseline" / "default.yaml"
    preset = OmegaConf.to_container(OmegaConf.load(path))
    assert preset == asdict(BaselineConfig())
    merged = OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(BaselineConfig), preset))
    assert isinstance(merged, BaselineConfig)


def test_direction_without_a_stand_surface_is_not_turned_by_one_stray_level():
    # A low camera at the foot of an ascent (no floor in view): the direction comes from
    # the order of the tread-sized surfaces' heights along the ascent axis. A stray level
    # patch 0.25 m below step 1 and 0.9 m beyond it (a lower floor past the stair's side)
    # turned a covariance of height and s to "down"; the pairwise order keeps "up".
    c = analytic_stair_cloud(floor=False, num_steps=3, cam_height_m=0.45, pitch_deg=25,
                             cam_distance_m=0.3, noise_m=0.002, rng=np.random.default_rng(0))
    rng = np.random.default_rng(1)
    off = np.c_[rng.uniform(-0.25, 0.25, 300), np.full(300, 0.25), rng.uniform(0.9, 1.0, 300)]
    pts = np.r_[c.points, c.tread_centers[0] + off @ c.R_true]  # corrected-frame offsets
    r = segment_baseline_result(pts, up=-c.R_true[1], rng=np.random.default_rng(0))
    steps = sorted((s.step, round(s.height_m, 2)) for s in r.surfaces if s.role == "step")
    assert r.direction == "up"
    assert [k for k, _ in steps] == [1, 2] and steps[1][1] > steps[0][1]


@pytest.mark.parametrize("noise", [False, True])
def test_known_camera_height_decides_the_stand_surface(noise):
    # An independent cast (simstairs.testing.boxcast): a camera 0.56 m up, level, at the
    # foot of an ascent. The image's bottom cuts step 1 to a strip shallower than step 2,
    # and the floor shows only far beside the flight, so the image alone takes step 1 for
    # the surface the robot stands on and leaves one tread. The robot's known camera height
    # puts its level at the floor: step 1 and 2 are numbered, and the staircase is modelled.
    from simstairs.testing.boxcast import CAMERAS, BoxStair, BoxView, box_cloud

    stair = BoxStair(rise_m=0.2, going_m=0.37, num_steps=8, width_m=1.9, nosing_m=0.015,
                     tread_thick_m=0.045)
    view = BoxView(np.array([-0.6, -0.2, 0.56]), -4.0, 5.0, -3.5, "ascending")
    cam = next(c for c in CAMERAS if c.name == "pinhole_424x240_70")
    c = box_cloud(stair, cam, view, np.random.default_rng(0), noise=noise)
    blind = segment_baseline(c.points, up=c.up, rng=np.random.default_rng(0))
    assert not blind[c.labels == 1].any()  # the limit this test is about
    lab = segment_baseline(c.points, up=c.up, rng=np.random.default_rng(0),
                           cam_height_m=c.cam_height_m)
    for k in (1, 2):
        assert np.mean(lab[c.labels == k] == k) > 0.95
    m = model_stairs(c.points, lab, up=c.up, camera_frame=True, cam_height_m=c.cam_height_m,
                     rng=np.random.default_rng(0))
    assert m.step_height_m == pytest.approx(stair.rise_m, abs=0.003)
    assert m.step_depth_m == pytest.approx(stair.going_m, abs=0.006)


@pytest.mark.parametrize("h", [0.0, -0.5, float("nan"), "1"])
def test_bad_camera_height(h):
    pts, up = _floor_cloud(n=500)
    with pytest.raises(ValueError, match="cam_height_m"):
        segment_baseline(pts, up=up, cam_height_m=h)
