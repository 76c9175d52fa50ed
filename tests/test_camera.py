"""Camera model: intrinsics from the D455 FOV, rays, back-projection, presets, validation."""

import math
import re

import numpy as np
import pytest

from simstairs.sensor.camera import (CAMERA_PRESETS, CameraConfig, Intrinsics, camera_preset,
                                     intrinsics)


def test_fx_from_hfov_matches_d455_datasheet():
    # the datasheet's FOV: fx = (W/2)/tan(HFOV/2) = 447 px at 848 wide, 674 px at 1280 wide.
    assert Intrinsics.from_fov(848, 480, 87.0, 58.0).fx == pytest.approx(446.8, abs=0.1)
    assert intrinsics(camera_preset("d455")).fx == pytest.approx(446.8, abs=0.1)
    assert intrinsics(camera_preset("d455_1280")).fx == pytest.approx(674.4, abs=0.1)
    intr = Intrinsics.from_fov(848, 480, 87.0, 58.0)
    assert intr.fy == pytest.approx(240 / math.tan(math.radians(29.0)))
    assert (intr.cx, intr.cy) == (423.5, 239.5)


@pytest.mark.parametrize("name", CAMERA_PRESETS)
def test_presets_have_square_pixels_and_consistent_focal_length(name):
    cfg = camera_preset(name)
    intr = intrinsics(cfg)
    assert (intr.width, intr.height) == (cfg.width, cfg.height)
    assert intr.fy == pytest.approx(intr.fx, rel=1e-3)
    # The D455 modes come from one 1280-wide imager with f = 674.4 px, scaled per mode.
    scale = {"d455": 848 / 1280, "d455_640": 0.6, "d455_1280": 1.0}.get(name)
    if scale is not None:
        assert intr.fx == pytest.approx(674.42 * scale, rel=1e-3)


def test_preset_sizes_and_unknown_name():
    assert (camera_preset("d455").width, camera_preset("d455").height) == (848, 480)
    assert (camera_preset("d455_640").width, camera_preset("d455_640").height) == (640, 480)
    assert (camera_preset("d455_1280").width, camera_preset("d455_1280").height) == (1280, 720)
    assert camera_preset("d455").baseline_m == 0.095
    a = camera_preset("d455")
    a.width = 10  # a fresh copy each call: mutating it must not leak into the preset
    assert camera_preset("d455").width == 848
    assert [(camera_preset(n).width, camera_preset(n).height) for n in
            ("d435", "kinect_v1", "kinect_v2", "l515")] == [(848, 480), (640, 480), (512, 424),
                                                            (1024, 768)]
    with pytest.raises(ValueError, match="d999.*d455"):
        camera_preset("d999")


def test_K_matrix():
    intr = Intrinsics(640, 480, 500.0, 510.0, 320.5, 240.25)
    np.testing.assert_array_equal(intr.K, [[500, 0, 320.5], [0, 510, 240.25], [0, 0, 1]])
    assert intr.shape == (480, 640)


def test_pixel_rays_optical_frame():
    intr = Intrinsics.from_fov(848, 480, 87.0, 56.48)
    rays = intr.pixel_rays()
    assert rays.shape == (480, 848, 3) and rays.dtype == np.float64
    np.testing.assert_array_equal(rays[..., 2], 1.0)
    # x right, y down: the right column has +x, the bottom row +y.
    assert rays[0, -1, 0] > 0 > rays[0, 0, 0]
    assert rays[-1, 0, 1] > 0 > rays[0, 0, 1]
    # The edge pixels' outer borders (half a pixel further) sit at the half-FOV angle.
    assert math.degrees(math.atan(rays[0, -1, 0] + 0.5 / intr.fx)) == pytest.approx(43.5)
    np.testing.assert_allclose(intr.K @ rays[123, 456], [456, 123, 1])


def test_backproject_constant_depth_is_a_plane_and_reprojects():
    intr = intrinsics(camera_preset("d455"))
    depth = np.full(intr.shape, 2.5, np.float32)
    pts = intr.backproject(depth)
    assert pts.shape == (480, 848, 3)
    np.testing.assert_allclose(pts[..., 2], 2.5)
    # The points reproject onto their own pixels.
    uvw = pts.reshape(-1, 3) @ intr.K.T
    v, u = np.mgrid[0:480, 0:848]
    np.testing.assert_allclose(uvw[:, 0] / uvw[:, 2], u.ravel(), atol=1e-9)
    np.testing.assert_allclose(uvw[:, 1] / uvw[:, 2], v.ravel(), atol=1e-9)
    # A z-depth image back-projects to a plane: width of the plane = 2 z tan(HFOV/2) - 1 px.
    assert pts[0, -1, 0] - pts[0, 0, 0] == pytest.approx(2.5 * 847 / intr.fx)
    # Ray length is longer than z-depth off-axis.
    assert np.linalg.norm(pts[0, 0]) > 2.5


def test_backproject_rejects_wrong_shape_and_dtype():
    intr = Intrinsics(64, 48, 50.0, 50.0, 31.5, 23.5)
    with pytest.raises(ValueError, match="depth_m.*shape"):
        intr.backproject(np.ones((48, 63), np.float32))
    with pytest.raises(ValueError, match="depth_m.*dtype"):
        intr.backproject(np.ones((48, 64), np.uint16))


@pytest.mark.parametrize("field,value", [
    ("width", 0), ("height", -4), ("width", 848.0), ("hfov_deg", 180.0), ("vfov_deg", 0.0),
    ("hfov_deg", float("nan")), ("baseline_m", 0.0), ("baseline_m", -0.095),
    ("min_range_m", -0.1), ("name", ""),
])
def test_camera_config_validation_names_field_and_value(field, value):
    with pytest.raises(ValueError, match=rf"CameraConfig\.{field}.*got {re.escape(repr(value))}"):
        CameraConfig(**{field: value})


def test_camera_config_min_must_be_below_max():
    with pytest.raises(ValueError, match=r"min_range_m.*6\.0.*max_range_m=6\.0"):
        CameraConfig(min_range_m=6.0, max_range_m=6.0)
    cfg = CameraConfig()
    cfg.baseline_m = 0.0  # configs are mutable; intrinsics() revalidates
    with pytest.raises(ValueError, match="baseline_m"):
        intrinsics(cfg)


def test_intrinsics_validation():
    with pytest.raises(ValueError, match=r"Intrinsics\.fx.*-1"):
        Intrinsics(64, 48, -1.0, 50.0, 31.5, 23.5)
    with pytest.raises(ValueError, match=r"Intrinsics\.width.*0"):
        Intrinsics.from_fov(0, 48, 87.0, 58.0)
    with pytest.raises(ValueError, match=r"Intrinsics\.hfov_deg.*190"):
        Intrinsics.from_fov(64, 48, 190.0, 58.0)
