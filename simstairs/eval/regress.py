"""Regression suite on known geometry: fixed staircases x fixed views x sensor presets,
modeled from oracle labels, scored against the analytic truth (`simstairs regress`)."""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from simstairs.eval.failures import FailureConfig
from simstairs.eval.kinds import KindCasesConfig
from simstairs.eval.metrics import aggregate, frame_errors
from simstairs.eval.truth import frame_truth
from simstairs.modeling import ModelingConfig, model_stairs
from simstairs.procgen.spec import regular_spec
from simstairs.sensor.config import sensor_preset
from simstairs.sensor.pipeline import render_cloud
from simstairs.sensor.viewpoint import Viewpoint, camera_pose


@dataclass
class RegressView:
    """A fixed camera pose relative to the stair (ascending: from the floor in front of the
    first nosing; descending: from the top landing, behind its edge)."""

    name: str = "front"
    approach: str = "ascending"
    height_m: float = 1.0
    pitch_deg: float = 20.0
    yaw_deg: float = 0.0
    roll_deg: float = 0.0
    distance_m: float = 1.0


def _default_views() -> list[RegressView]:
    return [
        RegressView("front", "ascending", 1.0, 20.0, 0.0, 0.0, 1.0),
        RegressView("pitched45", "ascending", 1.2, 45.0, 0.0, 0.0, 0.6),
        RegressView("yawed30", "ascending", 1.0, 30.0, 30.0, 3.0, 1.0),
        RegressView("descending", "descending", 1.0, 40.0, 0.0, 0.0, 0.4),
    ]


@dataclass
class Tolerance:
    """Per-case limits (each case must meet them) and targets on the mean over cases."""

    case_HE_m: float = 0.005
    case_DE_m: float = 0.010
    mean_HE_m: float = 0.002
    mean_DE_m: float = 0.003
    min_NE: float = 0.9999


@dataclass
class RegressConfig:
    """`simstairs regress` (structured-config schema; conf/regress.yaml is the shipped suite)."""

    seed: int = 0
    num_steps: int = 6
    width_m: float = 1.2
    nosing_m: float = 0.02
    top_landing_depth_m: float = 1.2
    open_risers: list[bool] = field(default_factory=lambda: [False, True])
    rises_m: list[float] = field(default_factory=lambda: [0.12, 0.17, 0.21])
    goings_m: list[float] = field(default_factory=lambda: [0.25, 0.30, 0.35])
    views: list[RegressView] = field(default_factory=_default_views)
    sensors: list[str] = field(default_factory=lambda: ["clean", "d455"])
    tolerances: dict[str, Tolerance] = field(default_factory=lambda: {
        "clean": Tolerance(),
        # d455 NE: sigma_d up to 0.25 px gives 1-3 cm of correlated depth noise at 1.5-3 m,
        # which tilts fitted planes by a few degrees (measured mean NE 0.9968)
        "d455": Tolerance(case_HE_m=0.015, case_DE_m=0.030, mean_HE_m=0.006, mean_DE_m=0.012,
                          min_NE=0.995)})
    #: only cases whose first visible tread centre is within this range count for the means
    max_range_m: float = 3.0
    n_points: int = 10000
    backend: str = "mujoco"
    #: a tread needs this many points to count as visible
    min_visible_points: int = 30
    modeling: ModelingConfig = field(default_factory=ModelingConfig)
    #: views for the correction ablation (HE/DE with correction "auto" vs "none")
    ablation_views: list[str] = field(default_factory=lambda: ["pitched45", "yawed30"])
    #: the failure-mode suite (simstairs.eval.failures), run after the fixed cases
    failures: FailureConfig = field(default_factory=FailureConfig)
    #: cases on the other stair kinds (simstairs.eval.kinds), gated on the rise
    kinds: KindCasesConfig = field(default_factory=KindCasesConfig)
    out: str = "regress"


def _finite(v) -> float | None:
    return float(v) if v is not None and math.isfinite(v) else None


def _first_range(centres: np.ndarray) -> float | None:
    """Distance to the first visible tread's centre (None when no tread is visible)."""
    ok = np.flatnonzero(np.isfinite(centres).all(axis=1))
    return float(np.linalg.norm(centres[ok[0]])) if len(ok) else None


def case_viewpoint(spec, view: RegressView) -> Viewpoint:
    """The optical-frame pose of `view` on a straight stair `spec` (stair frame = world)."""
    pitch, yaw, roll = (math.radians(v) for v in (view.pitch_deg, view.yaw_deg, view.roll_deg))
    if view.approach == "ascending":
        pos = np.array([-spec.nosing_m - view.distance_m, 0.0, view.height_m])
        heading, stand = yaw, 0
    elif view.approach == "descending":
        edge = sum(spec.goings_m[: spec.num_steps - 1]) - spec.nosing_m
        pos = np.array([edge + view.distance_m, 0.0, spec.total_rise_m + view.height_m])
        heading, stand = math.pi + yaw, spec.num_steps
    else:
        raise ValueError(f"RegressView.approach must be ascending|descending, got {view.approach!r}")
    T = camera_pose(pos, heading, pitch, roll)
    return Viewpoint(T, view.approach, stand, False, view.height_m, pitch, roll, yaw,
                     view.distance_m)


def _cases(cfg: RegressConfig):
    for i, (sensor, open_r, rise, going, view) in enumerate(itertools.product(
            cfg.sensors, cfg.open_risers, cfg.rises_m, cfg.goings_m, cfg.views)):
        yield i, sensor, bool(open_r), float(rise), float(going), view


def run_suite(cfg: RegressConfig, progress: bool = True) -> dict[str, Any]:
    """Run every case; returns {"cases": [...], "summary": {...}, "ablation": {...}, "ok"}."""
    from tqdm import tqdm

    for s in cfg.sensors:
        if s not in cfg.tolerances:
            raise ValueError(f"RegressConfig.tolerances has no entry for sensor {s!r}")
    cases = list(_cases(cfg))
    renderer = None
    rows = []
    nocor = ModelingConfig(**{**vars(cfg.modeling), "correction": "none"})
    for i, sensor, open_r, rise, going, view in tqdm(cases, desc="regress", disable=not progress):
        spec = regular_spec(num_steps=cfg.num_steps, rise_m=rise, going_m=going,
                            width_m=cfg.width_m, nosing_m=cfg.nosing_m, open_risers=open_r,
                            stringers=open_r, top_landing_depth_m=cfg.top_landing_depth_m)
        vp = case_viewpoint(spec, view)
        rng = np.random.default_rng([cfg.seed, i])
        cloud, renderer = render_cloud(spec, vp, sensor_preset(sensor), cfg.n_points, rng,
                                       backend=cfg.backend, renderer=renderer)
        truth = frame_truth(cloud, cfg.min_visible_points)
        t0 = time.perf_counter()
        model = model_stairs(cloud.points, cloud.label, cfg=cfg.modeling)
        tc = time.perf_counter() - t0
        fe = frame_errors(model, truth)
        row = {"case": i, "sensor": sensor, "risers": "open" if open_r else "closed",
               "rise_m": rise, "going_m": going, "view": view.name,
               "true_h_m": _finite(truth.step_height_m), "true_d_m": _finite(truth.step_depth_m),
               "h_m": model.step_height_m, "d_m": model.step_depth_m,
               "HE_m": fe["height_error_m"], "DE_m": fe["depth_error_m"], "NE": fe["ne"],
               "num_pred": fe["num_pred"], "num_visible": fe["num_true"],
               "correction": model.correction_method, "reason": model.reason, "TC_s": tc,
               "first_range_m": _first_range(truth.visible_centers),
               "frame": fe}
        if view.name in cfg.ablation_views:
            m0 = model_stairs(cloud.points, cloud.label, cfg=nocor)
            f0 = frame_errors(m0, truth)
            row["nocor_HE_m"], row["nocor_DE_m"] = f0["height_error_m"], f0["depth_error_m"]
        tol = cfg.tolerances[sensor]
        fails = []
        if row["HE_m"] is None or row["HE_m"] > tol.case_HE_m:
            fails.append(f"HE {row['HE_m']} > {tol.case_HE_m}")
        if row["DE_m"] is None or row["DE_m"] > tol.case_DE_m:
            fails.append(f"DE {row['DE_m']} > {tol.case_DE_m}")
        row["fails"] = fails
        rows.append(row)
    if renderer is not None:
        renderer.close()
    summary, ok = {}, all(not r["fails"] for r in rows)
    for sensor in cfg.sensors:
        sel = [r for r in rows if r["sensor"] == sensor and r["first_range_m"] is not None
               and r["first_range_m"] <= cfg.max_range_m]
        agg = aggregate([r["frame"] for r in sel], [r["TC_s"] for r in sel])
        tol = cfg.tolerances[sensor]
        checks = {
            "mean_HE": agg["HE_m"] is not None and agg["HE_m"] <= tol.mean_HE_m,
            "mean_DE": agg["DE_m"] is not None and agg["DE_m"] <= tol.mean_DE_m,
            "NE": agg["NE"] is not None and agg["NE"] >= tol.min_NE}
        ok = ok and all(checks.values())
        summary[sensor] = {"cases": len([r for r in rows if r["sensor"] == sensor]),
                           "cases_within_range": len(sel), "HE_m": agg["HE_m"], "DE_m": agg["DE_m"],
                           "NE": agg["NE"], "FP_pct": agg["FP_pct"], "FN_pct": agg["FN_pct"],
                           "CPE_visible_m": agg["CPE_visible_m"], "TC_median_s": agg["TC_median_s"],
                           "targets": vars(tol), "checks": checks,
                           "failing_cases": [r["case"] for r in rows
                                             if r["sensor"] == sensor and r["fails"]]}
    ablation = {}
    for sensor in cfg.sensors:
        for v in cfg.ablation_views:
            sel = [r for r in rows if r["sensor"] == sensor and r["view"] == v]
            he = [r["HE_m"] for r in sel if r["HE_m"] is not None]
            de = [r["DE_m"] for r in sel if r["DE_m"] is not None]
            he0 = [r["nocor_HE_m"] for r in sel if r.get("nocor_HE_m") is not None]
            de0 = [r["nocor_DE_m"] for r in sel if r.get("nocor_DE_m") is not None]
            mean = lambda a: float(np.mean(a)) if a else None  # noqa: E731
            ablation[f"{sensor}/{v}"] = {"HE_m": mean(he), "DE_m": mean(de),
                                         "NoCor_HE_m": mean(he0), "NoCor_DE_m": mean(de0)}
    for r in rows:
        r.pop("frame")
    return {"cases": rows, "summary": summary, "ablation": ablation, "ok": ok}


def _mm(v) -> str:
    return "-" if v is None else f"{1000 * v:.2f}"


def format_report(res: dict[str, Any]) -> str:
    """Markdown tables: summary per sensor, per-view means, the correction ablation, failures."""
    out = ["| sensor | cases (<= range) | HE mm | DE mm | NE | FP % | FN % | CPE mm | checks |",
           "|---|---|---|---|---|---|---|---|---|"]
    for s, v in res["summary"].items():
        checks = ", ".join(f"{k} {'ok' if ok else 'FAIL'}" for k, ok in v["checks"].items())
        f = lambda x, nd: "-" if x is None else f"{x:.{nd}f}"  # noqa: E731
        out.append(f"| {s} | {v['cases']} ({v['cases_within_range']}) | {_mm(v['HE_m'])} | "
                   f"{_mm(v['DE_m'])} | {f(v['NE'], 6)} | {f(v['FP_pct'], 1)} | "
                   f"{f(v['FN_pct'], 1)} | {_mm(v['CPE_visible_m'])} | {checks} |")
    out += ["", "| sensor | view | mean HE mm | mean DE mm | max HE mm | max DE mm |",
            "|---|---|---|---|---|---|"]
    rows = res["cases"]
    for s in res["summary"]:
        for view in dict.fromkeys(r["view"] for r in rows):
            sel = [r for r in rows if r["sensor"] == s and r["view"] == view]
            he = [r["HE_m"] for r in sel if r["HE_m"] is not None]
            de = [r["DE_m"] for r in sel if r["DE_m"] is not None]
            out.append(f"| {s} | {view} | {_mm(np.mean(he) if he else None)} | "
                       f"{_mm(np.mean(de) if de else None)} | {_mm(max(he) if he else None)} | "
                       f"{_mm(max(de) if de else None)} |")
    out += ["", "Correction ablation (paper's NoCor):", "",
            "| sensor/view | HE mm | NoCor HE mm | DE mm | NoCor DE mm |", "|---|---|---|---|---|"]
    for k, v in res["ablation"].items():
        out.append(f"| {k} | {_mm(v['HE_m'])} | {_mm(v['NoCor_HE_m'])} | {_mm(v['DE_m'])} | "
                   f"{_mm(v['NoCor_DE_m'])} |")
    bad = [r for r in rows if r["fails"]]
    out += ["", f"{len(bad)} of {len(rows)} cases outside their tolerance"]
    for r in bad[:40]:
        out.append(f"- case {r['case']} {r['sensor']} {r['risers']} rise {r['rise_m']} going "
                   f"{r['going_m']} {r['view']}: {'; '.join(r['fails'])} ({r['reason'] or 'ok'})")
    return "\n".join(out)
