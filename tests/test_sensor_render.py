"""Rendering backends, viewpoints and labeled clouds against the analytic truth."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from simstairs.procgen.geometry import RISER, TREAD, build_geometry
from simstairs.procgen.spec import StairRanges, regular_spec, sample_spec
from simstairs.procgen.truth import stair_truth
from simstairs.sensor.camera import camera_preset, intrinsics
from simstairs.sensor.cloud import CloudError, make_cloud
from simstairs.sensor.config import sensor_preset
from simstairs.sensor.render import MujocoGLRenderer, MultiRayRenderer, scene_model
from simstairs.sensor.viewpoint import Viewpoint, ViewpointConfig, camera_pose, look_at, sample_viewpoint

INTR = intrinsics(camera_preset("d455"))


@pytest.fixture(scope="module")
def stair():
    spec = regular_spec(num_steps=6, rise_m=0.17, going_m=0.30, width_m=1.2, yaw_rad=0.4,
                        offset_xy_m=(0.3, -0.2), side_walls="left")
    geom = build_geometry(spec)
    return spec, geom, stair_truth(spec), scene_model(geom, INTR)


@pytest.fixture(scope="module")
def gl(stair):
    r = MujocoGLRenderer(stair[3])
    yield r
    r.close()


def _down_pose(point, height=1.0):
    T = np.eye(4)
    T[:3, :3] = np.stack([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]], axis=1)
    T[:3, 3] = np.asarray(point) + [0, 0, height]
    return T


@pytest.mark.parametrize("backend", ["mujoco", "multiray"])
def test_camera_one_metre_above_tread_sees_one_metre(stair, gl, backend):
    spec, geom, truth, sm = stair
    r = gl if backend == "mujoco" else MultiRayRenderer(sm)
    for k in (1, 3):
        out = r.render(_down_pose(truth.tread_center[k - 1], 1.0))
        cy, cx = INTR.height // 2, INTR.width // 2
        patch = out.depth_m[cy - 2:cy + 3, cx - 2:cx + 3]
        np.testing.assert_allclose(patch, 1.0, atol=1e-3)
        ids = out.geom_id[cy - 2:cy + 3, cx - 2:cx + 3]
        assert (sm.labels.cls_top[ids] == TREAD).all() and (sm.labels.step[ids] == k).all()


def test_backends_agree_pixel_for_pixel(stair, gl):
    spec, geom, truth, sm = stair
    mr = MultiRayRenderer(sm)
    for T in (look_at(truth.tread_center[0] + [-1.5 * math.cos(0.4), -1.5 * math.sin(0.4), 1.1],
                      truth.tread_center[2]),
              look_at(truth.tread_center[5] + [0.8 * math.cos(0.4), 0.8 * math.sin(0.4), 0.9],
                      truth.tread_center[1])):
        a, b = gl.render(T), mr.render(T)
        same = a.geom_id == b.geom_id
        # rasterisation and ray casting both sample pixel centres; only pixels whose centre
        # lies within float error of an edge may differ
        assert same.mean() > 0.9995, same.mean()
        both = same & (a.geom_id >= 0)
        assert np.abs(a.depth_m[both] - b.depth_m[both]).max() < 1e-3


def _clean_cloud(sm, truth, vp, n=6000, seed=0):
    r = MultiRayRenderer(sm)
    out = r.render(vp.T_world_cam)
    return make_cloud(out, sm, truth, vp, sensor_preset("clean").noise, 0.095, n,
                      np.random.default_rng(seed))


def _vp(T, approach="ascending", stand_k=0):
    return Viewpoint(T, approach, stand_k, False, 1.0, 0.5, 0.0, 0.0, 1.0)


def test_clean_cloud_points_on_truth_planes(stair):
    spec, geom, truth, sm = stair
    yaw = spec.yaw_rad
    eye = truth.tread_center[0] - 1.6 * np.array([math.cos(yaw), math.sin(yaw), 0]) + [0, 0, 0.9]
    c = _clean_cloud(sm, truth, _vp(look_at(eye, truth.tread_center[2])))
    t = c.truth
    assert t.frame == "camera"
    p = c.points.astype(float)
    tread = c.cls == TREAD
    assert tread.sum() > 500 and c.num_visible_treads >= 3
    for j in np.unique(c.step[tread]):
        sel = tread & (c.step == j)
        n, d = t.tread_normal[j - 1], t.tread_offset[j - 1]
        assert np.abs(p[sel] @ n - d).max() < 1e-3
        assert np.abs(c.normals[sel] @ n).min() > 1 - 1e-6
        # the visible centre is the mean of that tread's points (float32 points vs exact)
        np.testing.assert_allclose(c.visible_center[j - 1], p[sel].mean(0), atol=2e-6)
        assert c.visible_count[j - 1] == sel.sum()
    riser = c.cls == RISER
    assert riser.sum() > 100
    for j in np.unique(c.step[riser]):
        sel = riser & (c.step == j)
        n, d = t.riser_normal[j - 1], t.riser_offset[j - 1]
        assert np.abs(p[sel] @ n - d).max() < 1e-3
        assert np.abs(c.normals[sel] @ n).min() > 1 - 1e-6
    # normals face the camera; up is the world z axis seen from the camera
    assert (np.einsum("ij,ij->i", c.normals, p) < 0).mean() > 0.99
    np.testing.assert_allclose(c.up_cam, c.T_world_cam[:3, :3].T @ [0, 0, 1], atol=1e-12)
    # truth heights in the camera frame: successive tread planes are one rise apart along up
    h = [(t.tread_center[j] - t.tread_center[j - 1]) @ c.up_cam for j in range(1, 5)]
    np.testing.assert_allclose(h, 0.17, atol=1e-9)


def test_descending_view_renumbers_steps(stair):
    spec, geom, truth, sm = stair
    yaw = spec.yaw_rad
    u = np.array([math.cos(yaw), math.sin(yaw), 0])
    land = truth.tread_corners[5, :2].mean(0)
    eye = land + 0.6 * u + [0, 0, 0.8]
    T = look_at(eye, truth.tread_center[3])
    c = _clean_cloud(sm, truth, _vp(T, "descending", 6))
    tread = c.cls == TREAD
    first = tread & (c.step == 1)
    assert first.sum() > 50
    # step 1 is the tread just below the landing: rise 5, 5 x 0.17 m above the floor
    world = c.points[first].astype(float) @ c.T_world_cam[:3, :3].T + c.T_world_cam[:3, 3]
    np.testing.assert_allclose(world[:, 2], 5 * 0.17, atol=1e-3)
    assert c.truth.num_steps == 5 and c.truth.rise_m[0] == pytest.approx(0.17)


def test_n_larger_than_valid_pixels_is_a_clear_error(stair):
    spec, geom, truth, sm = stair
    T = camera_pose(np.array([0.0, 0.0, 50.0]), 0.0, -math.pi / 2 + 0.01)  # looking at the sky
    with pytest.raises(CloudError, match="n_points=100 is larger than the 0 valid pixels"):
        _clean_cloud(sm, truth, _vp(T), n=100)


def test_viewpoints_respect_ranges_and_are_seeded():
    spec = sample_spec(StairRanges(), np.random.default_rng(2))
    truth = stair_truth(spec)
    cfg = ViewpointConfig(aim=False)
    a = [sample_viewpoint(truth, cfg, np.random.default_rng(i)) for i in range(30)]
    b = [sample_viewpoint(truth, cfg, np.random.default_rng(i)) for i in range(30)]
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x.T_world_cam, y.T_world_cam)
    for vp in a:
        assert 10 <= math.degrees(vp.pitch_rad) <= 60 and abs(math.degrees(vp.roll_rad)) <= 8
        R = vp.T_world_cam[:3, :3]
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-12) and np.linalg.det(R) > 0
        # pitch is the optical axis' angle below the horizon
        assert math.asin(-R[2, 2]) == pytest.approx(vp.pitch_rad, abs=1e-9)
    with pytest.raises(ValueError, match="approach_weights.*sideways"):
        sample_viewpoint(truth, ViewpointConfig(approach_weights={"sideways": 1.0}),
                         np.random.default_rng(0))
    with pytest.raises(ValueError, match="height_m"):
        sample_viewpoint(truth, ViewpointConfig(height_m=[2.0, 1.0]), np.random.default_rng(0))


@pytest.mark.requires_open3d
def test_open3d_peer_backend_agrees(stair, gl):
    from simstairs.sensor.render import Open3DRenderer

    spec, geom, truth, sm = stair
    T = look_at(truth.tread_center[0] + [-1.4 * math.cos(0.4), -1.4 * math.sin(0.4), 1.0],
                truth.tread_center[2])
    a, b = gl.render(T), Open3DRenderer(sm).render(T)
    same = a.geom_id == b.geom_id
    assert same.mean() > 0.999
    both = same & (a.geom_id >= 0)
    assert np.abs(a.depth_m[both] - b.depth_m[both]).max() < 2e-3  # float32 ray casting


@pytest.mark.parametrize("kind", ["u_turn", "straight_landing", "l_turn"])
def test_on_landing_views_stand_on_the_mid_landing(kind):
    spec = sample_spec(StairRanges(kind_weights={kind: 1.0}, num_steps=[6, 12], yaw_deg=[0, 0],
                                   offset_m=[0, 0]), np.random.default_rng(1))
    truth = stair_truth(spec)
    m = spec.mid_landing_after
    cfg = ViewpointConfig(approach_weights={"on_landing": 1.0}, yaw_deg=[0.0, 0.0],
                          aim=False)
    seen = set()
    for i in range(30):
        vp = sample_viewpoint(truth, cfg, np.random.default_rng(i))
        assert vp.on_stair and vp.stand_k == m
        cam = vp.T_world_cam[:3, 3]
        assert cam[2] - truth.tread_center[m - 1, 2] == pytest.approx(vp.height_m)
        look = vp.T_world_cam[:3, 2].copy()
        look[2] = 0.0
        look /= np.linalg.norm(look)
        # up the next flight, or back down the one that arrives (one direction on a U-turn)
        want = truth.ascent_dir[m] if vp.approach == "ascending" else -truth.ascent_dir[m - 1]
        assert look @ want == pytest.approx(1.0, abs=1e-9)
        seen.add(vp.approach)
    assert seen == {"ascending", "descending"}
    # a straight flight has no mid landing: such a draw falls back to an ascending view
    plain = stair_truth(regular_spec(num_steps=5))
    assert not sample_viewpoint(plain, cfg, np.random.default_rng(0)).on_stair


def test_spiral_cloud_points_on_truth_planes_and_the_oracle_rise():
    """A rendered spiral (clean sensor): every tread point on its truth plane, and perfect
    labels give the rise within 3 mm and a curved flight whose walkline going is within
    10 mm of the truth's, from a camera that sees the first five treads nearly whole (of
    treads seen in part the walkline comes out too far from the axis: docs/modeling.md)."""
    from simstairs.modeling import model_stairs

    spec = dataclasses.replace(regular_spec(num_steps=7, rise_m=0.18, going_m=0.26, width_m=0.9),
                               kind="spiral", spiral_inner_radius_m=0.35, turn="left")
    geom = build_geometry(spec)
    truth = stair_truth(spec)
    sm = scene_model(geom, INTR)
    eye = truth.tread_center[0] + [-1.5, -1.0, 1.4]
    c = _clean_cloud(sm, truth, _vp(look_at(eye, truth.tread_center[2])), n=10000)
    t = c.truth
    p = c.points.astype(float)
    tread = c.cls == TREAD
    assert c.num_visible_treads >= 4
    for j in np.unique(c.step[tread]):
        sel = tread & (c.step == j)
        assert np.abs(p[sel] @ t.tread_normal[j - 1] - t.tread_offset[j - 1]).max() < 1e-3
    m = model_stairs(p, c.label, up=c.up_cam, camera_frame=True, rng=np.random.default_rng(0))
    assert m.step_height_m == pytest.approx(0.18, abs=0.003)
    assert m.flight.kind == "curved"
    assert m.step_depth_m == pytest.approx(0.26, abs=0.010)
