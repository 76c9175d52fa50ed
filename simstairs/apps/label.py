"""`simstairs label input=FILE segmenter=baseline|pointnet2 out=DIR`: label a real capture.

Runs a segmenter + modeling on the capture and writes, for a person to review:
`<name>.txt` (the paper's format, joins training through `data.sources`), `<name>.ply` (ours:
label, normals), `<name>.png` (fitted treads, centres, normals) and `<name>.json` (the model
with a per-tread confidence). Normals are estimated (kNN PCA) when the file has none.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from simstairs.baselines import BaselineConfig
from simstairs.io.files import ensure_out_dir, write_json
from simstairs.io.ply import write_ply_arrays
from simstairs.io.txt import write_txt_arrays
from simstairs.modeling import ModelingConfig, model_stairs
from simstairs.apps.predict import InputKeys, check_scale, read_input, unused_checkpoint
from simstairs.segmenters import get_segmenter
from simstairs.validation import check_int


@dataclass
class LabelConfig(InputKeys):
    #: a cloud file (.pcd .ply .txt), our shard / dataset folder, or a depth image (.png .npy,
    #: with fx fy cx cy or camera)
    input: str = ""
    index: int = 0
    segmenter: str = "baseline"
    checkpoint: str = ""
    #: gravity-up in the cloud's frame (empty: the file's own, else the camera frame's)
    up: list[float] = field(default_factory=list)
    out: str = "labeled"
    #: output file stem (empty: the input's)
    name: str = ""
    #: a tread whose confidence is below this is flagged for review in the JSON
    review_below: float = 0.6
    #: segment a random subset of at most this many points (0 = all) and give every other
    #: point its nearest segmented neighbour's label (the segmenters are tuned on ~10k points)
    max_points: int = 10000
    seed: int = 0
    modeling: ModelingConfig = field(default_factory=ModelingConfig)
    baseline: BaselineConfig = field(default_factory=BaselineConfig)


def tread_confidence(tread, median_rms: float, up: np.ndarray | None) -> float:
    """A [0, 1] score of how much a fitted tread can be trusted: the plane's inlier ratio x
    a support term (points / 200, capped) x a flatness term (plane RMS vs the median tread's)
    x, with an up vector, |cos| between the tread's own plane normal (`fit_normal`: the
    reported normal may be the stair's shared up axis) and up (a tread is horizontal)."""
    support = min(1.0, tread.num_points / 200.0)
    flat = min(1.0, (median_rms + 1e-4) / (tread.plane_rms_m + 1e-4))
    level = 1.0 if up is None else abs(float(np.dot(tread.fit_normal, up)))
    return float(tread.inlier_ratio * support * flat * level)


def run(cfg: LabelConfig) -> dict[str, Any]:
    from simstairs.nn.ops import estimate_normals
    from simstairs.viz import plot_model

    check_int(cfg.max_points, "max_points", ge=0, note=" (0 = every point)")
    check_scale(cfg.scale)
    notes = unused_checkpoint(cfg.segmenter, cfg.checkpoint)
    for note in notes:
        print(f"note: {note}")
    cloud = read_input(cfg.input, cfg.index, cfg.up, scale=cfg.scale, depth=cfg)
    out = ensure_out_dir(cfg.out)  # after the checks and the read: a bad input makes no folder
    name = cfg.name or Path(cloud.source).stem
    pts = cloud.points
    rng = np.random.default_rng(cfg.seed)
    segment = get_segmenter(cfg.segmenter, cfg.baseline, cfg.checkpoint)
    sub = np.arange(len(pts))
    if cfg.max_points and len(pts) > cfg.max_points:
        sub = np.sort(rng.choice(len(pts), cfg.max_points, replace=False))
    given = None if cloud.labels is None else cloud.labels[sub]
    labels = np.asarray(segment(pts[sub], up=cloud.up, labels=given, rng=rng), np.int16)
    if len(sub) < len(pts):
        from scipy.spatial import cKDTree

        labels = labels[cKDTree(pts[sub]).query(pts)[1]]
    model = model_stairs(pts, labels, up=cloud.up, cfg=cfg.modeling, rng=rng,
                         camera_frame=cloud.frame == "camera")
    normals = cloud.normals if cloud.normals is not None else estimate_normals(pts)
    rms = float(np.median([t.plane_rms_m for t in model.treads])) if model.treads else 0.0
    conf = [tread_confidence(t, rms, None if cloud.up is None else np.asarray(cloud.up))
            for t in model.treads]
    res = model.to_json_dict()
    for t, c in zip(res["treads"], conf):
        t["confidence"] = round(c, 4)
        t["review"] = c < cfg.review_below
    res["input"] = {"source": cloud.source, "num_points": int(len(pts)), "scale": cfg.scale,
                    "segmenter": cfg.segmenter, "up": None if cloud.up is None else
                    [float(v) for v in cloud.up], "notes": notes}
    paths = {
        "txt": write_txt_arrays(out / f"{name}.txt", pts, labels, normals, cloud.colors),
        "ply": write_ply_arrays(out / f"{name}.ply", pts, normals, labels),
        "json": write_json(out / f"{name}.json", res),
        "png": plot_model(out / f"{name}.png", pts, labels, model,
                          title=f"{name}: {cfg.segmenter} labels for review"),
    }
    paths["treads"] = model.num_treads
    paths["to_review"] = [t["index"] for t in res["treads"] if t["review"]]
    return paths
