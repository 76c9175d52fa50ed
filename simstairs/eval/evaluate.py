"""`simstairs eval`: segmenter + modeling over datasets, scored with the paper's metrics."""

from __future__ import annotations

import csv
import io
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from simstairs.baselines import BaselineConfig
from simstairs.dataset.store import SimDataset
from simstairs.eval.causes import aggregate_causes, frame_causes
from simstairs.eval.metrics import aggregate, frame_errors
from simstairs.eval.truth import frame_truth
from simstairs.io.files import atomic_write_bytes, ensure_out_dir, write_json
from simstairs.modeling import ModelingConfig
from simstairs.nn.augment import tilted_up
from simstairs.validation import check_number, count_at_least_one


@dataclass
class EvalConfig:
    """Evaluate a segmenter on labeled datasets (structured-config schema)."""

    #: dataset folders (or shard files); each is one group of the table
    dataset: list[str] = field(default_factory=lambda: ["dataset"])
    #: oracle (the samples' labels), oracle_height, baseline or pointnet2
    segmenter: str = "oracle"
    #: PointNet++ checkpoint for segmenter=pointnet2 (empty: the shipped one)
    checkpoint: str = ""
    #: pointnet2's torch device: "cpu", "cuda" or "auto"
    device: str = "cpu"
    #: the settings, each evaluated on every frame and reported side by side: "imu" (the
    #: sample's gravity-up with an IMU's error, and the camera height) and "cloud_only" (the
    #: paper's: the camera cloud alone)
    settings: list[str] = field(default_factory=lambda: ["imu", "cloud_only"])
    #: attitude error of that IMU up, deg: the up is tilted by a Gaussian angle of this std
    #: about each horizontal axis (0: the exact up)
    up_noise_deg: float = 1.0
    #: "imu": also give the camera's height above the surface the robot stands on (the
    #: sample's viewpoint height_m, which a legged robot knows from its leg kinematics)
    use_sample_height: bool = True
    #: Gaussian error (std, m) of that height
    height_noise_m: float = 0.01
    #: 0 = every sample
    max_samples: int = 0
    #: use a dataset folder with missing shards (what is there, with a note)
    allow_partial: bool = False
    #: a tread needs this many points to count as visible (FP/FN, h/d truth)
    min_visible_points: int = 30
    #: also group rows by these manifest-like keys (approach, kind, open_risers)
    group_by: list[str] = field(default_factory=lambda: ["approach"])
    seed: int = 0
    #: evaluate every frame this many times, with seeds seed .. seed + repeats - 1 (each
    #: seed draws its own segmenter point subset, RANSAC samples, IMU and height errors);
    #: the table pools them and adds one row per seed, so the spread a single seed hides
    #: is shown
    repeats: int = 1
    #: pointnet2: forward passes per frame on different point subsets, their class
    #: probabilities averaged (1: one pass, the fastest)
    passes: int = 1
    out: str = "eval"
    progress: bool = True
    modeling: ModelingConfig = field(default_factory=ModelingConfig)
    baseline: BaselineConfig = field(default_factory=BaselineConfig)


GROUP_KEYS = ("approach", "kind", "open_risers", "sensor")
SETTINGS = ("imu", "cloud_only")
COLUMNS = [("DE_m", "DE (m)", 4), ("HE_m", "HE (m)", 4), ("FP_pct", "FP (%)", 1),
           ("FN_pct", "FN (%)", 1), ("CPE_visible_m", "CPE vis (m)", 3),
           ("CPE_full_m", "CPE full (m)", 3), ("NE", "NE", 4), ("precision", "P", 3),
           ("recall", "R", 3), ("mIoU", "mIoU", 3), ("TC_median_s", "TC med (ms)", -1),
           ("TC_p95_s", "TC p95 (ms)", -1)]


def _fmt(v, nd: int) -> str:
    if v is None:
        return "-"
    return f"{1000 * v:.1f}" if nd < 0 else f"{v:.{nd}f}"


def evaluate(cfg: EvalConfig) -> dict[str, Any]:
    """Per-frame results and aggregates per group; see `format_table`."""
    from tqdm import tqdm

    check_number(cfg.up_noise_deg, "up_noise_deg", ge=0, lt=20, unit=" deg")
    # below 0.05 m: a 5-sigma error stays under the lowest viewpoint height (0.25 m)
    check_number(cfg.height_noise_m, "height_noise_m", ge=0, lt=0.05, unit=" m")

    count_at_least_one(cfg.repeats, "repeats")
    if not cfg.dataset:
        raise ValueError("dataset= is empty: give at least one dataset folder or shard, e.g. "
                         "'dataset=[data/]'")
    bad = [s for s in cfg.settings if s not in SETTINGS]
    if bad or not cfg.settings:
        raise ValueError(f"settings must be a non-empty list of {list(SETTINGS)}; got "
                         f"{list(cfg.settings)!r}")
    bad = [k for k in cfg.group_by if k not in GROUP_KEYS]
    if bad:
        raise ValueError(f"group_by: unknown key(s) {bad}; known: {list(GROUP_KEYS)}")
    from simstairs.modeling import model_stairs
    from simstairs.segmenters import get_segmenter

    # built once: loading a checkpoint is not part of a frame's time
    segment = get_segmenter(cfg.segmenter, cfg.baseline, cfg.checkpoint, cfg.device,
                            passes=cfg.passes)
    seeds = [cfg.seed + r for r in range(cfg.repeats)]
    frames: list[dict[str, Any]] = []
    for path in cfg.dataset:
        ds = SimDataset(path, allow_partial=cfg.allow_partial)
        for note in getattr(ds, "notes", ()):
            print(f"note: {note}")
        n = len(ds) if not cfg.max_samples else min(cfg.max_samples, len(ds))
        name = Path(path).name
        for i in tqdm(range(n), desc=f"eval {name}", disable=not cfg.progress):
            s = ds[i]
            c = s.cloud
            truth = frame_truth(c, cfg.min_visible_points)
            spec = s.meta.get("spec", {})
            pts = c.points.astype(np.float64)
            height = s.meta.get("viewpoint", {}).get("height_m")
            for seed, setting in ((a, b) for a in seeds for b in cfg.settings):
                rng = np.random.default_rng([seed, i])
                imu = setting == "imu"
                # its own stream, so the IMU error does not change the segmenter's or
                # RANSAC's draws
                up = (tilted_up(c.up_cam, cfg.up_noise_deg, np.random.default_rng([seed, i, 1]))
                      if imu else None)
                t0 = time.perf_counter()
                cam_h = None
                if imu and cfg.use_sample_height and height is not None:
                    cam_h = float(height) + cfg.height_noise_m * float(
                        np.random.default_rng([seed, i, 2]).standard_normal())
                pred = segment(pts, up=up, labels=c.label, rng=rng, cam_height_m=cam_h)
                model = model_stairs(pts, pred, up=up, cfg=cfg.modeling, rng=rng,
                                     camera_frame=True, cam_height_m=cam_h)
                tc = time.perf_counter() - t0
                fe = frame_errors(model, truth, pred, c.label)
                causes = frame_causes(model, fe, pred, c.cls, c.step, c.visible_count,
                                      cfg.min_visible_points)
                frames.append({"dataset": name, "index": i, "seed": seed, "setting": setting,
                               "approach": c.approach, "kind": spec.get("kind"),
                               "sensor": s.meta.get("sensor_preset", s.meta.get("sensor")),
                               "open_risers": spec.get("open_risers"), "TC_s": tc,
                               "reason": model.reason, "frame": fe, "causes": causes,
                               "flight": None if model.flight is None else model.flight.kind})
    groups: dict[str, list[dict]] = {}
    # a dataset of several stair kinds or cameras (sensor=mixed) is also shown per kind and
    # per camera
    keys = list(cfg.group_by)
    for key in ("kind", "sensor"):
        if key not in keys and len({(f["dataset"], f[key]) for f in frames}) > len(
                {f["dataset"] for f in frames}):
            keys.append(key)
    for f in frames:
        pre = f"{f['setting']} | "
        groups.setdefault(f"{pre}{f['dataset']}", []).append(f)
        for key in keys:
            groups.setdefault(f"{pre}{f['dataset']} / {key}={f[key]}", []).append(f)
        if len(seeds) > 1:
            groups.setdefault(f"{pre}{f['dataset']} / seed={f['seed']}", []).append(f)
    for setting in cfg.settings:
        groups[f"{setting} | overall"] = [f for f in frames if f["setting"] == setting]
    table = {g: {**aggregate([f["frame"] for f in fs], [f["TC_s"] for f in fs]),
                 "causes": aggregate_causes([f["causes"] for f in fs])}
             for g, fs in groups.items()}
    return {"segmenter": cfg.segmenter, "settings": list(cfg.settings), "groups": table,
            "frames": frames}


def format_table(res: dict[str, Any]) -> str:
    head = "| group | frames | " + " | ".join(c[1] for c in COLUMNS) + " |"
    out = [head, "|" + "---|" * (len(COLUMNS) + 2)]
    for g, a in res["groups"].items():
        out.append(f"| {g} | {a['num_frames']} | " +
                   " | ".join(_fmt(a.get(k), nd) for k, _, nd in COLUMNS) + " |")
    return "\n".join(out)


SIDE_BY_SIDE = [("DE_m", "DE mm", -1), ("HE_m", "HE mm", -1), ("FP_pct", "FP %", 1),
                ("FN_pct", "FN %", 1), ("CPE_visible_m", "CPE mm", -1)]


def format_settings(res: dict[str, Any]) -> str:
    """Markdown: one row per group, the settings' main metrics side by side."""
    settings = res["settings"]
    names = dict.fromkeys(g.split(" | ", 1)[1] for g in res["groups"])
    head = "| group | " + " | ".join(f"{s} {c[1]}" for s in settings for c in SIDE_BY_SIDE) + " |"
    out = [head, "|" + "---|" * (1 + len(settings) * len(SIDE_BY_SIDE))]
    for name in names:
        cells = []
        for s in settings:
            a = res["groups"].get(f"{s} | {name}", {})
            cells += [_fmt(a.get(k), nd) for k, _, nd in SIDE_BY_SIDE]
        out.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def format_causes(causes: dict[str, Any]) -> str:
    """Markdown lines of one group's `causes` (simstairs.eval.causes.aggregate_causes)."""
    def line(title, counts):
        items = ", ".join(f"{k} {v}" for k, v in counts.items()) or "none"
        return f"- {title}: {items}"
    return "\n".join([
        line("predicted treads matching no visible step, by truth class", causes["unmatched_pred"]),
        line("visible steps missed, by position", causes["missed_by_position"]),
        line("visible steps missed, by share labelled", causes["missed_by_labelled"])])


def run(cfg: EvalConfig) -> dict[str, Any]:
    if not cfg.dataset:  # before the output folder is made
        raise ValueError("dataset= is empty: give at least one dataset folder or shard, e.g. "
                         "'dataset=[data/]'")
    out = ensure_out_dir(cfg.out)
    res = evaluate(cfg)
    md = (format_settings(res) + "\n\n" + format_table(res) + "\n\n" + "\n\n".join(
        f"Why ({s}, overall, from the truth):\n\n" + format_causes(
            res["groups"][f"{s} | overall"]["causes"]) for s in res["settings"]))
    print(f"segmenter={cfg.segmenter}\n\n{md}\n")
    write_json(out / "eval.json", res)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["group", "frames"] + [k for k, _, _ in COLUMNS])
    for g, a in res["groups"].items():
        w.writerow([g, a["num_frames"]] + ["" if a.get(k) is None else a.get(k) for k, _, _ in COLUMNS])
    atomic_write_bytes(out / "eval.csv", buf.getvalue().encode())
    atomic_write_bytes(out / "eval.md", (md + "\n").encode())
    return {"json": out / "eval.json", "csv": out / "eval.csv", "md": out / "eval.md"}
