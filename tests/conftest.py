import os

# Headless MuJoCo rendering (Mesa EGL); set before any test module imports mujoco.
os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import pytest  # noqa: E402


@pytest.fixture
def height_spy():
    """(seen, get_segmenter stand-in): its segmenter returns the given labels and records the
    cam_height_m it was called with, for tests of who passes the camera height on."""
    seen = []

    def fake(name, *a, **k):
        def seg(points, *, up=None, labels=None, rng=None, cam_height_m=None, info=None):
            seen.append(cam_height_m)
            return np.asarray(labels, np.int16)
        return seg

    return seen, fake
