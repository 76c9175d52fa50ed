"""`simstairs ablate`: the paper's Table I ablation on synthetic data, a recipe of generate
(simstairs.dataset.generate), train (simstairs.nn.train) and evaluate (simstairs.eval) runs.

Datasets: a training set, a validation set from the same stair family and sensor (another
seed), and a generalization set from a stair family and sensor never used in training.
Rows: Baseline (no augmentation, plain CE), NoCor (the Baseline net, modeling without the
measurement correction), CSCE, RRS, RRNS, RBS, RGP, RRPG (each alone on top of the
Baseline), All (CSCE + all five). Columns: DE HE FP FN CPE NE TC, on both sets.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from simstairs.config import conf_dir, load_preset
from simstairs.io.files import atomic_write_bytes, ensure_out_dir, write_json
from simstairs.nn.pointnet2 import PointNet2Config, tread_model
from simstairs.nn.train import DataConfig, OptimConfig, SourceConfig, TrainConfig, train

ROWS = ("Baseline", "NoCor", "CSCE", "RRS", "RRNS", "RBS", "RGP", "RRPG", "All")


def _default_aug() -> dict[str, dict[str, Any]]:
    return {"rrs": {"prob": 0.5, "sigma": 1.0}, "rrns": {"prob": 0.3, "riser_prob": 0.5},
            "rbs": {"prob": 0.5, "radius_m": 0.15}, "rgp": {"prob": 1.0, "sigma_m": 0.003},
            "rrpg": {"prob": 0.5, "coef": 0.6, "sigma_rel": 0.5}}


@dataclass
class AblateSet:
    """One generated dataset of the ablation: a stairs preset, a sensor preset, a size."""

    stairs: str = "residential"
    sensor: str = "d455"
    n: int = 600
    seed: int = 0


@dataclass
class AblateConfig:
    """`simstairs ablate` (structured-config schema; conf/ablate.yaml is the `small` preset)."""

    out: str = "runs/ablate"
    seed: int = 0
    workers: int = 2
    train_set: AblateSet = field(default_factory=lambda: AblateSet("residential", "d455", 600, 0))
    val_set: AblateSet = field(default_factory=lambda: AblateSet("residential", "d455", 100, 1))
    gen_set: AblateSet = field(default_factory=lambda: AblateSet("industrial_open", "d455_harsh", 100, 2))
    #: default = conf/model/tread.yaml: tread vs non-step from xyz + estimated normals,
    #: order from heights (the paper's 17-way order labels: model=lite)
    model: PointNet2Config = field(default_factory=tread_model)
    train: OptimConfig = field(default_factory=lambda: OptimConfig(
        epochs=8, warmup_epochs=0.5, loss="ce", csce_switch_epoch=3, val_every=0))
    samples_per_epoch: int = 400
    #: rows to run (a subset of ROWS); NoCor reuses the Baseline net
    rows: list[str] = field(default_factory=lambda: list(ROWS))
    #: parameters of each augmentation when its row (or All) uses it
    augment: dict[str, dict[str, Any]] = field(default_factory=_default_aug)
    #: yaw about up + resample are part of every row (the usual geometric augmentation)
    rotate_deg: float = 30.0
    #: the IMU error of the up the evaluation gives the pipeline (EvalConfig.up_noise_deg)
    up_noise_deg: float = 1.0
    progress: bool = True


def _make_set(s: AblateSet, path: Path, workers: int, progress: bool) -> Path:
    from simstairs.dataset.generate import GenerateConfig, run
    from simstairs.sensor.config import sensor_preset
    from simstairs.procgen.spec import StairRanges

    stairs = load_preset(StairRanges, conf_dir() / "stairs" / f"{s.stairs}.yaml")
    run(GenerateConfig(n=s.n, out=str(path), seed=s.seed, workers=workers, shard_size=32,
                       stairs=stairs, sensor=sensor_preset(s.sensor), keep_depth=False,
                       progress=progress))
    return path


def _row_training(cfg: AblateConfig, row: str) -> tuple[list[dict[str, Any]], str]:
    augs = {"RRS": ["rrs"], "RRNS": ["rrns"], "RBS": ["rbs"], "RGP": ["rgp"], "RRPG": ["rrpg"],
            "All": ["rrs", "rrns", "rbs", "rrpg", "rgp"]}.get(row, [])
    loss = "csce" if row in ("CSCE", "All") else "ce"
    pipeline = [{"name": a, **cfg.augment.get(a, {})} for a in augs]
    pipeline += [{"name": "rotate_up", "prob": 1.0, "max_angle_deg": cfg.rotate_deg}]
    return pipeline, loss


def run(cfg: AblateConfig) -> dict[str, Any]:
    from simstairs.eval.evaluate import EvalConfig, evaluate
    from simstairs.modeling import ModelingConfig

    unknown = [r for r in cfg.rows if r not in ROWS]
    if unknown:
        raise ValueError(f"rows: unknown row(s) {unknown}; known: {list(ROWS)}")
    out = ensure_out_dir(cfg.out)
    data = {name: _make_set(s, out / "data" / name, cfg.workers, cfg.progress)
            for name, s in (("train", cfg.train_set), ("val", cfg.val_set), ("gen", cfg.gen_set))}
    results: dict[str, Any] = {}
    trained: dict[str, str] = {}
    for row in cfg.rows:
        net_row = "Baseline" if row == "NoCor" else row
        if net_row not in trained:
            pipeline, loss = _row_training(cfg, net_row)
            tcfg = TrainConfig(model=cfg.model, train=replace(cfg.train, loss=loss),
                               augment=pipeline, out=str(out / "runs" / net_row), seed=cfg.seed,
                               data=DataConfig(sources=[SourceConfig(str(data["train"]))],
                                               val_fraction=0.0,
                                               samples_per_epoch=cfg.samples_per_epoch),
                               progress=cfg.progress)
            trained[net_row] = train(tcfg)["last"]
        modeling = ModelingConfig(correction="none") if row == "NoCor" else ModelingConfig()
        results[row] = {}
        for split in ("val", "gen"):
            ev = evaluate(EvalConfig(dataset=[str(data[split])], segmenter="pointnet2",
                                     checkpoint=trained[net_row], modeling=modeling,
                                     group_by=[], progress=cfg.progress, seed=cfg.seed,
                                     up_noise_deg=cfg.up_noise_deg, settings=["imu"]))
            results[row][split] = ev["groups"]["imu | overall"]
        write_json(out / "ablation.json", {"rows": results, "config": _plain(cfg)})
    md = format_table(results)
    atomic_write_bytes(out / "ablation.md", (md + "\n").encode())
    print(md)
    return {"json": out / "ablation.json", "md": out / "ablation.md"}


def _plain(cfg) -> dict:
    from omegaconf import OmegaConf

    return OmegaConf.to_container(OmegaConf.structured(cfg))  # type: ignore[return-value]


def _f(v, scale=1.0, nd=3):
    return "-" if v is None else f"{scale * v:.{nd}f}"


def format_table(results: dict[str, Any]) -> str:
    """The paper's Table I layout: validation rows, then generalization rows (Gen-)."""
    out = ["| method | DE (m) | HE (m) | FP (%) | FN (%) | CPE (m) | NE | TC median (s) |",
           "|---|---|---|---|---|---|---|---|"]
    for split, prefix in (("val", ""), ("gen", "Gen-")):
        for row, r in results.items():
            a = r[split]
            out.append(f"| {prefix}{row} | {_f(a['DE_m'])} | {_f(a['HE_m'])} | "
                       f"{_f(a['FP_pct'], nd=1)} | {_f(a['FN_pct'], nd=1)} | "
                       f"{_f(a['CPE_visible_m'])} | {_f(a['NE'], nd=4)} | "
                       f"{_f(a['TC_median_s'], nd=3)} |")
    return "\n".join(out)


def load_results(path: str | Path) -> dict[str, Any]:
    return json.loads(Path(path).read_text())["rows"]
