"""Known-geometry tests of simstairs.modeling (analytic stair clouds with exact answers)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from simstairs.modeling import ModelingConfig, StairModel, model_stairs
from simstairs.modeling.grouping import group_by_label, split_by_height
from simstairs.modeling.planes import fit_plane
from simstairs.testing.synthetic import analytic_stair_cloud

RISE, GOING = 0.17, 0.30

POSES = [
    dict(),                                                      # 1.2 m, 30 deg down
    dict(pitch_deg=45, yaw_deg=25, roll_deg=5, lateral_m=0.2),   # humanoid, turned, rolled
    dict(cam_height_m=0.4, pitch_deg=15, yaw_deg=-30, cam_distance_m=0.6),  # quadruped
]


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def _with_outliers(cloud, frac: float, rng: np.random.Generator):
    """Add frac * (tread points) uniform outliers to every tread's label."""
    pts, labs = [cloud.points], [cloud.labels]
    lo, hi = cloud.points.min(axis=0), cloud.points.max(axis=0)
    for k in range(1, int(cloud.labels.max()) + 1):
        n = int(frac / (1 - frac) * np.count_nonzero(cloud.labels == k))
        pts.append(rng.uniform(lo, hi, (n, 3)))
        labs.append(np.full(n, k))
    return np.concatenate(pts), np.concatenate(labs)


# ----------------------------------------------------------------------------- accuracy

@pytest.mark.parametrize("pose", POSES)
def test_clean_ascending_exact(pose):
    # only treads whose tops lie below the camera are seen (the quadruped's: two)
    steps = min(5, int(pose.get("cam_height_m", 1.2) // RISE))
    c = analytic_stair_cloud(rise_m=RISE, going_m=GOING, num_steps=steps, **pose)
    m = model_stairs(c.points, c.labels)
    assert m.reason == "" and m.num_treads == steps
    assert [t.index for t in m.treads] == list(range(1, steps + 1))
    assert m.direction == "up" and m.correction_method == "tread_riser"
    assert abs(m.step_height_m - RISE) < 1e-6 and abs(m.step_depth_m - GOING) < 1e-6
    np.testing.assert_allclose(m.step_heights_m, RISE, atol=1e-6)
    np.testing.assert_allclose(m.step_depths_m, GOING, atol=1e-6)
    for t, centre in zip(m.treads, c.tread_centers):
        assert t.normal @ c.up > 0.9999
        np.testing.assert_allclose(t.center, centre, atol=1e-9)
        assert t.inlier_ratio == 1.0 and t.plane_rms_m < 1e-9
        np.testing.assert_allclose(t.extent_m, [GOING, 1.0], atol=0.02)  # less one grid cell
    np.testing.assert_allclose(m.R, c.R_true, atol=1e-6)
    np.testing.assert_allclose(m.up, c.up, atol=1e-6)
    np.testing.assert_allclose(m.riser_normal, -c.R_true[2], atol=1e-6)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_noise_3mm(seed):
    c = analytic_stair_cloud(noise_m=0.003, yaw_deg=20, pitch_deg=35,
                             rng=np.random.default_rng(seed))
    m = model_stairs(c.points, c.labels, rng=np.random.default_rng(seed))
    assert m.num_treads == 5
    assert abs(m.step_height_m - RISE) < 3e-3 and abs(m.step_depth_m - GOING) < 3e-3
    for t in m.treads:
        assert t.normal @ c.up > 0.9999


@pytest.mark.requires_open3d
def test_outliers_20pct_both_plane_methods():
    rng = np.random.default_rng(5)
    c = analytic_stair_cloud(noise_m=0.003, yaw_deg=20, pitch_deg=35, rng=rng)
    pts, labs = _with_outliers(c, 0.2, rng)
    for method in ("numpy", "open3d"):
        m = model_stairs(pts, labs, cfg=ModelingConfig(plane_method=method),
                         rng=np.random.default_rng(1))
        assert m.num_treads == 5, (method, m.notes)  # outliers must not cause splits
        assert abs(m.step_height_m - RISE) < 3e-3 and abs(m.step_depth_m - GOING) < 3e-3
        for t in m.treads:
            assert 0.78 < t.inlier_ratio < 0.82
            assert t.normal @ c.up > 0.9999


@pytest.mark.requires_open3d
def test_open3d_matches_numpy_on_clean_cloud():
    c = analytic_stair_cloud(yaw_deg=15)
    a = model_stairs(c.points, c.labels, cfg=ModelingConfig(plane_method="numpy"))
    b = model_stairs(c.points, c.labels, cfg=ModelingConfig(plane_method="open3d"))
    assert abs(a.step_height_m - b.step_height_m) < 1e-9
    assert abs(a.step_depth_m - b.step_depth_m) < 1e-9


def test_paper_estimator_and_global_fit_agree_on_clean():
    c = analytic_stair_cloud(yaw_deg=10)
    m = model_stairs(c.points, c.labels, cfg=ModelingConfig(estimator="paper"))
    assert abs(m.step_height_m - RISE) < 1e-9 and abs(m.step_depth_m - GOING) < 1e-9
    assert m.fit is None


def test_open_risers_use_pca_and_stay_exact():
    c = analytic_stair_cloud(risers=False, yaw_deg=20, pitch_deg=35)
    m = model_stairs(c.points, c.labels)
    assert m.correction_method == "pca" and m.riser_normal is None
    assert abs(m.step_height_m - RISE) < 1e-6 and abs(m.step_depth_m - GOING) < 1e-6
    np.testing.assert_allclose(m.R, c.R_true, atol=1e-6)


def test_side_walls_are_not_risers():
    c = analytic_stair_cloud(risers=False, walls=True, yaw_deg=30)
    m = model_stairs(c.points, c.labels)
    assert m.correction_method == "pca"
    c = analytic_stair_cloud(risers=True, walls=True, yaw_deg=30)
    m = model_stairs(c.points, c.labels)
    assert m.correction_method == "tread_riser"
    np.testing.assert_allclose(m.riser_normal, -c.R_true[2], atol=1e-6)


def test_forced_pca_ignores_risers():
    c = analytic_stair_cloud(yaw_deg=20)
    m = model_stairs(c.points, c.labels, cfg=ModelingConfig(correction="pca"))
    assert m.correction_method == "pca" and m.riser_normal is None
    assert abs(m.step_depth_m - GOING) < 1e-6


def test_tread_riser_without_riser_aligns_tread_only():
    c = analytic_stair_cloud(risers=False, yaw_deg=25, pitch_deg=30)
    m = model_stairs(c.points, c.labels, cfg=ModelingConfig(correction="tread_riser"))
    assert m.correction_method == "tread" and any("no riser" in n for n in m.notes)
    np.testing.assert_allclose(m.R @ c.up, [0, -1, 0], atol=1e-9)
    # Heights are right once up is aligned; the pairs' depth keeps the yaw error d*cos(yaw)
    # (the frame is not turned to the flight), and so, in part, does the global fit's: the
    # nosings, slanted in that frame, are read across the treads' joint width
    assert abs(m.step_height_m - RISE) < 1e-6
    np.testing.assert_allclose(m.step_depths_m, GOING * math.cos(math.radians(25)), atol=1e-6)
    assert GOING * math.cos(math.radians(25)) - 1e-6 < m.step_depth_m < GOING


def test_gravity_correction():
    c = analytic_stair_cloud(yaw_deg=20, pitch_deg=40, noise_m=0.002)
    m = model_stairs(c.points, c.labels, up=c.up, cfg=ModelingConfig(correction="gravity"))
    assert m.correction_method == "gravity"
    np.testing.assert_allclose(m.up, c.up, atol=1e-12)
    assert abs(m.step_height_m - RISE) < 2e-3 and abs(m.step_depth_m - GOING) < 2e-3
    with pytest.raises(ValueError, match="up"):
        model_stairs(c.points, c.labels, cfg=ModelingConfig(correction="gravity"))


def test_descending():
    c = analytic_stair_cloud(approach="descending", yaw_deg=15, pitch_deg=40)
    m = model_stairs(c.points, c.labels)
    assert m.direction == "down" and m.num_treads == 5
    assert m.correction_method == "pca"  # back-facing risers are not seen
    assert abs(m.step_height_m - RISE) < 1e-6 and abs(m.step_depth_m - GOING) < 1e-6
    assert all(h > 0 for h in m.step_heights_m)
    for t in m.treads:
        assert t.normal @ c.up > 0.9999
    np.testing.assert_allclose(m.R, c.R_true, atol=1e-6)
    # z-up world cloud with the caller's up: same answer.
    pw = c.points @ c.T_world_cam[:3, :3].T + c.T_world_cam[:3, 3]
    w = model_stairs(pw, c.labels, up=[0.0, 0.0, 1.0])
    assert w.direction == "down" and abs(w.step_height_m - RISE) < 1e-6
    assert abs(w.step_depth_m - GOING) < 1e-6


# ----------------------------------------------------------------------------- equivariance

@pytest.mark.parametrize("correction", ["auto", "pca", "gravity"])
@pytest.mark.parametrize("noise", [0.0, 0.003])
def test_rigid_transform_equivariance(correction, noise):
    c = analytic_stair_cloud(yaw_deg=20, pitch_deg=35, noise_m=noise,
                             rng=np.random.default_rng(3))
    cfg = ModelingConfig(correction=correction)
    base = model_stairs(c.points, c.labels, up=c.up, cfg=cfg, rng=np.random.default_rng(7))
    rng = np.random.default_rng(11)
    for _ in range(4):
        q = _random_rotation(rng)
        t = rng.uniform(-5, 5, 3)
        m = model_stairs(c.points @ q.T + t, c.labels, up=q @ c.up, cfg=cfg,
                         rng=np.random.default_rng(7))
        assert m.correction_method == base.correction_method
        assert m.num_treads == base.num_treads
        for a, b in zip(base.treads, m.treads):
            np.testing.assert_allclose(b.center, q @ a.center + t, atol=1e-9)
            np.testing.assert_allclose(b.normal, q @ a.normal, atol=1e-9)
            assert b.num_inliers == a.num_inliers
        np.testing.assert_allclose(m.R, base.R @ q.T, atol=1e-9)  # R' = R Q^T
        # (1e-8 m: rounding of frames moved by up to 5 m)
        np.testing.assert_allclose(m.centers_corrected - m.centers_corrected[0],
                                   base.centers_corrected - base.centers_corrected[0], atol=1e-8)
        assert m.step_height_m == pytest.approx(base.step_height_m, rel=1e-6)
        assert m.step_depth_m == pytest.approx(base.step_depth_m, rel=1e-6)


# ----------------------------------------------------------------------------- grouping

def test_shared_tread_normals_beat_each_treads_own_fit():
    """Sparse, noisy treads: each tread's own plane tilts; the pooled up is reported for
    every tread (`normal`) and is closer to the truth; `fit_normal` holds the own fits."""
    c = analytic_stair_cloud(noise_m=0.01, points_per_tread=60, yaw_deg=15, grid=False,
                             rng=np.random.default_rng(4))
    shared = model_stairs(c.points, c.labels)
    assert shared.num_treads == 5

    def angles(normals):
        return np.degrees(np.arccos(np.clip(np.asarray(normals) @ c.up, -1, 1)))

    for t in shared.treads:
        np.testing.assert_allclose(t.normal, shared.up, atol=1e-12)
        assert abs(t.offset + shared.up @ t.center) < 1e-12
    own = angles([t.fit_normal for t in shared.treads])
    assert angles([shared.up])[0] < 0.5 * own.mean() and own.max() > 2.0
    # no correction (the paper's uncorrected baseline): there is no shared axis to report
    none = model_stairs(c.points, c.labels, cfg={"correction": "none"})
    for t in none.treads:
        np.testing.assert_array_equal(t.normal, t.fit_normal)


def _stereo_strip(rng, n=300, depth_m=0.05, sigma_disp=0.003):
    """A floor strip 1.2 m below a level camera (optical frame: y down), 2.5-2.55 m ahead,
    1 m wide: what a descending view sees of a tread below a nosing. Each point moves along
    its ray by Gaussian noise of sigma_disp (1/m) on 1/z, a stereo camera's error."""
    p = np.c_[rng.uniform(-0.5, 0.5, n), np.full(n, 1.2), rng.uniform(2.5, 2.5 + depth_m, n)]
    w = 1.0 / p[:, 2]
    return p * (w / (w + rng.normal(0.0, sigma_disp, n)))[:, None]


def test_disparity_refit_is_unbiased_where_the_euclidean_one_tilts():
    tilt = {"euclidean": [], "disparity": []}
    for seed in range(20):
        pts = _stereo_strip(np.random.default_rng(seed))
        for space in tilt:
            f = fit_plane(pts, dist_m=0.01, iters=100, rng=np.random.default_rng(0), space=space)
            tilt[space].append(np.degrees(np.arccos(abs(f.normal[1]))))
        assert f.core is not None and set(f.core) <= set(range(len(pts)))
    # measured: euclidean 16.5 deg mean (the slab tilts towards the rays), disparity 2.5
    assert np.mean(tilt["euclidean"]) > 12.0
    assert np.mean(tilt["disparity"]) < 4.0


def test_disparity_refit_exact_on_a_clean_plane_and_its_errors():
    pts = _stereo_strip(np.random.default_rng(0), sigma_disp=0.0)
    f = fit_plane(pts, dist_m=0.01, iters=100, rng=np.random.default_rng(0), space="disparity")
    assert f.num_inliers == len(pts) and abs(abs(f.normal[1]) - 1) < 1e-9
    assert abs(abs(f.offset) - 1.2) < 1e-9 and f.rms_m < 1e-9
    np.testing.assert_allclose(f.center, pts.mean(axis=0), atol=1e-9)
    with pytest.raises(ValueError, match="z > 0"):
        fit_plane(pts - [0, 0, 3.0], dist_m=0.01, iters=10, rng=np.random.default_rng(0),
                  space="disparity")
    with pytest.raises(ValueError, match="space must be"):
        fit_plane(pts, dist_m=0.01, iters=10, rng=np.random.default_rng(0), space="polar")


def test_plane_space_auto_follows_the_frame():
    c = analytic_stair_cloud(disparity_noise=0.003, floor=False, rng=np.random.default_rng(1))
    assert (c.points[:, 2] > 0).all()

    def normals(m):
        return np.array([t.fit_normal for t in m.treads])

    disp = model_stairs(c.points, c.labels, cfg={"plane_space": "disparity"})
    eucl = model_stairs(c.points, c.labels, cfg={"plane_space": "euclidean"}, up=c.up)
    assert not np.allclose(normals(disp), normals(eucl))
    # no up: the camera frame by the docstring's contract -> disparity
    np.testing.assert_array_equal(normals(model_stairs(c.points, c.labels)), normals(disp))
    # an up (any frame) -> euclidean, unless the caller says it is the camera frame
    np.testing.assert_array_equal(normals(model_stairs(c.points, c.labels, up=c.up)),
                                  normals(eucl))
    told = model_stairs(c.points, c.labels, up=c.up, camera_frame=True)
    np.testing.assert_array_equal(normals(told), normals(
        model_stairs(c.points, c.labels, up=c.up, cfg={"plane_space": "disparity"},
                     camera_frame=True)))
    with pytest.raises(ValueError, match="camera_frame=False"):
        model_stairs(c.points, c.labels, up=c.up, cfg={"plane_space": "disparity"})
    # points behind the camera: not a depth camera's cloud
    behind = analytic_stair_cloud(**POSES[2])  # its floor reaches behind the camera
    assert (behind.points[:, 2] <= 0).any()
    m = model_stairs(behind.points, behind.labels)
    assert any("z <= 0" in n for n in m.notes) and m.num_treads == 5
    with pytest.raises(ValueError, match="z > 0"):
        model_stairs(behind.points, behind.labels, cfg={"plane_space": "disparity"})


@pytest.mark.parametrize("approach, tol", [
    ("ascending", dict(fit_deg=0.5, h_m=0.001, up_deg=0.2)),      # measured 0.26, 0.0002, 0.06
    ("descending", dict(fit_deg=3.5, h_m=0.012, up_deg=2.5))])   # measured 3.06, 0.0102, 1.87
def test_stereo_noise_disparity_recovers_the_stair(approach, tol):
    """Stereo-like noise (sigma 0.003 / m on 1/z: 9-37 mm along the rays at 1.7-3.5 m): the
    disparity fits' tread normals, h and up axis within `tol` (descending views see each
    tread as a strip behind the nosing above: looser); euclidean fits tilt twice as much."""
    err = {"euclidean": [], "disparity": []}
    for seed in range(3):
        c = analytic_stair_cloud(approach=approach, disparity_noise=0.003, floor=False,
                                 cam_distance_m=1.2, pitch_deg=35, points_per_tread=400,
                                 grid=False, rng=np.random.default_rng(seed))
        for space in err:
            m = model_stairs(c.points, c.labels, cfg={"plane_space": space}, camera_frame=True,
                             up=c.up)
            assert m.num_treads == 5 and m.direction == c.direction
            fit = np.degrees(np.arccos(np.clip([t.fit_normal @ c.up for t in m.treads], -1, 1)))
            err[space].append(fit.mean())
            if space == "disparity":
                assert fit.max() < tol["fit_deg"], fit
                assert abs(m.step_height_m - RISE) < tol["h_m"]
                assert np.degrees(np.arccos(min(1.0, m.up @ c.up))) < tol["up_deg"]
    assert np.mean(err["disparity"]) < 0.5 * np.mean(err["euclidean"]), err


def test_disparity_fit_degenerate_and_config_checks():
    from simstairs.modeling.planes import disparity_normal, refit_plane_disparity

    # a plane through the camera (x = 0) is seen edge-on: its pixels are collinear
    rng = np.random.default_rng(0)
    edge = np.c_[np.zeros(200), rng.uniform(-1, 1, 200), rng.uniform(1, 3, 200)]
    assert refit_plane_disparity(edge, np.arange(200), 0.01) is None
    assert disparity_normal(edge) is None
    c = analytic_stair_cloud()
    with pytest.raises(ValueError, match="camera_frame must be"):
        model_stairs(c.points, c.labels, camera_frame="yes")


def test_find_riser_called_directly_with_the_default_config():
    """plane_space "auto" is resolved by model_stairs; find_riser called on its own (any
    frame) fits euclidean planes and finds riser 1."""
    from simstairs.modeling.correction import find_riser

    c = analytic_stair_cloud(rng=np.random.default_rng(2))
    up = c.up / np.linalg.norm(c.up)
    centres = c.tread_centers
    f = centres[1] - centres[0]
    f = f - (f @ up) * up
    f /= np.linalg.norm(f)
    lat_axis = np.cross(up, f)
    lateral = np.array([[(c.points[c.labels == k] @ lat_axis).min(),
                         (c.points[c.labels == k] @ lat_axis).max()] for k in range(1, 6)])
    r = find_riser(c.points[c.labels == 0], centres, np.arange(1, 6), lateral, up, f,
                   cfg=ModelingConfig(), rng=np.random.default_rng(0))
    assert r is not None and -(r.normal @ f) > 0.999


def test_pooled_up_ignores_a_tilted_nearest_tread():
    """Two near 'treads' 25 deg off (a ramp, a patch of wall) and four level ones: the
    pooled up is the level treads', not the nearest's."""
    from simstairs.modeling.correction import stair_up

    level = np.array([0.0, -1.0, 0.0])
    t = np.radians(25.0)
    tilted = np.array([np.sin(t), -np.cos(t), 0.0])
    normals = np.array([tilted, tilted] + [level] * 4)
    rng = np.random.default_rng(0)

    def scatter(n, m=200):  # a plane patch with normal n
        a = np.cross(n, [0.0, 0.0, 1.0])
        b = np.cross(n, a)
        x = rng.uniform(-0.5, 0.5, (m, 1)) * a + rng.uniform(-0.15, 0.15, (m, 1)) * b
        return x.T @ x

    scatters = np.array([scatter(n) for n in normals])
    for weights in (None, np.full(6, 200.0)):
        u = stair_up(normals, scatters, 10.0, weights)
        assert u @ level > np.cos(np.radians(0.01)), u
    # equal support: the nearest group wins
    two = np.array([tilted, level])
    assert stair_up(two, scatters[[0, 2]], 10.0, np.ones(2)) @ tilted > 0.9999


def test_merged_labels_are_split_and_renumbered():
    for approach in ("ascending", "descending"):
        c = analytic_stair_cloud(approach=approach, yaw_deg=10)
        lab = c.labels.copy()
        lab[lab == 3] = 2
        lab[lab > 3] -= 1  # labels now 1, 2 (two treads), 3, 4
        m = model_stairs(c.points, lab)
        assert m.num_treads == 5, approach
        assert [t.index for t in m.treads] == [1, 2, 3, 4, 5]
        assert [t.label for t in m.treads] == [1, 2, 2, 3, 4]
        assert any("split" in n for n in m.notes)
        assert abs(m.step_height_m - RISE) < 1e-6 and abs(m.step_depth_m - GOING) < 1e-6
        np.testing.assert_allclose(m.treads[2].center, c.tread_centers[2], atol=1e-9)


def test_partly_visible_tread_biases_pairs_median_absorbs_it():
    # Descending stairs hide the front of each lower tread under the nosing above. Keep only
    # the far half of tread 2: its visible centre moves going/4 forward, so Eq. 5 over the
    # visible centres gives d + going/4 for pair (1, 2) and d - going/4 for (2, 3), exactly
    # (the paper's method, kept on purpose); the median over the 4 pairs is unaffected.
    c = analytic_stair_cloud(approach="descending", yaw_deg=10)
    forward = (c.points - c.tread_centers[1]) @ c.R_true[2]
    keep = (c.labels != 2) | (forward > 0)
    m = model_stairs(c.points[keep], c.labels[keep], cfg={"estimator": "paper"})
    np.testing.assert_allclose(m.step_depths_m, [GOING * 1.25, GOING * 0.75, GOING, GOING],
                               atol=1e-6)
    np.testing.assert_allclose(m.step_heights_m, RISE, atol=1e-6)
    assert abs(m.step_depth_m - GOING) < 1e-6
    # nosing edges: the half that stays holds tread 2's nosing (it faces the lower steps),
    # so every edge pair and the global fit are exact
    e = model_stairs(c.points[keep], c.labels[keep])
    np.testing.assert_allclose(e.step_depths_edge_m, GOING, atol=1e-6)
    assert abs(e.step_depth_m - GOING) < 1e-6
    # and hiding the half with the nosing moves only the two pairs around tread 2
    hide_nosing = model_stairs(c.points[~keep | (c.labels != 2)], c.labels[~keep | (c.labels != 2)])
    assert abs(hide_nosing.step_depth_m - GOING) < 1e-6


def test_a_label_cut_is_not_taken_for_the_nosing(monkeypatch):
    # A descent's first two treads; tread 1 labelled only over the near 30 % of its depth
    # (the rest of its points stay in the cloud, unlabelled): its labelled far edge, where
    # a descent sees the nosing, is a cut of the label, and the surface going on past it
    # puts the nosing where the tread ends.
    from simstairs.modeling import model as model_mod

    c = analytic_stair_cloud(approach="descending", yaw_deg=15, noise_m=0.002,
                             rng=np.random.default_rng(2))
    forward = (c.points - c.tread_centers[0]) @ c.R_true[2]
    lab = np.where(c.labels <= 2, c.labels, 0)
    lab[(lab == 1) & (forward > -0.2 * GOING)] = 0
    m = model_stairs(c.points, lab)
    assert abs(m.step_depth_m - GOING) < 0.01 and abs(m.step_height_m - RISE) < 0.005
    monkeypatch.setattr(model_mod, "EDGE_MIN_REACH_M", np.inf)  # the label's edge taken
    cut = model_stairs(c.points, lab)
    assert abs(cut.step_depth_m - GOING) > 0.03


def test_no_rise_in_the_priors_gives_no_model():
    # Two labels on the two halves of one tread: no two treads a plausible rise apart. The
    # global fit answers nothing (the treads stay); the paper's pairs still give h = 0.
    c = analytic_stair_cloud()
    lateral = (c.points - c.tread_centers[0]) @ c.R_true[0]
    lab = np.where(c.labels == 1, np.where(lateral < 0, 1, 2), 0)
    m = model_stairs(c.points, lab)
    assert m.step_height_m is None and m.step_depth_m is None and m.num_treads == 2
    assert "plausible rise" in m.reason
    paper = model_stairs(c.points, lab, cfg={"estimator": "paper"})
    assert paper.step_height_m is not None and paper.step_height_m < 0.01


def test_missing_step_uses_index_difference():
    c = analytic_stair_cloud()
    lab = c.labels.copy()
    lab[lab == 3] = 0
    # (completion would find tread 3's points again: test_completion_... covers that)
    m = model_stairs(c.points, lab, cfg={"refine": [{"name": "grow"}]})
    assert m.pairs == ((1, 2), (2, 4), (4, 5))
    np.testing.assert_allclose(m.step_heights_m, RISE, atol=1e-9)
    np.testing.assert_allclose(m.step_depths_m, GOING, atol=1e-9)


def test_small_groups_dropped():
    c = analytic_stair_cloud()
    pts = np.vstack([c.points, [[0.0, 0.0, 3.0]] * 5])
    lab = np.concatenate([c.labels, np.full(5, 6)])
    m = model_stairs(pts, lab)
    assert m.num_treads == 5 and any("[6] dropped" in n for n in m.notes)


def test_group_by_label_and_split_units():
    groups, dropped = group_by_label(np.array([0, 2, 2, 1, 2, 3, 0]), min_points=2)
    assert [g[0] for g in groups] == [2] and dropped == [1, 3]
    np.testing.assert_array_equal(groups[0][1], [1, 2, 4])
    rng = np.random.default_rng(0)
    h = np.concatenate([rng.normal(0, 0.003, 500), rng.normal(0.17, 0.003, 300),
                        rng.uniform(0, 0.17, 6)])  # stray points inside the gap
    pieces = split_by_height(h, gap_m=0.05, min_points=30)
    assert len(pieces) == 2 and sum(p.size for p in pieces) == h.size  # strays included
    assert np.isin(np.arange(500), pieces[0]).all()
    assert np.isin(np.arange(500, 800), pieces[1]).all()
    assert h[pieces[0]].max() < h[pieces[1]].min()
    one = split_by_height(rng.normal(0, 0.01, 800), gap_m=0.05, min_points=30)
    assert len(one) == 1 and one[0].size == 800
    spread = split_by_height(np.concatenate([rng.normal(0, 0.003, 800),
                                             rng.uniform(-1, 1, 200)]), 0.05, 30)
    assert len(spread) == 1  # uniform outliers are not a tread


@pytest.mark.parametrize("method", ["numpy",
                                    pytest.param("open3d", marks=pytest.mark.requires_open3d)])
@pytest.mark.parametrize("n", [500, 3000])
def test_fit_plane_robust(method, n):
    rng = np.random.default_rng(n)
    q = _random_rotation(rng)
    pts = np.c_[rng.uniform(-0.5, 0.5, n), rng.uniform(-0.15, 0.15, n), rng.normal(0, 0.003, n)]
    k = n // 5
    pts[:k] = rng.uniform(-0.5, 0.5, (k, 3))
    pts = pts @ q.T + [0.3, -0.2, 2.0]
    fit = fit_plane(pts, dist_m=0.01, iters=100, rng=rng, method=method)
    assert abs(fit.normal @ q[:, 2]) > math.cos(math.radians(0.5))
    true_inl = np.arange(k, n)
    assert np.isin(true_inl, fit.inliers).mean() > 0.99
    assert fit_plane(pts[:2], dist_m=0.01, iters=10, rng=rng) is None


# ----------------------------------------------------------------------------- output / bad input

def test_json_and_determinism():
    c = analytic_stair_cloud(noise_m=0.003)
    a = model_stairs(c.points, c.labels)
    b = model_stairs(c.points, c.labels)
    assert a.step_height_m == b.step_height_m and a.step_depth_m == b.step_depth_m
    d = json.loads(json.dumps(a.to_json_dict(), allow_nan=False))
    for key in ("num_treads", "step_height_m", "step_depth_m", "step_heights_m",
                "step_depths_m", "treads", "correction", "timing_s", "reason"):
        assert key in d
    assert set(d["correction"]) >= {"method", "R"} and len(d["correction"]["R"]) == 3
    assert set(d["treads"][0]) >= {"index", "center", "normal", "num_points", "inlier_ratio"}
    assert set(a.timing_s) >= {"grouping", "plane_fit", "correction", "params", "total"}
    assert len(a.navigation) == 5 and a.navigation[0][0] is a.treads[0].center


def _assert_no_nan_json(m: StairModel) -> dict:
    return json.loads(json.dumps(m.to_json_dict(), allow_nan=False))


def test_empty_cloud():
    for pts, lab in ((np.zeros((0, 3)), np.zeros(0, dtype=int)), ([], [])):
        m = model_stairs(pts, lab)
        assert m.num_treads == 0 and m.reason == "empty cloud"
        assert m.step_height_m is None and m.direction == "unknown"
        _assert_no_nan_json(m)


def test_all_labels_zero():
    c = analytic_stair_cloud()
    m = model_stairs(c.points, np.zeros(len(c.points), dtype=int))
    assert m.num_treads == 0 and m.reason == "no step labels"
    m = model_stairs(c.points[:10], np.ones(10, dtype=int))
    assert m.num_treads == 0 and "points" in m.reason
    _assert_no_nan_json(m)


def test_single_tread():
    c = analytic_stair_cloud()
    keep = c.labels <= 1
    m = model_stairs(c.points[keep], c.labels[keep])
    assert m.num_treads == 1 and m.reason == "single tread: height and depth undefined"
    assert m.step_height_m is None and m.step_depth_m is None and m.step_heights_m == ()
    np.testing.assert_allclose(m.treads[0].center, c.tread_centers[0], atol=1e-9)
    d = _assert_no_nan_json(m)
    assert d["step_height_m"] is None and d["num_treads"] == 1
    # The in-plane PCA still finds the tread's going axis.
    np.testing.assert_allclose(m.R, c.R_true, atol=1e-6)


def test_float_labels_with_whole_values_accepted():
    c = analytic_stair_cloud()
    m = model_stairs(c.points, c.labels.astype(np.float32))
    assert abs(m.step_height_m - RISE) < 1e-6


@pytest.mark.parametrize("points, labels, match", [
    (np.array([[0.0, 0.0, np.nan], [1.0, 0.0, 0.0]]), [1, 1], r"points must be finite.*row 0"),
    (np.array([[0.0, 0.0, 1.0], [np.inf, 0.0, 0.0]]), [1, 1], r"points must be finite.*row 1"),
    (np.zeros((4, 2)), [1, 1, 1, 1], r"points must have shape \(N, 3\); got shape \(4, 2\)"),
    (np.zeros(4), [1, 1, 1, 1], r"points must have shape \(N, 3\); got shape \(4,\)"),
    (np.zeros((4, 3)), [1, 1, 1], r"labels .*4 rows.*\(3,\)"),
    (np.zeros((2, 3)), [[1], [1]], r"labels must have shape \(N,\); got shape \(2, 1\)"),
    (np.zeros((2, 3)), [1.5, 1.0], r"labels must be integers; got non-integer value 1.5"),
    (np.zeros((2, 3)), ["a", "b"], r"labels must be integers; got dtype <U1"),
    (np.zeros((2, 3)), [True, False], r"labels must be integers; got dtype bool"),
    (np.zeros((2, 3)), [1, -1], r"labels must be >= 0; got -1"),
    ([["a", "b", "c"]], [1], r"points must be a numeric"),
])
def test_bad_input_raises(points, labels, match):
    with pytest.raises(ValueError, match=match):
        model_stairs(points, labels)


def test_bad_up_cfg_rng():
    pts, lab = np.zeros((3, 3)), [0, 0, 0]
    with pytest.raises(ValueError, match=r"up must have shape \(3,\); got shape \(2,\)"):
        model_stairs(pts, lab, up=[0, 1])
    with pytest.raises(ValueError, match="up must be a finite non-zero"):
        model_stairs(pts, lab, up=[0, 0, 0])
    with pytest.raises(ValueError, match="plane_method.*'ransac'"):
        ModelingConfig(plane_method="ransac")
    with pytest.raises(ValueError, match="min_points"):
        ModelingConfig(min_points=0)
    with pytest.raises(ValueError, match="unknown ModelingConfig fields"):
        model_stairs(pts, lab, cfg={"min_pts": 3})
    with pytest.raises(ValueError, match="rng must be a numpy.random.Generator"):
        model_stairs(pts, lab, rng=42)
    cfg = ModelingConfig()
    cfg.correction = "magic"  # plain dataclass: mutation is caught at use
    with pytest.raises(ValueError, match="correction"):
        model_stairs(pts, lab, cfg=cfg)


def test_structured_config_via_omegaconf():
    omegaconf = pytest.importorskip("omegaconf")
    conf = omegaconf.OmegaConf.structured(ModelingConfig)
    conf.plane_dist_m = 0.02
    c = analytic_stair_cloud()
    m = model_stairs(c.points, c.labels, cfg=conf)
    assert abs(m.step_height_m - RISE) < 1e-6
    with pytest.raises(Exception):
        conf.ransac_iters = "many"  # the schema's types are enforced


def test_growing_completes_a_partly_labelled_tread():
    # A net labels the right 0.6 m of a 2 m wide tread 3 only: its centre is 0.7 m beside
    # the tread's. Growing takes the rest of the tread back (same plane, connected across);
    # the side walls' and risers' points near the tread's height barely move it.
    c = analytic_stair_cloud(width_m=2.0, yaw_deg=15, walls=True)
    lateral = (c.points - c.tread_centers[2]) @ c.R_true[0]
    lab = c.labels.copy()
    lab[(lab == 3) & (lateral < 0.4)] = 0
    off = model_stairs(c.points, lab, cfg={"refine": [{"name": "complete"}]})
    on = model_stairs(c.points, lab)
    t_off, t_on = off.treads[2], on.treads[2]
    assert t_off.num_grown == 0 and (t_off.center - c.tread_centers[2]) @ c.R_true[0] > 0.65
    assert t_on.num_grown > 0.6 * np.sum(c.labels == 3)
    assert np.linalg.norm(t_on.center - c.tread_centers[2]) < 0.005
    assert t_on.extent_m[1] > 1.9 > t_off.extent_m[1]
    for t, centre in zip(on.treads, c.tread_centers):
        assert np.linalg.norm(t.center - centre) < 0.005
    assert abs(on.step_height_m - RISE) < 1e-3 and abs(on.step_depth_m - GOING) < 1e-3
    assert on.to_json_dict()["treads"][2]["num_grown"] == t_on.num_grown
    assert "grow" in on.timing_s and "grow" not in off.timing_s
    # labelled across, a tread does not grow over its side walls' points in the band
    full = model_stairs(c.points, c.labels)
    assert [t.num_grown for t in full.treads] == [0] * 5
    with pytest.raises(ValueError, match="GrowConfig.min_extension_m must be a finite number >= 0, "
                       "got -1"):
        ModelingConfig(refine=[{"name": "grow", "min_extension_m": -1}])


def test_grow_treads_band_connectivity_forward_extent_and_nearer_plane():
    from simstairs.modeling.growing import grow_treads

    rng = np.random.default_rng(0)
    # camera-free frame: R = identity (x lateral, y down, z forward); a tread at y = 0
    # seeded on x in [0, 0.5], z in [0, 0.3]; free points around it
    seed = np.c_[rng.uniform(0, 0.5, 200), np.zeros(200), rng.uniform(0, 0.3, 200)]
    same = np.c_[rng.uniform(0.5, 1.0, 200), rng.normal(0, 0.005, 200), rng.uniform(0.02, 0.28, 200)]
    gap = np.c_[rng.uniform(1.3, 1.6, 50), np.zeros(50), rng.uniform(0, 0.3, 50)]    # 0.3 m away
    ahead = np.c_[rng.uniform(0, 0.5, 50), np.zeros(50), rng.uniform(0.4, 0.9, 50)]  # forward
    off_plane = np.c_[rng.uniform(0.5, 1.0, 50), np.full(50, 0.03), rng.uniform(0.02, 0.28, 50)]
    pts = np.concatenate([seed, same, gap, ahead, off_plane])
    free = np.arange(len(pts)) >= 200
    down = np.array([0.0, 1.0, 0.0])  # normal . p + offset = 0 with normal = y: y = -offset
    kw = dict(band_m=0.02, cell_m=0.08, forward_margin_m=0.0)
    (g,) = grow_treads(pts, free, [np.arange(200)], [(down, 0.0)], np.eye(3), **kw)
    assert set(g.tolist()) == set(range(200, 400))  # the coplanar, connected, in-extent ones
    # a second plane 1.5 cm below takes the points nearer to it
    pts2 = np.concatenate([pts, seed + [0, 0.015, 0]])
    free2 = np.r_[free, np.zeros(200, bool)]
    g1, g2 = grow_treads(pts2, free2, [np.arange(200), np.arange(550, 750)],
                         [(down, 0.0), (down, -0.015)], np.eye(3), **kw)
    assert not set(g1.tolist()) & set(g2.tolist())
    y = pts2[:, 1]
    assert (np.abs(y[g1]) <= np.abs(y[g1] - 0.015)).all()
    assert (np.abs(y[g2] - 0.015) <= np.abs(y[g2])).all()
    assert len(g1) + len(g2) == 200 + 50  # the plane at 1.5 cm also reaches off_plane
    with pytest.raises(ValueError, match="GrowConfig.cell_m must be a finite number > 0, got 0"):
        ModelingConfig(refine=[{"name": "grow", "cell_m": 0}])
    with pytest.raises(ValueError, match=r"refine\[0\].name must be one of"):
        ModelingConfig(refine=[{"name": "smooth"}])
    with pytest.raises(ValueError, match=r"unknown field\(s\) \['grow_band'\]"):
        ModelingConfig(refine=[{"name": "grow", "grow_band": 0.1}])
    with pytest.raises(ValueError, match="more than once"):
        ModelingConfig(refine=[{"name": "grow"}, {"name": "grow"}])
    with pytest.raises(ValueError, match="GrowConfig.forward_margin_m must be a finite number >= 0, "
                       "got -0.1"):
        ModelingConfig(refine=[{"name": "grow", "forward_margin_m": -0.1}])


def test_given_up_replaces_a_treads_up_that_is_far_off():
    # An IMU's up is about a degree off; a tread fit more than up_max_dev_deg (5) from it
    # has failed, and the given up is used. Here the treads are exact and the given up is
    # what is off: 2 deg is combined with the treads' up by inverse variance (exact treads
    # have none: their up stays), 10 deg is taken as given.
    c = analytic_stair_cloud(yaw_deg=10)
    axis = np.cross(c.up, c.R_true[2])
    axis /= np.linalg.norm(axis)

    def tilted(deg):
        a = np.radians(deg)
        return np.cos(a) * c.up + np.sin(a) * np.cross(axis, c.up)

    near = model_stairs(c.points, c.labels, up=tilted(2.0))
    assert near.up @ c.up > np.cos(np.radians(1e-4)) and abs(near.step_height_m - RISE) < 1e-6
    assert not any("up_max_dev_deg" in n for n in near.notes)
    far = model_stairs(c.points, c.labels, up=tilted(10.0))
    assert far.up @ tilted(10.0) > np.cos(np.radians(1e-4))
    assert any("from the given up" in n for n in far.notes)
    off = model_stairs(c.points, c.labels, up=tilted(10.0), cfg={"up_max_dev_deg": 0})
    assert off.up @ c.up > np.cos(np.radians(1e-4))
    with pytest.raises(ValueError, match="up_max_dev_deg must be in"):
        ModelingConfig(up_max_dev_deg=95)


def test_a_floor_in_view_corrects_an_imus_up_too():
    # Sparse noisy treads (150 points, 1 cm noise), an IMU up 1 deg off, the floor in
    # view: the floor's normal (a wide level surface) is combined with the treads' and the
    # IMU's, so over four clouds the up ends nearer the truth than with the floor cut out
    # (where only the IMU corrects the treads). Measured: 0.24 against 0.35 deg.
    errs = {True: [], False: []}
    for seed in range(4):
        c = analytic_stair_cloud(yaw_deg=10, noise_m=0.01, points_per_tread=150, grid=False,
                                 rng=np.random.default_rng(seed))
        axis = np.cross(c.up, c.R_true[0])
        axis /= np.linalg.norm(axis)
        imu = np.cos(np.radians(1.0)) * c.up + np.sin(np.radians(1.0)) * np.cross(axis, c.up)
        floor = (c.labels == 0) & (np.abs(c.points @ c.up + 1.2) < 0.04)  # 1.2 m below
        for with_floor in (True, False):
            keep = np.ones(len(c.points), bool) if with_floor else ~floor
            m = model_stairs(c.points[keep], c.labels[keep], up=imu, camera_frame=True)
            errs[with_floor].append(np.degrees(np.arccos(np.clip(m.up @ c.up, -1, 1))))
            assert abs(m.step_height_m - RISE) < 0.005
    assert np.mean(errs[True]) < 0.8 * np.mean(errs[False])


def test_completion_finds_a_missed_step_one_and_a_gap():
    # Labels as a net + ordering give them when step 1 (a low, near step) was called floor:
    # steps 2..5 numbered 1..4. With the camera's height known the first labelled tread is
    # two rises above the stand surface: step 1 is looked for where the flight puts it.
    c = analytic_stair_cloud(noise_m=0.002, rng=np.random.default_rng(3))
    shifted = np.where(c.labels > 1, c.labels - 1, 0)
    kw = dict(up=c.up, camera_frame=True)
    m = model_stairs(c.points, shifted, cam_height_m=1.2, **kw)
    assert m.num_treads == 5 and [t.label for t in m.treads] == [0, 1, 2, 3, 4]
    assert any("completion" in n for n in m.notes) and "complete" in m.timing_s
    for t, centre in zip(m.treads, c.tread_centers):
        assert np.linalg.norm(t.center - centre) < 0.01
    assert abs(m.step_height_m - RISE) < 0.003 and abs(m.step_depth_m - GOING) < 0.005
    # without the camera height nothing says a step is missing before the first
    assert model_stairs(c.points, shifted, **kw).num_treads == 4
    # a gap (tread 3 unlabelled) is filled without it
    gap = np.where(c.labels == 3, 0, c.labels)
    g = model_stairs(c.points, gap, **kw)
    assert [t.index for t in g.treads] == [1, 2, 3, 4, 5] and g.treads[2].label == 0
    assert np.linalg.norm(g.treads[2].center - c.tread_centers[2]) < 0.01
    off = model_stairs(c.points, gap, cfg={"refine": [{"name": "grow"}]}, **kw)
    assert [t.index for t in off.treads] == [1, 2, 4, 5]
    # a wrong height claiming step 1 is missing: there lies the floor, which runs on
    # towards the robot, so no tread is made of it
    wrong = model_stairs(c.points, c.labels, cam_height_m=1.2 + RISE, **kw)
    assert [t.label for t in wrong.treads] == [1, 2, 3, 4, 5]
    # without the run-on check the surface-depth check (StairPriors) still keeps it out
    loose = model_stairs(c.points, c.labels, cam_height_m=1.2 + RISE,
                         cfg={"refine": [{"name": "complete", "front_m": 0}]}, **kw)
    assert loose.treads[0].label == 1
    with pytest.raises(ValueError, match="cam_height_m must be a finite height > 0"):
        model_stairs(c.points, c.labels, cam_height_m=-1.0)
    with pytest.raises(ValueError, match="CompleteConfig.front_frac must be a finite number >= 0, "
                       "got -0.5"):
        ModelingConfig(refine=[{"name": "complete", "front_frac": -0.5}])


def test_partly_labelled_treads_do_not_turn_the_ascent_axis():
    # Open risers (PCA of the centres gives the ascent axis) and each tread k labelled only
    # right of a cut that moves 0.15 m per step across the 2 m width: the centres drift
    # 0.075 m sideways per 0.3 m going, a line 14 deg off the flight. The treads' own shape
    # (shallow along the flight) keeps the true axis.
    c = analytic_stair_cloud(width_m=2.0, risers=False, yaw_deg=20, noise_m=0.002,
                             rng=np.random.default_rng(4))
    lab = c.labels.copy()
    for k in range(1, 6):
        lateral = (c.points - c.tread_centers[k - 1]) @ c.R_true[0]
        lab[(lab == k) & (lateral < -1.0 + 0.15 * k)] = 0
    base = {"refine": []}
    off = model_stairs(c.points, lab, cfg={**base, "estimator": "paper"})
    on = model_stairs(c.points, lab, cfg=base)
    assert off.correction_method == on.correction_method == "pca"
    ang = lambda m: np.degrees(np.arccos(np.clip(m.R[2] @ c.R_true[2], -1, 1)))
    # the nosing edges give the axis either way; the centres' line alone is turned
    assert ang(off) < 2 and ang(on) < 2
    assert any("nosing edges" in n for n in on.notes)
    from simstairs.modeling import correction

    cen = correction.centre_forward(np.array([t.center for t in on.treads]), -on.R[1])
    assert np.degrees(np.arccos(min(1.0, abs(cen @ c.R_true[2])))) > 10
    assert abs(on.step_depth_m - GOING) < 0.005 and abs(off.step_depth_m - GOING) < 0.005


def test_stack_overlap_tells_the_ascent_axis_from_the_lateral_one():
    from simstairs.modeling.model import stack_overlap

    rng = np.random.default_rng(0)
    up = np.array([0.0, 0.0, 1.0])
    # three treads 0.3 m deep along x, 1 m wide along y, each 0.17 m above the last
    treads = [np.c_[rng.uniform(0.3 * k, 0.3 * (k + 1), 500), rng.uniform(-0.5, 0.5, 500),
                    np.full(500, 0.17 * k)] for k in range(3)]
    along, across = stack_overlap(treads, up, np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]))
    assert along < 0.05 and across > 0.9
    # the order of the list does not matter (treads are taken in height order)
    assert stack_overlap(treads[::-1], up, np.array([1.0, 0.0, 0.0]))[0] < 0.05


def _two_patches(width_m: float):
    """Treads 2 and 3 of a stair yawed 20 deg, labelled only within a vertical strip of the
    image `width_m` wide (camera x; a close, narrow view): the strip's sides cut each tread
    along lines as straight as its nosing."""
    c = analytic_stair_cloud(yaw_deg=20, noise_m=0.002, rng=np.random.default_rng(1))
    lab = np.where(((c.labels == 2) | (c.labels == 3))
                   & (np.abs(c.points[:, 0] - 0.1) < width_m / 2), c.labels, 0)
    return c, lab


def test_narrow_tread_patches_keep_the_ascent_axis(monkeypatch):
    from simstairs.modeling import model as model_mod

    c, lab = _two_patches(0.2)
    m = model_stairs(c.points, lab)
    assert abs(m.step_depth_m - GOING) < 0.01 and abs(m.step_height_m - RISE) < 0.005
    # without the stacking test a cut side is read as the nosing
    monkeypatch.setattr(model_mod, "STACK_MARGIN", np.inf)
    off = model_stairs(c.points, lab)
    # (the centres then give a going outside StairPriors: no depth is reported)
    assert off.step_depth_m is None or abs(off.step_depth_m - GOING) > 0.1


def test_an_axis_without_a_going_gives_way_to_the_next_candidate(monkeypatch):
    from simstairs.modeling import model as model_mod

    c, lab = _two_patches(0.25)
    monkeypatch.setattr(model_mod, "STACK_MARGIN", np.inf)  # the first cue is taken first
    m = model_stairs(c.points, lab)
    assert any("ascent axis of rank 1 was taken" in n for n in m.notes)
    assert abs(m.step_depth_m - GOING) < 0.01 and abs(m.step_height_m - RISE) < 0.005
    assert m.fit.d_m is not None


def test_global_fit_a_nosing_moved_into_clutter_leaves_the_depth():
    # Three treads; tread 3 (the far one) is labelled only over 200 of its points, moved
    # 0.8 m further (a patch of clutter beyond the flight at its height): its nosing is off
    # the lattice's line and left out of d; its height stays on the lattice.
    c = analytic_stair_cloud(approach="ascending", num_steps=3)
    t3 = np.flatnonzero(c.labels == 3)
    moved = c.points.copy()
    moved[t3[:200]] += 0.8 * c.R_true[2]
    keep = (c.labels != 3) | np.isin(np.arange(len(c.labels)), t3[:200])
    cfg = {"refine": []}
    m = model_stairs(moved[keep], c.labels[keep], cfg=cfg)
    assert abs(m.step_depth_m - GOING) < 1e-6 and abs(m.step_height_m - RISE) < 1e-6
    assert m.fit.depth_inlier.tolist() == [True, True, False]
    assert m.fit.height_inlier.all()
    paper = model_stairs(moved[keep], c.labels[keep], cfg={**cfg, "estimator": "paper"})
    assert abs(paper.step_depth_m - GOING) > 0.3


def test_global_fit_numbers_a_missed_tread():
    # Treads 1, 2 and 4 labelled, tread 3 missed: the labels say 1, 2, 3 (a segmenter that
    # counts what it sees); the fit puts the third on integer 3 and h, d stay exact, where
    # the paper's pairs read two rises and two goings as one.
    c = analytic_stair_cloud(approach="ascending", num_steps=4)
    keep = c.labels != 3
    lab = c.labels[keep].copy()
    lab[lab == 4] = 3
    cfg = {"refine": [{"name": "grow"}]}
    m = model_stairs(c.points[keep], lab, cfg=cfg)
    assert [t.index for t in m.treads] == [1, 2, 4]
    assert abs(m.step_height_m - RISE) < 1e-6 and abs(m.step_depth_m - GOING) < 1e-6
    assert m.fit.n.tolist() == [0, 1, 3] and m.fit.h_se_m is not None
    paper = model_stairs(c.points[keep], lab, cfg={**cfg, "estimator": "paper"})
    assert abs(paper.step_height_m - RISE) > 0.05
    with pytest.raises(ValueError, match="estimator"):
        ModelingConfig(estimator="median")


@pytest.mark.parametrize("approach,height,pitch,dist", [("ascending", 1.0, 30.0, 1.0),
                                                        ("descending", 1.2, 45.0, 0.6)])
def test_worn_nosings_keep_rise_and_going(approach, height, pitch, dist):
    # Nosings worn round (2 cm): the rounded front is tread (labels), a few mm below the
    # top; the truth keeps the unworn treads. Clean sensor, exact labels.
    import dataclasses

    from simstairs.eval.regress import RegressView, case_viewpoint
    from simstairs.eval.truth import frame_truth
    from simstairs.procgen.spec import regular_spec
    from simstairs.sensor.config import sensor_preset
    from simstairs.sensor.pipeline import render_cloud

    spec = dataclasses.replace(regular_spec(num_steps=6, going_m=0.28), nosing_wear_m=0.02)
    view = RegressView("worn", approach, height, pitch, 0.0, 0.0, dist)
    cloud, r = render_cloud(spec, case_viewpoint(spec, view), sensor_preset("clean"), 10000,
                            np.random.default_rng(0))
    r.close()
    truth = frame_truth(cloud, 30)
    m = model_stairs(cloud.points, cloud.label.astype(np.int64), rng=np.random.default_rng(0))
    assert m.num_treads >= 4
    assert m.step_height_m == pytest.approx(truth.step_height_m, abs=0.003)
    assert m.step_depth_m == pytest.approx(truth.step_depth_m, abs=0.010)
