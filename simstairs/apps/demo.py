"""`simstairs demo out=demo`: the main job on a small default, end to end, in about a minute.

A sampled scene (MJCF, mesh, truth, render) -> a small labeled D455 dataset -> a picture of
one sample -> stair modeling of that sample with the learning-free baseline segmenter, the
shipped PointNet++ checkpoint and the oracle labels, compared with the exact truth.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from simstairs.apps import predict, scene, view
from simstairs.config import SceneConfig
from simstairs.dataset.generate import GenerateConfig
from simstairs.dataset.generate import run as generate
from simstairs.sensor.config import sensor_preset


@dataclass
class DemoConfig:
    out: str = "demo"
    seed: int = 0
    n: int = 8
    workers: int = 1
    segmenter: str = "baseline"
    #: a sensor preset name (conf/sensor/*.yaml)
    sensor_preset: str = "d455"
    progress: bool = True


def _resolve_shipped():
    from simstairs.segmenters import SegmenterError, _resolve_checkpoint

    try:
        return _resolve_checkpoint("")
    except SegmenterError:
        return None


#: a tread counts as visible in the demo's pick with at least this many points
SHOWCASE_MIN_POINTS = 200


def _showcase(folder: Path) -> int:
    """The first sample of the dataset that shows at least three treads (else the one that
    shows most): the demo's pictures then show a staircase, not a step."""
    from simstairs.dataset.store import SimDataset

    ds = SimDataset(folder)
    counts = [int((np.asarray(ds[i].cloud.visible_count) >= SHOWCASE_MIN_POINTS).sum())
              for i in range(len(ds))]
    good = [i for i, c in enumerate(counts) if c >= 3]
    return good[0] if good else int(np.argmax(counts))


def run(cfg: DemoConfig) -> dict[str, Any]:
    out = Path(cfg.out)
    paths = scene.run(SceneConfig(seed=cfg.seed, out=str(out / "scene")))
    generate(GenerateConfig(n=cfg.n, out=str(out / "dataset"), seed=cfg.seed, workers=cfg.workers,
                            shard_size=max(1, cfg.n // 2), sensor=sensor_preset(cfg.sensor_preset),
                            progress=cfg.progress))
    index = _showcase(out / "dataset")
    v = view.run(view.ViewConfig(path=str(out / "dataset"), index=index,
                                 out=str(out / f"view-{index}.png")))
    res = {"scene_png": paths["png"], "sample": index, "view_png": v["png"]}
    segs = [cfg.segmenter, "oracle"]
    if _resolve_shipped() is not None:
        segs.insert(1, "pointnet2")  # the shipped checkpoint: a prediction without training
    for seg in dict.fromkeys(segs):
        p = predict.run(predict.PredictConfig(input=str(out / "dataset"), index=index, segmenter=seg,
                                              out=str(out / f"model-{seg}.json"),
                                              png=str(out / f"model-{seg}.png")))
        res[f"{seg}: model"] = p["json"]
        res[f"{seg}: treads, h, d"] = (p["num_treads"], p["step_height_m"], p["step_depth_m"])
    import json

    truth = json.loads(Path(res["oracle: model"]).read_text())["truth"]
    res["truth: step heights"] = [round(x, 4) for x in truth["step_heights_m"]]
    res["truth: step depths"] = [None if x is None else round(x, 4) for x in truth["step_depths_m"]]
    return res
