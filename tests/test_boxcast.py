"""The independent box-stair caster, and the modeling on its clouds against exact truth."""

import numpy as np
import pytest

from simstairs.modeling import model_stairs
from simstairs.testing.boxcast import (CAMERAS, BoxStair, BoxView, box_cloud, random_box_stair,
                                       random_box_view)


def _world(c):
    return c.points @ c.view.R_world_cam().T + c.view.position


def test_exact_cast_puts_every_tread_point_on_its_tread():
    stair = BoxStair(rise_m=0.17, going_m=0.29, num_steps=5, width_m=1.2, nosing_m=0.03)
    view = BoxView(np.array([-1.2, 0.1, 1.1]), 5.0, 35.0, 2.0, "ascending")
    c = box_cloud(stair, CAMERAS[1], view, np.random.default_rng(0), noise=False)
    pw = _world(c)
    assert {1, 2, 3} <= set(np.unique(c.labels).tolist()) <= {0, 1, 2, 3, 4}
    for k in np.unique(c.labels[c.labels > 0]):
        p = pw[c.labels == k]
        np.testing.assert_allclose(p[:, 2], k * stair.rise_m, atol=1e-9)
        assert p[:, 0].min() >= (k - 1) * stair.going_m - stair.nosing_m - 1e-9
        assert p[:, 0].max() <= k * stair.going_m + 1e-9
        assert np.abs(p[:, 1]).max() <= stair.width_m / 2 + 1e-9
    # unlabelled points are off the treads' tops (floor, risers, landing)
    z0 = pw[c.labels == 0, 2]
    assert np.all(np.isclose(z0, 0.0) | (z0 < 5 * stair.rise_m + 1e-9))
    np.testing.assert_allclose(c.up, c.view.R_world_cam().T @ [0, 0, 1])
    assert c.cam_height_m == pytest.approx(1.1)
    assert (c.points[:, 2] > 0).all()


def test_descending_view_numbers_from_the_landing_down():
    stair = BoxStair(rise_m=0.16, going_m=0.3, num_steps=5, width_m=1.0)
    top = 5 * 0.16
    view = BoxView(np.array([4 * 0.3 + 0.4, 0.0, top + 1.2]), 180.0, 45.0, 0.0, "descending")
    c = box_cloud(stair, CAMERAS[0], view, np.random.default_rng(1), noise=False)
    pw = _world(c)
    for k in np.unique(c.labels[c.labels > 0]):
        np.testing.assert_allclose(pw[c.labels == k, 2], (5 - k) * stair.rise_m, atol=1e-9)
    assert c.cam_height_m == pytest.approx(1.2)


@pytest.mark.parametrize("seed", range(8))
def test_oracle_modeling_on_exact_box_clouds(seed):
    """Known geometry is the oracle: rise within 3 mm and going within 6 mm of the boxes'
    on exact casts with at least three treads of 100 points in view (the first such draw
    of the seed), both settings."""
    rng = np.random.default_rng([11, seed])
    for _ in range(20):
        stair = random_box_stair(rng)
        view = random_box_view(stair, rng)
        c = box_cloud(stair, CAMERAS[seed % len(CAMERAS)], view, rng, noise=False)
        if (np.bincount(c.labels)[1:] >= 100).sum() >= 3:
            break
    else:
        raise AssertionError("no draw with three treads in view")
    for up, cam_h in ((None, None), (c.up, c.cam_height_m)):
        m = model_stairs(c.points, c.labels, up=up, cam_height_m=cam_h, camera_frame=True,
                         rng=np.random.default_rng(0))
        assert m.step_height_m == pytest.approx(stair.rise_m, abs=0.003)
        assert m.step_depth_m == pytest.approx(stair.going_m, abs=0.006)


def test_tread_undersides_seen_through_open_risers_are_not_labelled():
    # a camera below the upper treads of an open-riser flight sees their undersides: no
    # tread label there, only on the tops of the treads below the camera
    stair = BoxStair(rise_m=0.2, going_m=0.36, num_steps=8, width_m=0.9, nosing_m=0.01,
                     open_risers=True)
    view = BoxView(np.array([-1.3, 0.0, 0.35]), 0.0, 5.0, 0.0, "ascending")
    c = box_cloud(stair, CAMERAS[0], view, np.random.default_rng(0), noise=False)
    pw = _world(c)
    labelled = pw[c.labels > 0]
    assert labelled.size and (labelled[:, 2] < 0.35).all()  # tops below the camera only
    for k in np.unique(c.labels[c.labels > 0]):
        np.testing.assert_allclose(pw[c.labels == k, 2], k * stair.rise_m, atol=1e-9)
