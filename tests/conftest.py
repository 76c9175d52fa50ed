from __future__ import annotations

import os

# Headless MuJoCo rendering (Mesa EGL); set before any test module imports mujoco.
os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import pytest  # noqa: E402


def open3d_error() -> str | None:
    """Why open3d cannot be imported, or None when it can: not installed, or installed but
    broken (its system library missing, e.g. libusb-1.0), which raises ImportError or OSError
    (`pytest.importorskip` skips on the first only)."""
    try:
        import open3d  # noqa: F401
    except (ImportError, OSError) as e:
        return f"open3d cannot be imported: {type(e).__name__}: {e}"
    return None


def open3d_or_skip():
    """The open3d module, or a skip of the calling test naming why it cannot be imported."""
    why = open3d_error()
    if why:
        pytest.skip(why)
    import open3d

    return open3d


@pytest.fixture(scope="session")
def o3d():
    """The open3d module for a test that calls it (skips the test when it cannot load)."""
    return open3d_or_skip()


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "requires_open3d: the test needs an importable open3d (skipped, with the "
                   "import error, where it is absent or cannot load its system library)")


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item):
    # lazily: open3d is imported only when a test marked requires_open3d runs; a skip mark
    # added before pytest's own setup hook is reported at the test, with the error
    if item.get_closest_marker("requires_open3d") is not None:
        why = open3d_error()
        if why:
            item.add_marker(pytest.mark.skip(reason=why))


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
