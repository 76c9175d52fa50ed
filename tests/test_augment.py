"""The paper's augmentations (RRS, RRNS, RBS, RGP, RRPG) and RotateUp / Scale / Resample."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from simstairs.nn import augment as A
from simstairs.nn.augment import PointSample, build_augmentations


def stairs_sample(seed: int = 0, n: int = 600, steps: int = 6) -> PointSample:
    """A synthetic staircase (z up, ascending +x): floor, risers (label 0, cls 3), treads
    (label k, cls 2). Normals carry a tag: (nx, ny, original index) — the z component is
    unchanged by rotations about up (z), so every transform's alignment can be checked."""
    rng = np.random.default_rng(seed)
    rise, going, width = 0.17, 0.3, 0.8
    kind = rng.choice(3, n, p=[0.15, 0.3, 0.55])  # floor, riser, tread
    k = rng.integers(1, steps + 1, n)
    u, y = rng.random(n), (rng.random(n) - 0.5) * width
    pts = np.where((kind == 0)[:, None], np.c_[-0.6 * u, y, np.zeros(n)],
                   np.where((kind == 1)[:, None], np.c_[(k - 1) * going, y, (k - 1 + u) * rise],
                            np.c_[(k - 1 + u) * going, y, k * rise]))
    labels = np.where(kind == 2, k, 0).astype(np.int16)
    cls = np.choose(kind, [1, 3, 2]).astype(np.uint8)
    nxy = np.where((kind == 1)[:, None], [-1.0, 0.0], [0.3, 0.4])  # tread tag xy, riser normal
    normals = np.c_[nxy, np.arange(n)].astype(np.float32)
    return PointSample(pts, labels, cls, normals, np.array([0.0, 0.0, 1.0]))


def orig_index(s: PointSample) -> np.ndarray:
    return np.rint(s.normals[:, 2]).astype(np.int64)


def assert_aligned(out: PointSample, src: PointSample) -> np.ndarray:
    """labels and cls of every output point are those of the source point it came from."""
    idx = orig_index(out)
    assert out.points.shape == (len(idx), 3) and out.labels.shape == idx.shape
    np.testing.assert_array_equal(out.labels, src.labels[idx])
    np.testing.assert_array_equal(out.cls, src.cls[idx])
    return idx


def run(tr, s, seed=0):
    return tr(s, np.random.default_rng(seed))


# --------------------------------------------------------------------------- per transform


def test_rrs_removes_only_whole_treads_and_keeps_labels():
    s = stairs_sample()
    tr = A.RRS(A.RRSConfig(prob=1.0, sigma=1.5, max_draws=3))
    removed_any = set()
    for seed in range(30):
        out = run(tr, s, seed)
        idx = assert_aligned(out, s)
        np.testing.assert_array_equal(out.points, s.points[idx])  # no renumbering, no motion
        gone = set(np.unique(s.labels)) - set(np.unique(out.labels))
        assert 0 not in gone and len(gone) <= 3
        for k in np.unique(s.labels):
            kept = int((out.labels == k).sum())
            assert kept in (0, int((s.labels == k).sum())), k  # whole treads only
        assert (out.labels == 0).sum() == (s.labels == 0).sum()  # risers/floor untouched
        removed_any |= gone
    # drawn around the median step (3.5 of 1..6)
    assert removed_any and removed_any <= {1, 2, 3, 4, 5, 6} and {3, 4} & removed_any
    # min_keep: a one-tread cloud keeps its tread
    one = s.take(s.labels <= 1)
    assert run(A.RRS(A.RRSConfig(prob=1.0)), one).num_points == one.num_points


def test_rrs_probability_zero_is_identity():
    s = stairs_sample()
    assert run(A.RRS(A.RRSConfig(prob=0.0)), s) is s


def test_rrns_removes_only_risers_or_only_non_steps():
    s = stairs_sample()
    risers = run(A.RRNS(A.RRNSConfig(prob=1.0, riser_prob=1.0)), s)
    idx = assert_aligned(risers, s)
    assert set(idx) == set(np.flatnonzero(s.cls != 3))
    nonstep = run(A.RRNS(A.RRNSConfig(prob=1.0, riser_prob=0.0)), s)
    idx = assert_aligned(nonstep, s)
    assert set(idx) == set(np.flatnonzero(s.labels != 0))
    no_cls = dataclasses.replace(s, cls=None)
    assert run(A.RRNS(A.RRNSConfig(prob=1.0, riser_prob=1.0)), no_cls) is no_cls
    # never empties a cloud: a cloud of non-step points only is left unchanged
    floor = s.take(s.labels == 0)
    assert run(A.RRNS(A.RRNSConfig(prob=1.0, riser_prob=0.0)), floor) is floor


def test_rbs_removes_only_points_inside_its_sphere():
    s = stairs_sample()
    r = 0.2
    tr = A.RBS(A.RBSConfig(prob=1.0, radius_m=r))
    for seed in range(5):
        out = run(tr, s, seed)
        idx = assert_aligned(out, s)
        removed = np.setdiff1d(np.arange(s.num_points), idx)
        assert removed.size > 0
        d = np.linalg.norm(s.points[:, None] - s.points[None], axis=-1)
        # some point of the cloud is the centre: removed = exactly the points within r of it
        centres = [c for c in range(s.num_points)
                   if np.array_equal(np.flatnonzero(d[c] <= r), removed)]
        assert centres, seed
        np.testing.assert_array_equal(out.points, s.points[idx])


def test_rgp_moves_points_by_small_amounts_only():
    s = stairs_sample()
    out = run(A.RGP(A.RGPConfig(prob=1.0, sigma_m=0.003, clip_m=0.008)), s)
    idx = assert_aligned(out, s)
    np.testing.assert_array_equal(idx, np.arange(s.num_points))
    off = out.points - s.points
    assert np.abs(off).max() <= 0.008 + 1e-6
    assert 0.002 < off.std() < 0.004
    np.testing.assert_array_equal(out.normals, s.normals)


def test_rrpg_downsamples_within_steps_keeping_membership():
    s = stairs_sample(n=1200)
    tr = A.RRPG(A.RRPGConfig(prob=1.0, coef=0.5, sigma_rel=0.5))
    fewer = 0
    for seed in range(5):
        out = run(tr, s, seed)
        idx = assert_aligned(out, s)
        np.testing.assert_array_equal(out.points, s.points[idx])
        assert len(np.unique(idx)) == len(idx)
        for k in np.unique(s.labels[s.labels > 0]):
            n0, n1 = int((s.labels == k).sum()), int((out.labels == k).sum())
            assert 1 <= n1 <= n0
            fewer += n1 < n0
        assert (out.labels == 0).sum() == (s.labels == 0).sum()
    assert fewer >= 20  # 6 steps x 5 draws, nearly all downsampled
    allg = run(A.RRPG(A.RRPGConfig(prob=1.0, include_non_step=True)), s)
    assert (allg.labels == 0).sum() < (s.labels == 0).sum()


@pytest.mark.parametrize("pivot", ["origin", "centroid"])
def test_rotate_up_keeps_heights_and_rotates_normals(pivot):
    s = stairs_sample()
    out = run(A.RotateUp(A.RotateUpConfig(prob=1.0, max_angle_deg=90.0, pivot=pivot)), s)
    idx = assert_aligned(out, s)
    np.testing.assert_array_equal(idx, np.arange(s.num_points))
    np.testing.assert_allclose(out.points[:, 2], s.points[:, 2], atol=1e-5)  # heights along up
    assert not np.allclose(out.points[:, :2], s.points[:, :2], atol=1e-3)
    d0 = np.linalg.norm(s.points[:50, None] - s.points[None, :50], axis=-1)
    d1 = np.linalg.norm(out.points[:50, None] - out.points[None, :50], axis=-1)
    np.testing.assert_allclose(d0, d1, atol=1e-5)
    # normals rotate by the same rotation as the points' horizontal offsets
    a0 = np.arctan2(s.normals[:, 1], s.normals[:, 0])
    a1 = np.arctan2(out.normals[:, 1], out.normals[:, 0])
    p = s.points - (s.points.mean(0) if pivot == "centroid" else 0)
    q = out.points - (out.points.mean(0) if pivot == "centroid" else 0)
    ang = np.arctan2(q[:, 1], q[:, 0]) - np.arctan2(p[:, 1], p[:, 0])
    far = np.linalg.norm(p[:, :2], axis=1) > 0.1
    rot = np.angle(np.exp(1j * ang[far]))
    assert np.allclose(rot, rot[0], atol=1e-3)
    np.testing.assert_allclose(np.angle(np.exp(1j * (a1 - a0))), rot[0], atol=1e-3)
    # the tagged z stays (rotation about up); unit normals keep their length
    up = PointSample(s.points, s.labels, s.cls, np.tile([0, 0, 1.0], (s.num_points, 1)),
                     np.array([0.0, 0.0, 2.0]))
    np.testing.assert_allclose(run(A.RotateUp(A.RotateUpConfig()), up).normals[:, 2], 1.0, atol=1e-6)


def test_rotate_up_about_a_camera_frame_up():
    s = stairs_sample()
    up = np.array([0.0, -1.0, 0.2])  # camera frame: y down, pitched
    s = dataclasses.replace(s, up=up)
    out = run(A.RotateUp(A.RotateUpConfig(prob=1.0, max_angle_deg=60)), s)
    u = s.up
    np.testing.assert_allclose(out.points @ u, s.points @ u, atol=1e-5)
    np.testing.assert_allclose(np.linalg.norm(out.normals, axis=1), np.linalg.norm(s.normals, axis=1),
                               rtol=1e-5)


def test_tilt_up_tilts_only_the_up_by_the_stated_angle():
    s = dataclasses.replace(stairs_sample(), up=np.array([0.1, -0.9, -0.4]))
    tr = A.TiltUp(A.TiltUpConfig(prob=1.0, sigma_deg=1.0))
    rng = np.random.default_rng(0)
    angles = []
    for _ in range(4000):
        out = tr(s, rng)
        assert out.points is s.points and out.normals is s.normals and out.labels is s.labels
        angles.append(np.degrees(np.arccos(min(1.0, out.up @ s.up))))
    # two Gaussian axes of std 1 deg: the tilt is Rayleigh, RMS sqrt(2) deg, mean 1.2533 deg
    assert abs(np.sqrt(np.mean(np.square(angles))) - np.sqrt(2)) < 0.05
    assert abs(np.mean(angles) - 1.2533) < 0.05
    np.testing.assert_array_equal(A.tilted_up(s.up, 0.0, rng), s.up)
    with pytest.raises(ValueError, match="sigma_deg"):
        build_augmentations([{"name": "tilt_up", "sigma_deg": 20.0}])


def test_scale_and_resample():
    s = stairs_sample()
    out = run(A.Scale(A.ScaleConfig(prob=1.0, low=0.8, high=1.2)), s)
    idx = assert_aligned(out, s)
    f = out.points[s.points != 0] / s.points[s.points != 0]
    assert np.allclose(f, f[0], rtol=1e-5) and 0.8 <= f[0] <= 1.2
    for n in (256, 600, 1000):
        out = run(A.Resample(A.ResampleConfig(n_points=n)), s)
        idx = assert_aligned(out, s)
        assert out.num_points == n
        np.testing.assert_array_equal(out.points, s.points[idx])
        if n <= 600:
            assert len(np.unique(idx)) == n
        else:
            assert set(idx) == set(range(600))


def test_every_transform_keeps_arrays_aligned():
    s = stairs_sample()
    for name, (cfg_cls, tr_cls) in A.AUGMENTATIONS.items():
        cfg = cfg_cls(prob=1.0)
        for seed in range(3):
            out = run(tr_cls(cfg), s, seed)
            assert out.num_points >= A.MIN_POINTS, name
            assert out.normals.shape == (out.num_points, 3) and out.cls.shape == (out.num_points,)
            assert out.points.dtype == np.float32 and out.labels.dtype == np.int16
            assert_aligned(out, s)


# --------------------------------------------------------------------------- pipeline


def test_build_from_config_list_and_determinism():
    from omegaconf import OmegaConf

    entries = A.paper_augmentations(512)
    comp = build_augmentations(entries)
    assert len(comp) == len(entries)
    s = stairs_sample()
    a = comp(s, np.random.default_rng(3))
    b = comp(s, np.random.default_rng(3))
    assert a.num_points == 512
    np.testing.assert_array_equal(a.points, b.points)
    np.testing.assert_array_equal(a.labels, b.labels)
    assert_aligned(a, s)
    yaml = OmegaConf.create({"augment": [{"name": "rrs", "prob": 0.5, "sigma": 1},
                                         {"name": "rgp", "sigma_m": 0.003}]})
    comp2 = build_augmentations(yaml.augment)
    assert isinstance(comp2.transforms[0], A.RRS) and comp2.transforms[0].cfg.sigma == 1
    comp3 = build_augmentations([A.RBSConfig(radius_m=0.1), {"name": "resample"},
                                 OmegaConf.structured(A.RRPGConfig(coef=0.3))])
    assert isinstance(comp3.transforms[0], A.RBS) and comp3.transforms[0].cfg.radius_m == 0.1
    assert isinstance(comp3.transforms[2], A.RRPG) and comp3.transforms[2].cfg.coef == 0.3
    assert len(build_augmentations(None)) == 0


def test_build_errors_name_the_problem():
    with pytest.raises(ValueError, match="'flip'"):
        build_augmentations([{"name": "flip"}])
    with pytest.raises(ValueError, match="sigmaa"):
        build_augmentations([{"name": "rrs", "sigmaa": 1.0}])
    with pytest.raises(ValueError, match="prob"):
        build_augmentations([{"name": "rgp", "prob": 1.5}])
    with pytest.raises(ValueError, match="sigma_m"):
        build_augmentations([{"name": "rgp", "sigma_m": "big"}])
    with pytest.raises(ValueError, match="pivot"):
        build_augmentations([{"name": "rotate_up", "pivot": "camera"}])
    with pytest.raises(ValueError):
        build_augmentations(["rrs"])


def test_numpy_only():
    import subprocess
    import sys
    from pathlib import Path

    code = "import sys, simstairs.nn.augment; assert 'torch' not in sys.modules and 'mujoco' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True, cwd=Path(__file__).resolve().parents[1])


def test_point_sample_validation_and_from_cloud():
    s = stairs_sample()
    with pytest.raises(ValueError, match="labels"):
        PointSample(s.points, s.labels[:-1])
    with pytest.raises(ValueError, match="normals"):
        PointSample(s.points, s.labels, normals=s.normals[:3])
    with pytest.raises(ValueError, match="up"):
        PointSample(s.points, s.labels, up=np.zeros(3))

    class Cloud:  # duck-typed LabeledCloud
        points, label, cls, normals, up_cam = s.points, s.labels, s.cls, s.normals, np.array([0, -2.0, 0])

    c = PointSample.from_cloud(Cloud)
    np.testing.assert_allclose(c.up, [0, -1, 0])
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.points = None  # type: ignore[misc]
