"""The learning core: PointNet++ segmentation (`pointnet2`), numba sampling/grouping indices
(`ops`, numpy only), the CSCE loss (`loss`), the training-time augmentations (`augment`,
numpy only) and the trainer (`train`).

Names are imported lazily, so `import simstairs.nn.ops` (e.g. in a data pipeline) does not
import torch.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "PointNet2Config": "pointnet2", "PointNet2Seg": "pointnet2", "tread_model": "pointnet2",
    "CheckpointError": "pointnet2",
    "validate_config": "pointnet2", "prepare_inference": "pointnet2",
    "select_input": "pointnet2",
    "predict_labels": "pointnet2", "save_checkpoint": "pointnet2",
    "load_checkpoint": "pointnet2", "resolve_device": "pointnet2",
    "fuse_for_inference": "pointnet2",
    "CloudIndices": "ops", "BatchIndices": "ops", "compute_indices": "ops",
    "collate_indices": "ops", "farthest_point_sample": "ops", "ball_query": "ops",
    "three_nn": "ops", "voxel_select": "ops", "range_select": "ops", "estimate_normals": "ops",
    "csce_loss": "loss", "curvature_suppression": "loss",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    mod = _EXPORTS.get(name)
    if mod is None:
        raise AttributeError(f"module 'simstairs.nn' has no attribute {name!r}")
    return getattr(importlib.import_module(f"simstairs.nn.{mod}"), name)


def __dir__() -> list[str]:
    return __all__
