"""Why a frame's FP / FN happened, from the truth the generator knows (beyond the paper).

`frame_causes` looks at one frame after `frame_errors`:
- each predicted tread that matches no visible step (the "misplaced" part of FP): the truth
  class most of its points carry (docs/design.md §3: other, floor, tread, riser, side), split for
  tread into a visible step labelled in the wrong place (`tread_misplaced`: e.g. part of a
  far tread's width, its centre more than the match radius off) and a step with fewer
  visible points than the truth counts (`tread_sparse`); a tread completion found from
  unlabelled points has no label of its own (`completion`);
- each visible step no predicted tread matches (FN's treads): where it lies against the
  steps that were matched (`before` the first, in a `gap`, `beyond` the last; `no_match`
  when nothing matched) and how much of its tread the segmenter labelled (`labelled<0.1`,
  `labelled0.1-0.5`, `labelled>=0.5`: the share of its tread-class points with a label > 0).
`aggregate_causes` sums those over frames. Plain JSON throughout.
"""

from __future__ import annotations

from collections import Counter
from typing import Sequence

import numpy as np

from simstairs.procgen.geometry import CLASS_NAMES, TREAD

__all__ = ["frame_causes", "aggregate_causes"]


def frame_causes(model, fe: dict, pred_labels: np.ndarray, cls: np.ndarray, step: np.ndarray,
                 visible_count: np.ndarray, min_points: int) -> dict:
    """Causes of one frame's unmatched predicted treads and unmatched visible steps.

    model: the StairModel scored by `fe` (= frame_errors(model, truth, ...)); pred_labels:
    (N,) the labels the modeling received (0 non-step; for a `model.order=height` net, after
    its height ordering, so a level the ordering dropped counts as unlabelled); cls, step:
    (N,) the sample's per-point truth class and step index, same point order; visible_count:
    (S,) points per step in the cloud; min_points: frame_truth's visible-tread count. A tread
    split off a label shares that label's points.
    Returns {"unmatched_pred": [class, ...], "missed": [{"position", "labelled"}, ...]}.
    """
    labels = np.asarray(pred_labels)
    cls = np.asarray(cls)
    step = np.asarray(step)
    n = labels.shape[0]
    if cls.shape != (n,) or step.shape != (n,):
        raise ValueError(f"cls and step must have shape ({n},) like pred_labels; got "
                         f"{cls.shape} and {step.shape}")
    matched = {m["pred_index"] for m in fe["matches"]}
    kinds = []
    for t in model.treads:
        if t.index in matched:
            continue
        pts = labels == t.label if t.label > 0 else np.zeros(n, dtype=bool)
        if not pts.any():
            kinds.append("completion")
            continue
        pairs, counts = np.unique(np.stack([cls[pts], step[pts]], axis=1), axis=0,
                                  return_counts=True)
        c, k = (int(v) for v in pairs[np.argmax(counts)])
        if c == TREAD and k >= 1:
            sparse = k > len(visible_count) or visible_count[k - 1] < min_points
            kinds.append("tread_sparse" if sparse else "tread_misplaced")
        else:
            kinds.append(CLASS_NAMES[c] if 0 <= c < len(CLASS_NAMES) else f"class {c}")
    hit = [m["true_step"] for m in fe["matches"]]
    missed = []
    for k in fe["unmatched_true"]:
        if not hit:
            position = "no_match"
        else:
            position = "before" if k < min(hit) else "beyond" if k > max(hit) else "gap"
        sel = (cls == TREAD) & (step == k)
        share = float(np.mean(labels[sel] > 0)) if sel.any() else 0.0
        labelled = ("labelled<0.1" if share < 0.1 else
                    "labelled0.1-0.5" if share < 0.5 else "labelled>=0.5")
        missed.append({"position": position, "labelled": labelled})
    return {"unmatched_pred": kinds, "missed": missed}


def aggregate_causes(causes: Sequence[dict]) -> dict:
    """Counts over frames: unmatched predicted treads by truth class; missed visible steps by
    position, by labelled share, and by both ("position / labelled")."""
    pred, pos, lab, both = Counter(), Counter(), Counter(), Counter()
    for c in causes:
        pred.update(c["unmatched_pred"])
        for m in c["missed"]:
            pos[m["position"]] += 1
            lab[m["labelled"]] += 1
            both[f"{m['position']} / {m['labelled']}"] += 1
    return {"unmatched_pred": dict(pred.most_common()),
            "missed_by_position": dict(pos.most_common()),
            "missed_by_labelled": dict(lab.most_common()),
            "missed": dict(both.most_common())}
