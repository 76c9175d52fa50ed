"""Training loop: weighted sim + real sources, checkpoints, resume, logs, pointnet2 segmenter."""

from __future__ import annotations

import csv

import numpy as np
import pytest
import torch

from simstairs.io.txt import write_paper_txt
from simstairs.dataset.generate import GenerateConfig, run as generate
from simstairs.dataset.store import SimDataset
from simstairs.nn.pointnet2 import PointNet2Config, load_checkpoint
from simstairs.nn.train import (DataConfig, OptimConfig, SourceConfig, TrainConfig, load_data,
                                drop_sparse_treads, small_tread_weights, train)
from simstairs.sensor.config import sensor_preset

TINY = PointNet2Config(width="lite", npoints=[128, 32, 8, 4], radii=[0.1, 0.2, 0.4, 0.8],
                       nsample=8, input_points=512, num_steps=8)


@pytest.fixture(scope="module")
def sources(tmp_path_factory):
    root = tmp_path_factory.mktemp("train")
    sim = root / "sim"
    generate(GenerateConfig(n=6, shard_size=3, n_points=1500, out=str(sim), progress=False,
                            keep_depth=False, sensor=sensor_preset("d455")))
    real = root / "real_txt"
    real.mkdir()
    for i, s in enumerate(SimDataset(sim)):
        if i < 3:  # stand-ins for reviewed real captures in the paper's TXT format
            write_paper_txt(real / f"cap{i}.txt", s.cloud)
    return sim, real


def _cfg(out, sim, real, epochs=2, **kw):
    return TrainConfig(
        model=TINY, train=OptimConfig(epochs=epochs, batch_size=2, lr=3e-3, csce_switch_epoch=1,
                                      val_every=1),
        augment=[{"name": "rgp", "prob": 1.0, "sigma_m": 0.002},
                 {"name": "rotate_up", "prob": 1.0, "max_angle_deg": 20.0}],
        data=DataConfig(sources=[SourceConfig(str(sim), 1.0), SourceConfig(str(real), 0.5)],
                        val_fraction=0.34, samples_per_epoch=6),
        out=str(out), progress=False, **kw)


def test_sources_split_and_weights(sources):
    sim, real = sources
    tr, va = load_data(DataConfig(sources=[SourceConfig(str(sim)), SourceConfig(str(real))],
                                  val_fraction=0.34), seed=0)
    assert [len(t) for t in tr] == [4, 2] and [len(v) for v in va] == [2, 1]
    assert tr[1][0].cls is None and tr[1][0].normals is not None  # TXT: labels + normals
    with pytest.raises(ValueError, match="nothing_here: no such file"):
        load_data(DataConfig(sources=[SourceConfig(str(sim / "nothing_here"))]), seed=0)
    bare = real.parent / "unlabeled"
    bare.mkdir(exist_ok=True)
    np.savetxt(bare / "xyz.txt", np.random.default_rng(0).normal(size=(50, 3)))
    with pytest.raises(ValueError, match="no per-point labels"):
        load_data(DataConfig(sources=[SourceConfig(str(bare))]), seed=0)


def test_train_logs_checkpoints_and_resumes(sources, tmp_path):
    sim, real = sources
    res = train(_cfg(tmp_path, sim, real, epochs=2))
    rows = list(csv.DictReader(open(tmp_path / "log.csv")))
    assert [r["epoch"] for r in rows] == ["1", "2"]
    assert float(rows[1]["train_cs"]) >= 0 and rows[1]["val_miou"] != ""
    assert (tmp_path / "curves.png").stat().st_size > 10_000
    model, cfg, extra = load_checkpoint(res["last"])
    assert cfg == TINY and extra["epoch"] == 2
    assert extra["config"]["config"]["data"]["sources"][1]["weight"] == 0.5
    # resume: a longer run continues from epoch 2 instead of starting over
    train(_cfg(tmp_path, sim, real, epochs=3))
    rows = list(csv.DictReader(open(tmp_path / "log.csv")))
    assert [r["epoch"] for r in rows] == ["1", "2", "3"]
    with pytest.raises(ValueError, match="model config differs"):
        train(TrainConfig(**{**_cfg(tmp_path, sim, real).__dict__,
                             "model": PointNet2Config(width="lite", input_points=512,
                                                      npoints=[64, 16, 8, 4], nsample=8)}))


def test_init_starts_a_fresh_run_from_a_checkpoints_weights(sources, tmp_path):
    sim, real = sources
    first = train(_cfg(tmp_path / "a", sim, real, epochs=1))
    src, _, _ = load_checkpoint(first["last"])
    # zero epochs: the saved net is exactly the init weights (nothing trained on top)
    cfg = _cfg(tmp_path / "b", sim, real, epochs=1, init=str(first["last"]))
    cfg.train.lr = 0.0
    res = train(cfg)
    got, _, extra = load_checkpoint(res["last"])
    assert extra["epoch"] == 1 and extra["config"]["config"]["init"] == str(first["last"])
    for k, v in src.state_dict().items():
        if k.endswith(("running_mean", "running_var", "num_batches_tracked")):
            continue  # batch-norm statistics still move in train mode at lr 0
        assert torch.equal(v, got.state_dict()[k]), k
    other = PointNet2Config(**{**TINY.__dict__, "num_steps": TINY.num_steps + 2})
    with pytest.raises(ValueError, match="init=.*do not match"):
        train(TrainConfig(**{**cfg.__dict__, "model": other, "out": str(tmp_path / "c")}))


def test_pointnet2_segmenter_in_predict(sources, tmp_path):
    from simstairs.apps.predict import PredictConfig, run as predict

    sim, real = sources
    res = train(_cfg(tmp_path / "run", sim, real, epochs=1))
    out = predict(PredictConfig(input=str(sim), index=0, segmenter="pointnet2",
                                checkpoint=res["last"], out=str(tmp_path / "m.json")))
    import json

    d = json.loads((tmp_path / "m.json").read_text())
    assert d["input"]["segmenter"] == "pointnet2" and "timing_s" in d
    assert out["num_treads"] == d["num_treads"]
    from simstairs.segmenters import SegmenterError

    with pytest.raises(SegmenterError, match="no such file"):
        predict(PredictConfig(input=str(sim), segmenter="pointnet2",
                              checkpoint=str(tmp_path / "nope.pt"), out=str(tmp_path / "x.json")))
    with pytest.raises(ValueError, match="cam_height_m"):
        predict(PredictConfig(input=str(sim), segmenter="pointnet2", cam_height_m=-1.0,
                              out=str(tmp_path / "y.json")))


def test_predict_passes_the_camera_height(sources, tmp_path, monkeypatch, height_spy):
    import simstairs.apps.predict as app

    seen, fake = height_spy
    monkeypatch.setattr(app, "get_segmenter", fake)
    sim, _ = sources
    for h, want in ((1.1, 1.1), (0.0, None)):  # 0: unknown
        app.run(app.PredictConfig(input=str(sim), segmenter="oracle", cam_height_m=h,
                                  out=str(tmp_path / "m.json")))
        assert seen[-1] == want


def test_sparse_treads_become_non_step(sources):
    lab = np.array([0] * 5 + [1] * 40 + [2] * 10 + [3] * 30 + [-1] * 2, dtype=np.int16)
    got = drop_sparse_treads(lab, 30)
    assert got.dtype == lab.dtype
    assert np.array_equal(got, np.where(lab == 2, 0, lab))  # only tread 2 (10 points) goes
    sim, real = sources
    srcs = [SourceConfig(str(sim)), SourceConfig(str(real))]
    plain, _ = load_data(DataConfig(sources=srcs, val_fraction=0.34), seed=0)
    kept, _ = load_data(DataConfig(sources=srcs, val_fraction=0.34, min_tread_points=300),
                        seed=0)
    dropped = 0
    for a, b in zip((c for s in plain for c in s), (c for s in kept for c in s)):
        counts = np.bincount(np.maximum(a.labels, 0))
        sparse = np.isin(a.labels, [k for k in range(1, counts.size) if 0 < counts[k] < 300])
        assert np.all(b.labels[sparse] == 0)  # treads under 300 points: non-step
        assert np.array_equal(b.labels[~sparse], a.labels[~sparse])  # the rest as it was
        dropped += int(sparse.any())
    assert dropped > 0  # the threshold did drop some tread
    with pytest.raises(ValueError, match="data.min_tread_points"):
        load_data(DataConfig(sources=srcs, min_tread_points=-1), seed=0)


def test_class_tread_labels(sources):
    from simstairs.nn.train import class_tread_labels

    lab = np.array([0, 0, 1, 1, 2, 0, -1], dtype=np.int16)
    cls = np.array([1, 2, 2, 2, 2, 2, 0], dtype=np.uint8)  # points 1 and 5: tread, step 0
    got = class_tread_labels(lab, cls)
    assert got.dtype == lab.dtype and got.tolist() == [0, 3, 1, 1, 2, 3, -1]
    assert class_tread_labels(np.zeros(3, np.int16), np.full(3, 2)).tolist() == [1, 1, 1]
    sim, real = sources
    srcs = [SourceConfig(str(sim)), SourceConfig(str(real))]
    plain, plain_val = load_data(DataConfig(sources=srcs, val_fraction=0.34), seed=0)
    cl, cl_val = load_data(DataConfig(sources=srcs, val_fraction=0.34, tread_labels="class"),
                           seed=0)
    changed = 0
    for a, b in zip(plain[0], cl[0]):  # synthetic training clouds: step-0 treads become treads
        step0_tread = (a.cls == 2) & (a.labels == 0)
        assert np.array_equal(b.labels > 0, (a.labels > 0) | step0_tread)
        assert np.array_equal(b.labels[~step0_tread], a.labels[~step0_tread])
        changed += int(step0_tread.any())
    assert changed > 0  # the fixture holds tread-class points of step 0
    for a, b in zip(plain[1], cl[1]):  # real (no classes): as it was
        assert a.cls is None and np.array_equal(a.labels, b.labels)
    for a, b in zip((c for s in plain_val for c in s), (c for s in cl_val for c in s)):
        assert np.array_equal(a.labels, b.labels)  # validation keeps the paper labels
    with pytest.raises(ValueError, match="data.tread_labels must be one of"):
        load_data(DataConfig(sources=srcs, tread_labels="nope"), seed=0)


def test_small_tread_weights(sources, tmp_path):
    # cloud 0: non-step, tread 1 with 400 points, tread 2 with 30, one unlabelled point;
    # cloud 1: tread 3 with 3 points (capped at the boost)
    lab = np.zeros((2, 500), np.int64)
    lab[0, :400], lab[0, 400:430], lab[0, 499] = 1, 2, -1
    lab[1, :3] = 3
    w = small_tread_weights(lab, boost=4.0, ref_points=300)
    assert np.all(w[0, :400] == 1.0) and np.all(w[0, 430:] == 1.0)
    assert np.allclose(w[0, 400:430], np.sqrt(300 / 30))
    assert np.all(w[1, :3] == 4.0) and np.all(w[1, 3:] == 1.0)
    assert np.all(small_tread_weights(lab, 1.0, 300) == 1.0)
    with pytest.raises(ValueError, match="small_tread_boost"):
        small_tread_weights(lab, 0.5, 300)
    # the same one-epoch run with and without the boost: the weights reach the loss
    sim, real = sources
    ce = []
    for name, boost in (("off", 1.0), ("on", 3.0)):
        cfg = _cfg(tmp_path / name, sim, real, epochs=1)
        cfg.train.small_tread_boost, cfg.train.small_tread_points = boost, 100
        train(cfg)
        ce.append(float(next(csv.DictReader(open(tmp_path / name / "log.csv")))["train_ce"]))
    assert np.isfinite(ce).all() and ce[0] != ce[1]
    cfg.train.small_tread_boost = 0.5
    with pytest.raises(ValueError, match="small_tread_boost"):
        train(cfg)


def test_bad_training_config(sources, tmp_path):
    sim, real = sources
    cfg = _cfg(tmp_path, sim, real)
    cfg.train.loss = "focal"
    with pytest.raises(ValueError, match="train.loss"):
        train(cfg)
    cfg = _cfg(tmp_path, sim, real)
    cfg.train.focal_gamma = -2.0
    with pytest.raises(ValueError, match="train.focal_gamma must be a finite number >= 0, got -2.0"):
        train(cfg)
    cfg = _cfg(tmp_path, sim, real)
    cfg.augment = [{"name": "flip"}]
    with pytest.raises(ValueError, match="unknown augmentation 'flip'"):
        train(cfg)
    cfg = _cfg(tmp_path, sim, real)  # TINY learns the order (model.order=net)
    cfg.data.tread_labels = "class"
    with pytest.raises(ValueError, match="tread_labels=class needs model.order=height"):
        train(cfg)


def test_cli_train_config_equals_the_schema_defaults():
    from simstairs.cli import compose

    assert compose("train", []) == TrainConfig()


def test_model_presets():
    from simstairs.cli import compose
    from simstairs.nn.pointnet2 import tread_model

    assert compose("train", ["model=tread"]).model == tread_model()
    assert compose("train", ["model=lite"]).model == PointNet2Config(width="lite")
    assert compose("train", ["model=ssg"]).model == PointNet2Config(width="ssg")
    assert tread_model().order == "height" and PointNet2Config().order == "net"


def test_predict_without_up_aligns_the_net_by_the_estimate(sources, tmp_path):
    import json

    from simstairs.apps.predict import PredictConfig, run

    sim, _ = sources
    up_cam = SimDataset(sim)[0].cloud.up_cam
    for use_up, source in ((False, "estimated"), (True, "given")):
        out = tmp_path / f"p{use_up}.json"
        run(PredictConfig(input=str(sim), segmenter="pointnet2", use_sample_up=use_up,
                          out=str(out)))
        d = json.loads(out.read_text())["input"]
        assert d["up_source"] == source
        used = np.asarray(d["segmenter_up"])
        assert np.degrees(np.arccos(np.clip(used @ up_cam, -1, 1))) < 3.0
    out = tmp_path / "o.json"
    run(PredictConfig(input=str(sim), segmenter="oracle", use_sample_up=False, out=str(out)))
    assert json.loads(out.read_text())["input"]["up_source"] == "none"


def test_cloud_only_labels_follow_a_rotated_camera(sources):
    # the same cloud seen by a camera pitched 10 deg further down and rolled 4 deg: the up is
    # estimated on each, so the net sees (nearly) the same aligned cloud and labels it alike
    from scipy.spatial.transform import Rotation

    from simstairs.segmenters import get_segmenter

    sim, _ = sources
    seg = get_segmenter("pointnet2")
    R = Rotation.from_euler("xz", [10.0, 4.0], degrees=True).as_matrix()
    agree = []
    for s in list(SimDataset(sim))[:4]:
        pts = s.cloud.points.astype(np.float64)
        info_a, info_b = {}, {}
        a = seg(pts, rng=np.random.default_rng(0), info=info_a)
        b = seg(pts @ R.T, rng=np.random.default_rng(0), info=info_b)
        up_a, up_b = np.asarray(info_a["up"]), np.asarray(info_b["up"])
        assert np.degrees(np.arccos(np.clip(up_b @ (R @ up_a), -1, 1))) < 2.0
        agree.append(np.mean(a == b))
    assert np.median(agree) > 0.95, agree


def test_a_cloud_in_another_frame_convention_gets_the_same_labels(sources):
    # the same cloud in a ROS body frame (x forward, y left, z up) with its up given: the
    # net's input is turned to look along +z as in training, so it labels it alike
    from simstairs.segmenters import get_segmenter

    sim, _ = sources
    seg = get_segmenter("pointnet2")
    M = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])  # optical -> ROS
    agree = []
    for s in SimDataset(sim):
        pts, up = s.cloud.points.astype(np.float64), s.cloud.up_cam
        a = seg(pts, up=up, rng=np.random.default_rng(0))
        b = seg(pts @ M.T, up=M @ up, rng=np.random.default_rng(0))
        agree.append(np.mean(a == b))
    assert min(agree) > 0.99, agree  # unturned, a 90 deg yaw costs up to 3 % of the labels
