"""The shared real captures against their references (shared/realdata/README.md).

References: 0001 (Kinect v2, shiaoming/stair-perception) - the capture repository's own
published result for this frame (another method's output, good to about a centimetre):
rise 0.109 m, going 0.278 m (means of its four steps). 06 (D435 elevation map,
ori-drs/plane_seg) - a hand fit of its tread and riser planes: rise about 0.17 m, going about
0.30 m. Both clouds are gravity-aligned, not camera frames, so they are modelled with the
up of their frame given; 0001's depth image (the camera's own frame, intrinsics fitted in
shared/realdata/README.md) is the cloud-only case. Skipped when ../shared is absent.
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


def _predict(path: Path, segmenter: str = "baseline", **kw) -> dict:
    """`simstairs predict` as a user runs it; the model's JSON."""
    import json
    import tempfile

    from simstairs.apps.predict import PredictConfig, run

    if not path.is_file():
        pytest.skip(f"real capture {path} is absent (the shared/realdata folder beside the repo)")
    with tempfile.TemporaryDirectory() as tmp:
        run(PredictConfig(input=str(path), segmenter=segmenter, out=f"{tmp}/m.json", **kw))
        m = json.loads(Path(f"{tmp}/m.json").read_text())
    return m.get("model", m)


def _model(name: str, segmenter: str = "baseline") -> dict:
    path, up, _, _ = CASES[name]
    return _predict(path, segmenter, up=up)


def _within(m: dict, name: str) -> None:
    (h_ref, h_tol), (d_ref, d_tol) = CASES[name][2:]
    h, d = m["step_height_m"], m["step_depth_m"]
    assert h is not None and abs(h - h_ref) <= h_tol, h
    assert d is not None and abs(d - d_ref) <= d_tol, d


def test_kinect_0001_baseline_with_up_matches_its_reference():
    m = _model("0001")
    _within(m, "0001")
    # the missed tread is a gap of the lattice, not a step of two rises
    assert m["fit"] is not None and len(set(m["fit"]["n"])) == m["num_treads"]
    assert max(b - a for a, b in m["pairs"]) >= 2


def test_anymal_06_baseline_with_up_matches_its_reference():
    _within(_model("06"), "06")


def test_kinect_0001_pointnet2_with_up_matches_its_reference():
    m = _model("0001", "pointnet2")
    _within(m, "0001")


def test_kinect_0001_depth_image_cloud_only_matches_its_reference():
    depth = REAL / "shiaoming-stair-perception" / "0001_depth.png"
    _within(_predict(depth, fx=365.3, fy=365.3, cx=254.7, cy=208.6), "0001")


def test_kinect_0001_depth_image_pointnet2_cloud_only_matches_its_reference():
    # no up given: the net sees the cloud aligned by the up estimated from its level surfaces
    import json
    import tempfile

    from simstairs.apps.predict import PredictConfig, run

    depth = REAL / "shiaoming-stair-perception" / "0001_depth.png"
    if not depth.is_file():
        pytest.skip(f"real capture {depth} is absent (the shared/realdata folder beside the repo)")
    with tempfile.TemporaryDirectory() as tmp:
        run(PredictConfig(input=str(depth), segmenter="pointnet2", fx=365.3, fy=365.3, cx=254.7,
                          cy=208.6, out=f"{tmp}/m.json"))
        m = json.loads(Path(f"{tmp}/m.json").read_text())
    assert m["input"]["up_source"] == "estimated"
    assert m["num_treads"] >= 3  # the reference saw four steps: at least (visible - 1)
    _within(m, "0001")
