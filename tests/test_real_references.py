"""The shared real captures against their references (shared/realdata/README.md).

References: 0001 (Kinect v2, shiaoming/stair-perception) - the capture repository's own
published result for this frame (another method's output, good to about a centimetre):
rise 0.109 m, going 0.278 m (means of its four steps). 06 (D435 elevation map,
ori-drs/plane_seg) - a hand fit of its tread and riser planes: rise about 0.17 m, going about
0.30 m. Both clouds are gravity-aligned, not camera frames, so they are modelled with the
up of their frame given; skipped when ../shared is absent.
"""

from __future__ import annotations

from pathlib import Path

import pytest

REAL = Path(__file__).resolve().parents[1].parent / "shared" / "realdata"
CASES = {
    "0001": (REAL / "shiaoming-stair-perception" / "0001_cloud.pcd", [-1.0, 0.0, 0.0],
             (0.109, 0.010), (0.278, 0.020)),
    "06": (REAL / "ori-drs-plane_seg" / "06.pcd", [0.0, 0.0, 1.0], (0.17, 0.015), (0.30, 0.030)),
}


def _model(name: str):
    from simstairs.apps.predict import predict_cloud, read_input

    path, up, _, _ = CASES[name]
    if not path.is_file():
        pytest.skip(f"real capture {path} is absent (the shared/realdata folder beside the repo)")
    cloud = read_input(str(path), 0, up)
    _, model, _ = predict_cloud(cloud.points, segmenter="baseline", up=up)
    return model


def test_kinect_0001_baseline_with_up_matches_its_reference():
    m = _model("0001")
    (h_ref, h_tol), (d_ref, d_tol) = CASES["0001"][2:]
    assert abs(m.step_height_m - h_ref) <= h_tol, m.step_height_m
    assert abs(m.step_depth_m - d_ref) <= d_tol, m.step_depth_m
    # the missed tread is a gap of the lattice, not a step of two rises
    assert m.fit is not None and len(set(m.fit.n.tolist())) == m.num_treads
    assert max(b - a for a, b in m.pairs) >= 2


def test_anymal_06_baseline_with_up_going_matches_its_reference():
    m = _model("06")
    d_ref, d_tol = CASES["06"][3]
    assert abs(m.step_depth_m - d_ref) <= d_tol, m.step_depth_m


@pytest.mark.xfail(strict=True, reason="06's tread planes tilt about 2 deg from the given up "
                   "(an outdoor stair's drainage slope); rises measured along the treads' own "
                   "up read 0.150 m, 20 mm under the hand fit (issue 18 item 5)")
def test_anymal_06_baseline_with_up_rise_matches_its_reference():
    m = _model("06")
    h_ref, h_tol = CASES["06"][2]
    assert abs(m.step_height_m - h_ref) <= h_tol, m.step_height_m
