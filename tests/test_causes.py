"""simstairs.eval.causes on a hand-made frame whose every cause is known."""

from __future__ import annotations

import json

import numpy as np
import pytest

from simstairs.eval.causes import aggregate_causes, frame_causes
from simstairs.eval.metrics import FrameTruth, frame_errors
from simstairs.modeling import StairModel, Tread

UP = np.array([0.0, -1.0, 0.0])
# three visible steps 0.3 m apart (match radius 0.15 m); step 4 has 10 points (not visible)
VIS = np.array([[0.0, 0.0, 1.0], [0.0, -0.17, 1.3], [0.0, -0.34, 1.6]])
TRUTH = FrameTruth(visible_centers=VIS, full_centers=VIS, normals=np.tile(UP, (3, 1)),
                   num_visible=3, step_height_m=0.17, step_depth_m=0.30)
COUNTS = np.array([40, 40, 40, 10])
OTHER, FLOOR, TREAD, RISER = 0, 1, 2, 3


def _model(treads):
    """treads: (index, label, centre)."""
    tt = tuple(Tread(index=i, label=lb, center=np.asarray(c, float), normal=UP, offset=0.0,
                     num_points=40, num_inliers=40, inlier_ratio=1.0, plane_rms_m=0.0,
                     extent_m=np.zeros(2), fit_normal=UP) for i, lb, c in treads)
    return StairModel(num_treads=len(tt), treads=tt, step_height_m=None, step_depth_m=None,
                      step_heights_m=(), step_depths_m=(), pairs=(), direction="up",
                      correction_method="none", R=np.eye(3), up=UP, riser_normal=None,
                      centers_corrected=np.array([t.center for t in tt]).reshape(-1, 3),
                      navigation=())


def _cloud():
    """Per-point truth: 40 tread points for each of steps 1-3, 10 for step 4, 40 floor,
    40 riser, 40 other."""
    cls = np.r_[np.full(130, TREAD), np.full(40, FLOOR), np.full(40, RISER), np.full(40, OTHER)]
    step = np.r_[np.repeat([1, 2, 3], 40), np.full(10, 4), np.zeros(120, int)]
    return cls, step


def test_each_unmatched_tread_and_missed_step_gets_its_cause():
    cls, step = _cloud()
    labels = np.zeros(cls.size, np.int16)
    labels[step == 1] = 1                     # step 1, matched
    labels[(step == 2) & (cls == TREAD)] = 5  # step 2's tread, but its centre put 0.3 m aside
    labels[step == 4] = 4                     # a tread the truth does not count (10 points)
    labels[cls == FLOOR] = 2                  # the floor called tread
    labels[cls == RISER] = 6
    model = _model([(1, 1, VIS[0]), (2, 2, [2.0, 0.0, 0.5]), (3, 0, [3.0, 0.0, 3.0]),
                    (4, 4, [0.0, -0.51, 1.9]), (5, 5, VIS[1] + [0.3, 0.0, 0.0]),
                    (6, 6, [-2.0, 0.0, 1.0])])
    fe = frame_errors(model, TRUTH)
    got = frame_causes(model, fe, labels, cls, step, COUNTS, 30)
    assert got["unmatched_pred"] == ["floor", "completion", "tread_sparse", "tread_misplaced",
                                     "riser"]
    # steps 2 and 3 are beyond step 1, the only match; step 2 labelled (as tread 5), 3 not
    assert got["missed"] == [{"position": "beyond", "labelled": "labelled>=0.5"},
                             {"position": "beyond", "labelled": "labelled<0.1"}]
    json.dumps(got)


def test_missed_positions_and_labelled_share():
    cls, step = _cloud()
    labels = np.zeros(cls.size, np.int16)
    labels[np.flatnonzero(step == 2)[:8]] = 2  # 8 of step 2's 40 points: 0.2
    gap = frame_errors(_model([(1, 1, VIS[0]), (3, 3, VIS[2])]), TRUTH)
    got = frame_causes(_model([(1, 1, VIS[0]), (3, 3, VIS[2])]), gap, labels, cls, step,
                       COUNTS, 30)
    assert got == {"unmatched_pred": [],
                   "missed": [{"position": "gap", "labelled": "labelled0.1-0.5"}]}
    before = _model([(1, 2, VIS[1]), (2, 3, VIS[2])])
    got = frame_causes(before, frame_errors(before, TRUTH), labels, cls, step, COUNTS, 30)
    assert [m["position"] for m in got["missed"]] == ["before"]
    none = _model([])
    got = frame_causes(none, frame_errors(none, TRUTH), labels, cls, step, COUNTS, 30)
    assert [m["position"] for m in got["missed"]] == ["no_match"] * 3
    agg = aggregate_causes([got, got])
    assert agg["missed_by_position"] == {"no_match": 6}
    assert agg["missed"]["no_match / labelled<0.1"] == 4
    assert agg["missed"]["no_match / labelled0.1-0.5"] == 2
    assert aggregate_causes([])["unmatched_pred"] == {}


def test_shapes_are_checked():
    cls, step = _cloud()
    m = _model([])
    with pytest.raises(ValueError, match="cls and step"):
        frame_causes(m, frame_errors(m, TRUTH), np.zeros(cls.size), cls[:-1], step, COUNTS, 30)
