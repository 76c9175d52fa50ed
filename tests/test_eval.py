"""`simstairs eval` (simstairs.eval.evaluate) on a tiny generated set: the IMU error on the up."""

from __future__ import annotations

import numpy as np
import pytest

import simstairs.modeling as modeling
from simstairs.dataset.store import SimDataset
from simstairs.eval.evaluate import EvalConfig, evaluate


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    from simstairs.dataset.generate import GenerateConfig, run
    from simstairs.sensor.config import sensor_preset

    out = tmp_path_factory.mktemp("ds")
    run(GenerateConfig(n=3, shard_size=3, n_points=3000, out=str(out), progress=False,
                       sensor=sensor_preset("d455"), keep_depth=False))
    return out


def _ups_given(dataset, monkeypatch, **kw) -> tuple[np.ndarray, dict]:
    """The up each frame's modeling received, and the result."""
    seen = []
    real = modeling.model_stairs

    def spy(points, labels, *, up=None, **rest):
        seen.append(np.array(up))
        return real(points, labels, up=up, **rest)

    monkeypatch.setattr(modeling, "model_stairs", spy)
    res = evaluate(EvalConfig(dataset=[str(dataset)], segmenter="oracle", progress=False,
                              settings=["imu"], **kw))
    return np.array(seen), res


def test_up_noise_tilts_the_imu_up_reproducibly(dataset, monkeypatch):
    true_up = np.array([s.cloud.up_cam for s in SimDataset(str(dataset))])
    exact, res0 = _ups_given(dataset, monkeypatch, up_noise_deg=0.0)
    np.testing.assert_allclose(exact, true_up / np.linalg.norm(true_up, axis=1)[:, None],
                               atol=1e-12)
    noisy, res1 = _ups_given(dataset, monkeypatch)  # default: 1 deg per axis
    again, _ = _ups_given(dataset, monkeypatch)
    np.testing.assert_array_equal(noisy, again)
    tilt = np.degrees(np.arccos(np.clip(np.sum(noisy * exact, axis=1), -1, 1)))
    assert np.all(tilt > 0.01) and np.all(tilt < 5.0), tilt
    np.testing.assert_allclose(np.linalg.norm(noisy, axis=1), 1.0)
    # the oracle's labels do not depend on the up: same tread counts either way
    assert [f["frame"]["num_pred"] for f in res0["frames"]] == \
        [f["frame"]["num_pred"] for f in res1["frames"]]


@pytest.mark.parametrize("bad", [-1.0, 20.0, "1"])
def test_bad_up_noise_is_refused(dataset, bad):
    with pytest.raises(ValueError, match="up_noise_deg"):
        evaluate(EvalConfig(dataset=[str(dataset)], up_noise_deg=bad, progress=False))


def test_sample_height_reaches_the_segmenter(dataset, monkeypatch, height_spy):
    import simstairs.segmenters as segmenters

    seen, fake = height_spy
    monkeypatch.setattr(segmenters, "get_segmenter", fake)
    true_h = [s.meta["viewpoint"]["height_m"] for s in SimDataset(str(dataset))]
    imu = dict(dataset=[str(dataset)], progress=False, settings=["imu"])
    evaluate(EvalConfig(**imu, height_noise_m=0.0))
    np.testing.assert_allclose(seen, true_h)
    seen.clear()
    evaluate(EvalConfig(**imu))  # 1 cm kinematics error
    err = np.array(seen) - true_h
    assert np.all(np.abs(err) < 0.05) and np.all(err != 0)
    seen.clear()
    evaluate(EvalConfig(**imu, use_sample_height=False))
    assert seen == [None] * len(true_h)
    seen.clear()
    evaluate(EvalConfig(dataset=[str(dataset)], progress=False, settings=["cloud_only"]))
    assert seen == [None] * len(true_h)
    with pytest.raises(ValueError, match="height_noise_m"):
        evaluate(EvalConfig(dataset=[str(dataset)], progress=False, height_noise_m=-0.1))


def test_repeats_pool_the_seeds_and_show_each(dataset):
    base = dict(dataset=[str(dataset)], segmenter="oracle_height", progress=False,
                settings=["imu"])
    one = evaluate(EvalConfig(**base))
    two = evaluate(EvalConfig(**base, repeats=2, seed=0))
    name = dataset.name
    assert len(two["frames"]) == 2 * len(one["frames"])
    assert sorted({f["seed"] for f in two["frames"]}) == [0, 1]
    def scores(group):  # all but the timings
        return {k: v for k, v in group.items() if not k.startswith("TC_")}

    # seed 0's row is the single run; the pooled row holds both seeds' frames
    assert scores(two["groups"][f"imu | {name} / seed=0"]) == scores(one["groups"][f"imu | {name}"])
    assert two["groups"]["imu | overall"]["num_frames"] == \
        2 * one["groups"]["imu | overall"]["num_frames"]
    seed1 = evaluate(EvalConfig(**base, seed=1))
    assert scores(two["groups"][f"imu | {name} / seed=1"]) == \
        scores(seed1["groups"][f"imu | {name}"])
    # the IMU error differs between the seeds (its own stream per seed)
    assert [f["frame"]["ne"] for f in two["frames"] if f["seed"] == 0] != \
        [f["frame"]["ne"] for f in two["frames"] if f["seed"] == 1]
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="repeats"):
            evaluate(EvalConfig(**base, repeats=bad))


def test_causes_account_for_every_unmatched_tread(dataset):
    from simstairs.eval.evaluate import format_causes

    # the baseline, not an oracle: on these frames it misplaces and misses treads (an oracle
    # has none here, and the counts below would be 0 == 0)
    res = evaluate(EvalConfig(dataset=[str(dataset)], segmenter="baseline", progress=False,
                              repeats=2, settings=["imu"]))
    assert sum(f["frame"]["misplaced"] for f in res["frames"]) > 0
    assert sum(len(f["frame"]["unmatched_true"]) for f in res["frames"]) > 0
    for f in res["frames"]:
        assert len(f["causes"]["unmatched_pred"]) == f["frame"]["misplaced"]
        assert len(f["causes"]["missed"]) == len(f["frame"]["unmatched_true"])
        # the model's flight shape per frame (None without a model); straight flights here
        assert f["flight"] in (None, "straight", "turning")
        assert (f["flight"] is None) == (f["frame"]["height_error_m"] is None
                                         and f["reason"] != "")
    agg = res["groups"]["imu | overall"]["causes"]
    assert sum(agg["unmatched_pred"].values()) == sum(f["frame"]["misplaced"]
                                                      for f in res["frames"])
    assert sum(agg["missed"].values()) == sum(len(f["frame"]["unmatched_true"])
                                              for f in res["frames"])
    text = format_causes(agg)
    assert text.count("\n- ") == 2 and "by truth class" in text


def test_both_settings_side_by_side(dataset, tmp_path):
    from simstairs.eval.evaluate import format_settings, run

    res = evaluate(EvalConfig(dataset=[str(dataset)], segmenter="oracle", progress=False))
    assert res["settings"] == ["imu", "cloud_only"]
    assert {f["setting"] for f in res["frames"]} == {"imu", "cloud_only"}
    n = len(SimDataset(str(dataset)))
    for s in ("imu", "cloud_only"):
        assert res["groups"][f"{s} | overall"]["num_frames"] == n
    table = format_settings(res)
    assert "imu DE mm" in table and "cloud_only DE mm" in table and "| overall |" in table
    for bad in ([], ["gravity"]):
        with pytest.raises(ValueError, match="settings"):
            evaluate(EvalConfig(dataset=[str(dataset)], progress=False, settings=bad))
    out = tmp_path / "e"
    with pytest.raises(ValueError, match="dataset= is empty"):
        run(EvalConfig(dataset=[], progress=False, out=str(out)))
    assert not out.exists()


def test_a_dataset_of_several_kinds_and_cameras_is_grouped_by_each(tmp_path):
    from simstairs.dataset.generate import GenerateConfig, run
    from simstairs.procgen.spec import StairRanges
    from simstairs.sensor.config import sensor_preset

    out = tmp_path / "mixed"
    run(GenerateConfig(n=6, shard_size=6, n_points=3000, out=str(out), progress=False, seed=3,
                       keep_depth=False, sensor=sensor_preset("mixed"),
                       stairs=StairRanges(kind_weights={"straight": 1.0, "u_turn": 1.0})))
    res = evaluate(EvalConfig(dataset=[str(out)], segmenter="oracle", progress=False,
                              settings=["imu"]))
    frames = res["frames"]
    for key in ("kind", "sensor"):
        values = {f[key] for f in frames}
        assert len(values) >= 2, key
        for v in values:
            g = res["groups"][f"imu | mixed / {key}={v}"]
            assert g["num_frames"] == sum(f[key] == v for f in frames)
