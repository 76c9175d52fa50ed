"""Ground truth of one labeled cloud in the form the metrics compare against."""

from __future__ import annotations

import numpy as np

from simstairs.eval.metrics import FrameTruth
from simstairs.sensor.cloud import LabeledCloud


def visible_steps(cloud: LabeledCloud, min_points: int = 30) -> np.ndarray:
    """(S,) bool: treads (not landings) with at least `min_points` points in the cloud.

    A tread with a handful of points cannot be modeled (the paper labels such ambiguous
    steps negative), so it does not count as visible for FP/FN.
    """
    return (cloud.visible_count >= min_points) & ~cloud.truth.is_landing


def frame_truth(cloud: LabeledCloud, min_points: int = 30) -> FrameTruth:
    """FrameTruth of `cloud` (camera frame, steps in approach order).

    True h and d are the means over consecutive visible step pairs (j, j+1) of the rise onto
    step j+1 and the going of step j: what Eq. 5/6 measure from the centres of j and j+1.
    With no visible pair, h and d are NaN (undefined), and they are not scored.
    """
    t = cloud.truth
    vis = visible_steps(cloud, min_points)
    pairs = np.flatnonzero(vis[:-1] & vis[1:])
    h = float(np.mean(t.rise_m[pairs + 1])) if len(pairs) else float("nan")
    going = t.going_m[pairs]
    d = float(np.mean(going)) if len(pairs) and np.isfinite(going).all() else float("nan")
    centres = np.where(vis[:, None], cloud.visible_center, np.nan)
    return FrameTruth(visible_centers=centres, full_centers=t.tread_center,
                      normals=t.tread_normal, num_visible=int(vis.sum()), step_height_m=h,
                      step_depth_m=d, direction="up" if cloud.approach == "ascending" else "down")
