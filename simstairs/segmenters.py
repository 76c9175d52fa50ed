"""Segmenters: one interface, `labels = segment(points, up=..., labels=...)`.

Each returns (N,) int16 labels in the paper's convention (0 = non-step, k >= 1 = step order,
1 = the first step the robot would step onto), which `simstairs.modeling.model_stairs` takes.
- `oracle`: the ground-truth labels that come with a sample (modeling on known geometry);
- `baseline`: the learning-free plane-segmentation method (simstairs.baselines);
- `pointnet2`: the learned segmenter (comes with the learning work; not available yet).
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

SEGMENTERS = ("oracle", "baseline")

Segmenter = Callable[..., np.ndarray]


class SegmenterError(ValueError):
    pass


def _oracle(points: np.ndarray, *, up=None, labels=None, rng=None) -> np.ndarray:
    if labels is None:
        raise SegmenterError("segmenter=oracle needs ground-truth labels: use one of our samples, "
                             "a PLY with a `label` property or the paper's TXT")
    labels = np.asarray(labels)
    if labels.shape != (len(points),):
        raise SegmenterError(f"oracle labels must have shape ({len(points)},), got {labels.shape}")
    return labels.astype(np.int16)


def get_segmenter(name: str, cfg: Any = None) -> Segmenter:
    """The segment function called `name` (cfg: that segmenter's config, or None)."""
    if name == "oracle":
        return _oracle
    if name == "baseline":
        from simstairs.baselines import BaselineConfig, segment_baseline

        bcfg = cfg if cfg is not None else BaselineConfig()

        def _baseline(points, *, up=None, labels=None, rng=None):
            return segment_baseline(points, up=up, cfg=bcfg, rng=rng)

        return _baseline
    if name == "pointnet2":
        raise SegmenterError("segmenter=pointnet2 is not available yet (the learning issue adds it)")
    raise SegmenterError(f"segmenter must be one of {SEGMENTERS}, got {name!r}")
