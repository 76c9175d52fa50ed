"""The paper's metrics (section IV.B, docs/design.md §8) plus per-tread precision/recall and
label mIoU.

Per frame, `frame_errors(model, truth)` compares a `StairModel` with a `FrameTruth` given in
the same frame (usually the camera frame); `aggregate(frames, timings)` turns a list of
those dicts into DE, HE, FP, FN, CPE, NE, TC and the extras. Every output is plain JSON
(float, int, bool, str, list, None where undefined; never NaN).

Matching rule (per-tread precision/recall, NE, and the "tread where none is" part of FP):
a predicted tread matches a true step when the Euclidean distance between the predicted
centre and the step's visible centre is at most `match_radius_m` (default: half the true
going, 0.5 * truth.step_depth_m; 0.15 m when the going is unknown). Matching is one-to-one,
greedy by increasing distance (closest pairs first). Steps without a finite visible centre
(not visible) cannot be matched. Geometric matching is used rather than label IoU because
tread indices can change under splitting, and because it also judges predictions from
label-free segmenters.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

__all__ = ["FrameTruth", "frame_errors", "aggregate", "match_treads", "label_iou"]


@dataclass(frozen=True, eq=False)
class FrameTruth:
    """Ground truth of one frame, in the prediction's frame, steps ordered like the labels.

    visible_centers: (K, 3) m, mean of each step's visible tread points (rows of steps that
      are not visible may be NaN). full_centers: (K, 3) m, centres of the full tread
      rectangles. normals: (K, 3) unit tread normals (up). Row k - 1 is step k.
    num_visible: number of visible treads (the count FP/FN compare against).
    step_height_m, step_depth_m: true rise and going (positive, m; e.g. means over the
      visible pairs); NaN when undefined.
    direction: optional "up" / "down"; when given, frame_errors reports whether the model's
      direction agrees.
    """

    visible_centers: np.ndarray
    full_centers: np.ndarray
    normals: np.ndarray
    num_visible: int
    step_height_m: float
    step_depth_m: float
    direction: str | None = None

    def __post_init__(self) -> None:
        k = None
        for name in ("visible_centers", "full_centers", "normals"):
            arr = np.asarray(getattr(self, name), dtype=np.float64)
            if arr.size == 0:
                arr = arr.reshape(0, 3)  # no steps at all: accept [] as (0, 3)
            if arr.ndim != 2 or arr.shape[1] != 3:
                raise ValueError(f"FrameTruth.{name} must have shape (K, 3); got {arr.shape}")
            if k is not None and arr.shape[0] != k:
                raise ValueError(f"FrameTruth.{name} has {arr.shape[0]} rows; expected K = {k}")
            k = arr.shape[0]
            object.__setattr__(self, name, arr)
        nv = self.num_visible
        if isinstance(nv, bool) or not isinstance(nv, (int, np.integer)) or not 0 <= nv <= k:
            raise ValueError(f"FrameTruth.num_visible must be an int in [0, {k}]; got {nv!r}")
        object.__setattr__(self, "num_visible", int(nv))
        if self.direction not in (None, "up", "down"):
            raise ValueError(
                f"FrameTruth.direction must be None, 'up' or 'down'; got {self.direction!r}")


def _num(v) -> float | None:
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def match_treads(pred_centers: np.ndarray, true_centers: np.ndarray,
                 radius_m: float) -> list[tuple[int, int, float]]:
    """One-to-one greedy matching by increasing distance (see the module docstring).

    pred_centers: (P, 3); true_centers: (K, 3), NaN rows never match. Returns a list of
    (pred_row, true_row, distance_m) sorted by pred_row.
    """
    pred = np.asarray(pred_centers, dtype=np.float64).reshape(-1, 3)
    true = np.asarray(true_centers, dtype=np.float64).reshape(-1, 3)
    if pred.shape[0] == 0 or true.shape[0] == 0:
        return []
    dist = np.linalg.norm(pred[:, None, :] - true[None, :, :], axis=2)
    dist[~np.isfinite(dist)] = np.inf
    order = np.argsort(dist, axis=None, kind="stable")
    used_p, used_t, out = set(), set(), []
    for flat in order.tolist():
        i, k = divmod(flat, true.shape[0])
        d = dist[i, k]
        if not d <= radius_m:
            break  # sorted: every later pair is further (or inf)
        if i in used_p or k in used_t:
            continue
        used_p.add(i)
        used_t.add(k)
        out.append((i, k, float(d)))
    return sorted(out)


def label_iou(pred_labels, true_labels) -> tuple[list[int], list[int]]:
    """Per-class intersection and union counts over classes 0..C-1, C = 1 + the largest
    label in either array. pred_labels, true_labels: (N,) int."""
    p = np.asarray(pred_labels)
    t = np.asarray(true_labels)
    if p.ndim != 1 or t.ndim != 1 or p.shape != t.shape:
        raise ValueError(f"pred_labels and true_labels must both have shape (N,); got "
                         f"{p.shape} and {t.shape}")
    for name, arr in (("pred_labels", p), ("true_labels", t)):
        if arr.size and (arr.dtype.kind not in "iu" or arr.min() < 0):
            raise ValueError(f"{name} must be non-negative integers; got dtype {arr.dtype}")
    if p.size == 0:
        return [], []
    c = int(max(p.max(), t.max())) + 1
    inter = np.bincount(t[p == t], minlength=c)
    count_p = np.bincount(p, minlength=c)
    count_t = np.bincount(t, minlength=c)
    return inter.tolist(), (count_p + count_t - inter).tolist()


def frame_errors(model, truth: FrameTruth, pred_labels=None, true_labels=None, *,
                 match_radius_m: float | None = None) -> dict:
    """Errors of one frame. `model`: a simstairs.modeling.StairModel (anything with its
    `treads`, `step_height_m`, `step_depth_m`, `direction`).

    Keys:
      num_pred, num_true (= truth.num_visible);
      count_outcome: "fp" (more treads predicted than visible), "fn" (fewer), "ok";
      misplaced: predicted treads that match no visible step;
      fp: count_outcome == "fp" or misplaced > 0 (the paper's FP includes wrong positions);
      fn: count_outcome == "fn";
      height_error_m, depth_error_m: |predicted - true| overall h, d (None if undefined);
      direction_ok: model.direction == truth.direction (None when truth has no direction);
      cpe_visible_m, cpe_full_m: distance from the first predicted tread's centre (lowest
        index) to step 1's visible / full centre (None if no tread or no finite truth);
      ne: mean cosine similarity of matched tread normals (None without matches);
      matches: [{pred_index, true_step, distance_m, normal_cos}], tp = len(matches),
      unmatched_pred: predicted indices, unmatched_true: visible true steps left over;
      label_intersection, label_union, label_iou (per class, None where the union is
        empty), miou: only when both label arrays are given.
    """
    treads = tuple(model.treads)
    pred_c = np.array([t.center for t in treads], dtype=np.float64).reshape(-1, 3)
    pred_n = np.array([t.normal for t in treads], dtype=np.float64).reshape(-1, 3)
    k = truth.visible_centers.shape[0]
    if match_radius_m is None:
        going = truth.step_depth_m
        known = going is not None and math.isfinite(going) and going > 0
        match_radius_m = 0.5 * going if known else 0.15
    matches = match_treads(pred_c, truth.visible_centers, match_radius_m)

    num_pred, num_true = len(treads), truth.num_visible
    outcome = "fp" if num_pred > num_true else "fn" if num_pred < num_true else "ok"
    misplaced = num_pred - len(matches)
    out: dict = {
        "num_pred": num_pred,
        "num_true": num_true,
        "count_outcome": outcome,
        "misplaced": misplaced,
        "fp": outcome == "fp" or misplaced > 0,
        "fn": outcome == "fn",
    }

    def err(pred, true):
        if pred is None or true is None or not math.isfinite(true):
            return None
        return _num(abs(pred - true))

    out["height_error_m"] = err(model.step_height_m, truth.step_height_m)
    out["depth_error_m"] = err(model.step_depth_m, truth.step_depth_m)
    out["direction_ok"] = None if truth.direction is None else model.direction == truth.direction

    cpe_v = cpe_f = None
    if num_pred and k:
        cpe_v = _num(np.linalg.norm(pred_c[0] - truth.visible_centers[0]))
        cpe_f = _num(np.linalg.norm(pred_c[0] - truth.full_centers[0]))
    out["cpe_visible_m"], out["cpe_full_m"] = cpe_v, cpe_f

    rows = []
    for i, kk, d in matches:
        a, b = pred_n[i], truth.normals[kk]
        cos = float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)))
        rows.append({"pred_index": treads[i].index, "true_step": kk + 1, "distance_m": d,
                     "normal_cos": _num(cos)})
    cosines = [r["normal_cos"] for r in rows if r["normal_cos"] is not None]
    out["ne"] = _num(np.mean(cosines)) if cosines else None
    out["matches"] = rows
    out["tp"] = len(rows)
    matched_p = {i for i, _, _ in matches}
    matched_t = {kk for _, kk, _ in matches}
    out["unmatched_pred"] = [t.index for i, t in enumerate(treads) if i not in matched_p]
    visible = np.isfinite(truth.visible_centers).all(axis=1)
    out["unmatched_true"] = [kk + 1 for kk in range(k) if kk not in matched_t and visible[kk]]

    if (pred_labels is None) != (true_labels is None):
        raise ValueError("give both pred_labels and true_labels, or neither")
    if pred_labels is not None:
        inter, union = label_iou(pred_labels, true_labels)
        ious = [i / u if u else None for i, u in zip(inter, union)]
        present = [v for v in ious if v is not None]
        out["label_intersection"], out["label_union"] = inter, union
        out["label_iou"] = ious
        out["miou"] = _num(np.mean(present)) if present else None
    return out


def aggregate(frames: Sequence[dict], timings: Sequence[float] | None = None) -> dict:
    """Dataset metrics from `frame_errors` dicts and optional per-frame wall times (s).

    DE_m, HE_m: mean absolute depth / height error over frames where both are defined
      (n_depth, n_height say how many). FP_pct, FN_pct: percentage of frames flagged fp / fn.
      FP_pct splits into FP_count_pct (more treads predicted than visible) and
      FP_misplaced_pct (not more, but a predicted tread matches no visible step: a tread
      in the wrong place, e.g. one labelled over part of its width, its centre off).
    CPE_visible_m, CPE_full_m: mean over frames where defined. NE: mean cosine similarity
      over all matched treads of all frames (pooled). precision = matched / predicted
      treads, recall = matched / visible true treads (pooled over frames).
    mIoU: per-class IoU from intersections and unions summed over the frames that carry
      labels (class_iou), averaged over classes with a non-empty union.
    TC_median_s, TC_p95_s: median and 95th percentile (linear interpolation) of timings.
    None wherever there is nothing to average.
    """
    frames = list(frames)
    n = len(frames)

    def mean_of(key):
        vals = [f[key] for f in frames if f.get(key) is not None]
        return (_num(np.mean(vals)) if vals else None), len(vals)

    de, n_de = mean_of("depth_error_m")
    he, n_he = mean_of("height_error_m")
    cpe_v, _ = mean_of("cpe_visible_m")
    cpe_f, _ = mean_of("cpe_full_m")
    cos = [m["normal_cos"] for f in frames for m in f.get("matches", [])
           if m.get("normal_cos") is not None]
    tp = sum(f["tp"] for f in frames)
    n_pred = sum(f["num_pred"] for f in frames)
    n_true = sum(f["num_true"] for f in frames)

    inter = np.zeros(0, dtype=np.int64)
    union = np.zeros(0, dtype=np.int64)
    for f in frames:
        if "label_intersection" not in f:
            continue
        fi = np.asarray(f["label_intersection"], dtype=np.int64)
        fu = np.asarray(f["label_union"], dtype=np.int64)
        c = max(inter.size, fi.size)
        inter = np.pad(inter, (0, c - inter.size)) + np.pad(fi, (0, c - fi.size))
        union = np.pad(union, (0, c - union.size)) + np.pad(fu, (0, c - fu.size))
    class_iou = [(int(i) / int(u)) if u else None for i, u in zip(inter, union)]
    present = [v for v in class_iou if v is not None]

    t = np.asarray([] if timings is None else list(timings), dtype=np.float64)
    return {
        "num_frames": n,
        "DE_m": de, "n_depth": n_de,
        "HE_m": he, "n_height": n_he,
        "FP_pct": _num(100.0 * sum(bool(f["fp"]) for f in frames) / n) if n else None,
        "FN_pct": _num(100.0 * sum(bool(f["fn"]) for f in frames) / n) if n else None,
        "FP_count_pct": _num(100.0 * sum(f["count_outcome"] == "fp" for f in frames) / n)
        if n else None,
        "FP_misplaced_pct": _num(100.0 * sum(bool(f["fp"]) and f["count_outcome"] != "fp"
                                             for f in frames) / n) if n else None,
        "CPE_visible_m": cpe_v,
        "CPE_full_m": cpe_f,
        "NE": _num(np.mean(cos)) if cos else None,
        "precision": _num(tp / n_pred) if n_pred else None,
        "recall": _num(tp / n_true) if n_true else None,
        "mIoU": _num(np.mean(present)) if present else None,
        "class_iou": class_iou,
        "TC_median_s": _num(np.median(t)) if t.size else None,
        "TC_p95_s": _num(np.percentile(t, 95)) if t.size else None,
    }
