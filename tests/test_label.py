"""`simstairs label`: a capture without labels -> reviewed-label files that join training."""

from __future__ import annotations

import json

import numpy as np
import pytest

from simstairs.apps.label import LabelConfig, run
from simstairs.baselines import segment_baseline
from simstairs.dataset.generate import GenerateConfig, SampleMaker
from simstairs.io.pcd import write_pcd
from simstairs.nn.train import DataConfig, SourceConfig, load_data
from simstairs.sensor.config import sensor_preset


@pytest.fixture(scope="module")
def capture(tmp_path_factory):
    c = SampleMaker(GenerateConfig(sensor=sensor_preset("d455"), keep_depth=False)).make(3).cloud
    root = tmp_path_factory.mktemp("cap")
    path = root / "cap.pcd"
    write_pcd(path, c.points.astype(np.float64), data="binary")  # xyz only: no labels
    return path, c


def test_label_writes_reviewable_files_that_train(capture, tmp_path):
    path, c = capture
    out = tmp_path / "lab"
    res = run(LabelConfig(input=str(path), up=c.up_cam.tolist(), out=str(out), max_points=0))
    for key in ("txt", "ply", "json", "png"):
        assert res[key].is_file() and res[key].stat().st_size > 0, key
    t = np.loadtxt(res["txt"])
    assert t.shape == (len(c.points), 10)
    # the labels are the baseline's on the same points and up
    direct = segment_baseline(c.points.astype(np.float64), up=c.up_cam,
                              rng=np.random.default_rng(0))
    np.testing.assert_array_equal(t[:, 6].astype(int), direct)
    d = json.loads(res["json"].read_text())
    assert d["num_treads"] == res["treads"] >= 1
    assert all(0.0 <= tr["confidence"] <= 1.0 for tr in d["treads"])
    assert res["to_review"] == [tr["index"] for tr in d["treads"] if tr["confidence"] < 0.6]
    # the reviewed TXT joins training through the weighted sources
    (out / "real").mkdir()
    res["txt"].rename(out / "real" / "cap.txt")
    tr, _ = load_data(DataConfig(sources=[SourceConfig(str(out / "real"), 0.3)],
                                 val_fraction=0.0), seed=0)
    assert len(tr[0]) == 1 and (tr[0][0].labels > 0).sum() == (direct > 0).sum()


def test_label_subsamples_and_propagates(capture, tmp_path):
    path, c = capture
    res = run(LabelConfig(input=str(path), up=c.up_cam.tolist(), out=str(tmp_path),
                          max_points=3000))
    t = np.loadtxt(res["txt"])
    assert len(t) == len(c.points) and (t[:, 6] > 0).any()


def test_label_bad_input(tmp_path):
    with pytest.raises(ValueError, match="input= is required"):
        run(LabelConfig(out=str(tmp_path)))
    with pytest.raises(ValueError, match="up must be"):
        run(LabelConfig(input="x.pcd", up=[0.0, 1.0], out=str(tmp_path)))


def test_confidence_uses_the_treads_own_plane():
    """With shared normals every tread reports the stair's up; the level term must judge the
    tread's own plane (a tilted false tread stays suspect)."""
    from simstairs.apps.label import tread_confidence
    from simstairs.modeling import Tread

    up = np.array([0.0, -1.0, 0.0])
    t30 = np.array([np.sin(np.radians(30)), -np.cos(np.radians(30)), 0.0])
    tread = Tread(index=1, label=1, center=np.zeros(3), normal=up, offset=0.0, num_points=400,
                  num_inliers=400, inlier_ratio=1.0, plane_rms_m=0.005,
                  extent_m=np.zeros(2), fit_normal=t30)
    assert abs(tread_confidence(tread, 0.005, up) - np.cos(np.radians(30))) < 1e-9
