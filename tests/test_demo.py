"""The README's main job: `simstairs demo` on its small default, end to end."""

import json

import numpy as np

from simstairs.apps.demo import SHOWCASE_MIN_POINTS, DemoConfig, run
from simstairs.dataset.store import SimDataset


def test_demo_models_a_sample_showing_three_treads(tmp_path):
    res = run(DemoConfig(out=str(tmp_path / "demo"), progress=False))
    i = res["sample"]
    cloud = SimDataset(tmp_path / "demo" / "dataset")[i].cloud
    assert (np.asarray(cloud.visible_count) >= SHOWCASE_MIN_POINTS).sum() >= 3
    for key in ("scene_png", "view_png"):
        assert res[key].stat().st_size > 10_000
    oracle = json.loads(res["oracle: model"].read_text())
    truth_h = oracle["truth"]["step_heights_m"]
    assert oracle["num_treads"] >= 3
    assert abs(oracle["step_height_m"] - float(np.median(truth_h))) < 0.01
    assert (tmp_path / "demo" / "model-baseline.png").stat().st_size > 10_000
