"""simstairs.eval.metrics on hand-made cases with known answers."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from simstairs.eval.metrics import FrameTruth, aggregate, frame_errors, label_iou, match_treads
from simstairs.modeling import StairModel, Tread, model_stairs
from simstairs.testing.synthetic import analytic_stair_cloud

UP = np.array([0.0, -1.0, 0.0])
VIS = np.array([[0.0, 0.0, 1.0], [0.0, -0.17, 1.3], [0.0, -0.34, 1.6]])
FULL = VIS + [0.05, 0.0, 0.0]
TRUTH = FrameTruth(visible_centers=VIS, full_centers=FULL, normals=np.tile(UP, (3, 1)),
                   num_visible=3, step_height_m=0.17, step_depth_m=0.30, direction="up")


def _model(centers, normals=None, h=None, d=None, direction="up") -> StairModel:
    centers = np.asarray(centers, dtype=float).reshape(-1, 3)
    normals = np.tile(UP, (len(centers), 1)) if normals is None else np.asarray(normals, float)
    treads = tuple(Tread(index=i + 1, label=i + 1, center=c, normal=n, offset=0.0,
                         num_points=100, num_inliers=100, inlier_ratio=1.0, plane_rms_m=0.0,
                         extent_m=np.zeros(2), fit_normal=n)
                   for i, (c, n) in enumerate(zip(centers, normals)))
    return StairModel(num_treads=len(treads), treads=treads, step_height_m=h, step_depth_m=d,
                      step_heights_m=(), step_depths_m=(), pairs=(), direction=direction,
                      correction_method="none", R=np.eye(3), up=UP, riser_normal=None,
                      centers_corrected=centers, navigation=())


def _frames():
    tilted = np.tile([0.0, -0.6, 0.8], (3, 1))  # cos with UP = 0.6
    a = frame_errors(_model(VIS + [0.03, 0.0, 0.04], tilted, h=0.18, d=0.28), TRUTH)
    b = frame_errors(_model(VIS[:2], h=0.17, d=0.30), TRUTH)                       # one missed
    c = frame_errors(_model(np.vstack([VIS[:2], [1.0, 0.0, 1.0]]), h=0.16, d=0.31), TRUTH)
    d = frame_errors(_model(np.vstack([VIS, [0.0, -0.51, 1.9]]), h=0.17, d=0.30), TRUTH)
    e = frame_errors(_model(np.zeros((0, 3)), direction="unknown"), TRUTH)         # nothing
    return a, b, c, d, e


def test_exact_frame_errors():
    a, b, c, d, e = _frames()
    assert a["count_outcome"] == "ok" and not a["fp"] and not a["fn"] and a["misplaced"] == 0
    assert a["height_error_m"] == pytest.approx(0.01, abs=1e-12)
    assert a["depth_error_m"] == pytest.approx(0.02, abs=1e-12)
    assert a["cpe_visible_m"] == pytest.approx(0.05, abs=1e-12)
    assert a["cpe_full_m"] == pytest.approx(math.sqrt(0.02**2 + 0.04**2), abs=1e-12)
    assert a["ne"] == pytest.approx(0.6, abs=1e-12)
    assert a["tp"] == 3 and a["unmatched_pred"] == [] and a["unmatched_true"] == []
    assert [(m["pred_index"], m["true_step"]) for m in a["matches"]] == [(1, 1), (2, 2), (3, 3)]
    assert a["matches"][0]["distance_m"] == pytest.approx(0.05, abs=1e-12)
    assert a["direction_ok"] is True

    assert b["count_outcome"] == "fn" and b["fn"] and not b["fp"] and b["unmatched_true"] == [3]
    assert b["height_error_m"] == pytest.approx(0.0, abs=1e-12) and b["ne"] == pytest.approx(1.0)

    assert c["count_outcome"] == "ok" and c["misplaced"] == 1 and c["fp"] and not c["fn"]
    assert c["unmatched_pred"] == [3] and c["unmatched_true"] == [3] and c["tp"] == 2

    assert d["count_outcome"] == "fp" and d["fp"] and d["misplaced"] == 1 and d["tp"] == 3

    assert e["count_outcome"] == "fn" and e["fn"] and not e["fp"] and e["tp"] == 0
    assert e["height_error_m"] is None and e["cpe_visible_m"] is None and e["ne"] is None
    assert e["direction_ok"] is False


def test_exact_aggregate():
    frames = list(_frames())
    agg = aggregate(frames, timings=[0.1, 0.2, 0.3, 0.4, 0.5])
    assert agg["num_frames"] == 5
    assert agg["FP_pct"] == pytest.approx(40.0) and agg["FN_pct"] == pytest.approx(40.0)
    # d predicts one tread too many; c as many as visible, one of them where none is
    assert agg["FP_count_pct"] == pytest.approx(20.0)
    assert agg["FP_misplaced_pct"] == pytest.approx(20.0)
    assert agg["n_height"] == 4 and agg["n_depth"] == 4
    assert agg["HE_m"] == pytest.approx((0.01 + 0.0 + 0.01 + 0.0) / 4, abs=1e-12)
    assert agg["DE_m"] == pytest.approx((0.02 + 0.0 + 0.01 + 0.0) / 4, abs=1e-12)
    assert agg["CPE_visible_m"] == pytest.approx((0.05 + 0 + 0 + 0) / 4, abs=1e-12)
    # Pooled over the 3 + 2 + 2 + 3 matched treads: three at cos 0.6, seven at 1.
    assert agg["NE"] == pytest.approx((3 * 0.6 + 7 * 1.0) / 10, abs=1e-12)
    assert agg["precision"] == pytest.approx(10 / (3 + 2 + 3 + 4 + 0))
    assert agg["recall"] == pytest.approx(10 / 15)
    assert agg["TC_median_s"] == pytest.approx(0.3) and agg["TC_p95_s"] == pytest.approx(0.48)
    assert agg["mIoU"] is None and agg["class_iou"] == []
    json.dumps(agg, allow_nan=False)
    empty = aggregate([])
    assert empty["num_frames"] == 0 and empty["DE_m"] is None and empty["FP_pct"] is None
    assert empty["FP_count_pct"] is None and empty["FP_misplaced_pct"] is None
    # fewer treads than visible, one of them misplaced: FN and (misplaced) FP at once
    g = aggregate([frame_errors(_model(np.vstack([VIS[0], [1.0, 0.0, 1.0]])), TRUTH)])
    assert g["FN_pct"] == 100.0 and g["FP_pct"] == 100.0
    assert g["FP_count_pct"] == 0.0 and g["FP_misplaced_pct"] == 100.0
    assert empty["TC_median_s"] is None


def test_matching_rule_radius_and_greedy():
    true = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.3]])
    # radius 0.15: at 0.14 matches, at 0.16 does not
    assert match_treads([[0.14, 0.0, 0.0]], true, 0.15) == [(0, 0, pytest.approx(0.14))]
    assert match_treads([[0.16, 0.0, 0.0]], true, 0.15) == []
    # two predictions near step 1: the closer one wins, the other stays unmatched
    got = match_treads([[0.1, 0.0, 0.0], [0.02, 0.0, 0.0]], true, 0.15)
    assert [(i, k) for i, k, _ in got] == [(1, 0)]
    # invisible (NaN) steps never match
    assert match_treads([[0.0, 0.0, 0.3]], [[np.nan] * 3, [0.0, 0.0, 0.3]], 0.15)[0][:2] == (0, 1)
    truth = FrameTruth(VIS, FULL, np.tile(UP, (3, 1)), 3, 0.17, 0.30)
    f = frame_errors(_model(VIS + [0.0, 0.0, 0.16]), truth)  # beyond 0.5 * going = 0.15
    assert f["tp"] == 0 and f["misplaced"] == 3 and f["fp"]
    f = frame_errors(_model(VIS + [0.0, 0.0, 0.16]), truth, match_radius_m=0.2)
    assert f["tp"] == 3 and not f["fp"]


def test_prediction_where_no_stair_is_fp():
    truth = FrameTruth(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3)), 0, math.nan, math.nan)
    f = frame_errors(_model([[0.0, 0.0, 1.0]], h=None), truth)
    assert f["fp"] and f["count_outcome"] == "fp" and f["misplaced"] == 1
    assert f["cpe_visible_m"] is None and f["height_error_m"] is None
    ok = frame_errors(_model(np.zeros((0, 3)), direction="unknown"), truth)
    assert not ok["fp"] and not ok["fn"] and ok["count_outcome"] == "ok"


def test_label_iou_exact():
    pred = np.array([0, 0, 1, 1, 2, 2])
    true = np.array([0, 1, 1, 1, 2, 0])
    inter, union = label_iou(pred, true)
    assert inter == [1, 2, 1] and union == [3, 3, 2]
    f = frame_errors(_model(VIS), TRUTH, pred_labels=pred, true_labels=true)
    assert f["label_iou"] == pytest.approx([1 / 3, 2 / 3, 1 / 2])
    assert f["miou"] == pytest.approx(0.5)
    # A second frame with class 3 only in the truth: pooled per-class IoU.
    g = frame_errors(_model(VIS), TRUTH, pred_labels=np.array([0, 0]),
                     true_labels=np.array([0, 3]))
    assert g["label_union"] == [2, 0, 0, 1] and g["label_iou"] == [0.5, None, None, 0.0]
    agg = aggregate([f, g])
    assert agg["class_iou"] == pytest.approx([2 / 5, 2 / 3, 1 / 2, 0.0])
    assert agg["mIoU"] == pytest.approx((2 / 5 + 2 / 3 + 1 / 2 + 0.0) / 4)
    with pytest.raises(ValueError, match="shape"):
        label_iou([0, 1], [0])
    with pytest.raises(ValueError, match="both"):
        frame_errors(_model(VIS), TRUTH, pred_labels=pred)


def test_frame_truth_validation():
    with pytest.raises(ValueError, match=r"visible_centers must have shape \(K, 3\)"):
        FrameTruth(np.zeros((3, 2)), FULL, np.tile(UP, (3, 1)), 3, 0.17, 0.3)
    with pytest.raises(ValueError, match="full_centers has 2 rows; expected K = 3"):
        FrameTruth(VIS, FULL[:2], np.tile(UP, (3, 1)), 3, 0.17, 0.3)
    with pytest.raises(ValueError, match=r"num_visible must be an int in \[0, 3\]; got 4"):
        FrameTruth(VIS, FULL, np.tile(UP, (3, 1)), 4, 0.17, 0.3)
    with pytest.raises(ValueError, match="direction"):
        FrameTruth(VIS, FULL, np.tile(UP, (3, 1)), 3, 0.17, 0.3, direction="sideways")


def test_end_to_end_on_analytic_cloud():
    c = analytic_stair_cloud(yaw_deg=20, pitch_deg=35)
    m = model_stairs(c.points, c.labels)
    truth = FrameTruth(c.tread_centers, c.tread_centers, np.tile(c.up, (5, 1)), 5,
                       c.rise_m, c.going_m, direction="up")
    f = frame_errors(m, truth, pred_labels=c.labels, true_labels=c.labels)
    assert f["count_outcome"] == "ok" and f["tp"] == 5 and not f["fp"] and not f["fn"]
    assert f["height_error_m"] < 1e-6 and f["depth_error_m"] < 1e-6
    assert f["cpe_visible_m"] < 1e-9 and f["ne"] > 0.999999 and f["miou"] == 1.0
    agg = aggregate([f], timings=[m.timing_s["total"]])
    assert agg["precision"] == 1.0 and agg["recall"] == 1.0
    json.dumps(agg, allow_nan=False)
    json.dumps(f, allow_nan=False)
