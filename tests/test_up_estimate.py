"""Cloud-only gravity-up estimate (simstairs.baselines.up) against the analytic truth."""

import numpy as np
import pytest

from simstairs.baselines.planes import voxel_downsample
from simstairs.baselines.up import estimate_cloud_up
from simstairs.testing.synthetic import analytic_stair_cloud


def _err_deg(a, b) -> float:
    return float(np.degrees(np.arccos(np.clip(a @ b / np.linalg.norm(b), -1.0, 1.0))))


@pytest.mark.parametrize("approach,pitch,roll,yaw", [
    ("ascending", 10.0, 0.0, 0.0), ("ascending", 35.0, 6.0, 25.0),
    ("ascending", 70.0, -5.0, -40.0), ("descending", 45.0, 3.0, 10.0),
    ("descending", 65.0, -7.0, 30.0)])
def test_estimate_within_one_degree(approach, pitch, roll, yaw):
    c = analytic_stair_cloud(approach=approach, pitch_deg=pitch, roll_deg=roll, yaw_deg=yaw,
                             walls=True, disparity_noise=0.002, grid=False,
                             rng=np.random.default_rng(1))
    est = estimate_cloud_up(c.points, rng=np.random.default_rng(0))
    assert est.source == "estimated" and est.num_planes >= 2 and not est.note
    assert _err_deg(est.up, c.up) < 1.0


def test_side_wall_of_a_steep_view_is_not_up():
    # a camera pitched 55 deg down, yawed 45 deg to a flight between walls that hold more
    # points than its treads: the wall it faces has a camera-facing normal inside the
    # 75 deg cone about -y, but at a roll no standing robot has (without the roll limit
    # this is the up found, 90 deg off)
    c = analytic_stair_cloud(approach="descending", pitch_deg=55.0, yaw_deg=45.0,
                             walls=True, wall_points=3000, points_per_tread=300, floor=False,
                             grid=False, rng=np.random.default_rng(2))
    est = estimate_cloud_up(c.points, rng=np.random.default_rng(0))
    assert _err_deg(est.up, c.up) < 1.0


def test_no_level_surface_falls_back_to_the_camera_axis():
    rng = np.random.default_rng(0)
    wall = np.c_[rng.uniform(-1, 1, 3000), rng.uniform(-1, 1, 3000), np.full(3000, 2.0)]
    est = estimate_cloud_up(wall, rng=rng)
    assert est.source == "camera" and np.allclose(est.up, [0.0, -1.0, 0.0])
    assert "no level surface" in est.note
    few = estimate_cloud_up(wall[:2])
    assert few.source == "camera" and "too few" in few.note


def test_same_seed_same_result_and_bad_shape():
    c = analytic_stair_cloud(pitch_deg=40.0, grid=False, rng=np.random.default_rng(3))
    a = estimate_cloud_up(c.points, rng=np.random.default_rng(5))
    b = estimate_cloud_up(c.points, rng=np.random.default_rng(5))
    assert np.array_equal(a.up, b.up)
    with pytest.raises(ValueError, match=r"shape \(N, 3\)"):
        estimate_cloud_up(np.zeros((4, 2)))


def test_voxel_downsample_matches_a_row_sort():
    rng = np.random.default_rng(0)
    pts = rng.uniform(-2, 2, (5000, 3))
    cent, inv = voxel_downsample(pts, 0.1)
    keys, ref_inv = np.unique(np.floor(pts / 0.1).astype(np.int64), axis=0, return_inverse=True)
    assert np.array_equal(inv, ref_inv.reshape(-1))
    ref = np.array([pts[ref_inv.reshape(-1) == v].mean(axis=0) for v in range(len(keys))])
    assert np.allclose(cent, ref, atol=1e-12)
