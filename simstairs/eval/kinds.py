"""Regression cases on the stair kinds beyond a straight flight (`simstairs regress`).

For each kind in `KindCasesConfig.kinds`, `scenes` staircases drawn from the generator's
ranges with only that kind (`sample_spec`), each seen from `views` sampled ascending robot
views, rendered with one sensor preset and modelled from the perfect labels. Each case with
two or more visible treads is gated on the rise (HE <= case_HE_m: the rise is the same idea
on every kind); the going is reported beside it (on a spiral the walkline's, which views of
partly seen treads do not yet give to 10 mm: docs/modeling.md), with the flight shape the
model reports.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from simstairs.eval.metrics import frame_errors
from simstairs.eval.truth import frame_truth
from simstairs.modeling import ModelingConfig, model_stairs
from simstairs.procgen.spec import KINDS, StairRanges, sample_spec
from simstairs.procgen.truth import stair_truth
from simstairs.sensor.config import sensor_preset
from simstairs.sensor.pipeline import render_cloud
from simstairs.sensor.viewpoint import ViewpointConfig, sample_viewpoint
from simstairs.validation import check_ints, check_numbers

__all__ = ["KindCasesConfig", "run_kind_cases", "format_kind_cases"]


@dataclass
class KindCasesConfig:
    """The kinds' cases (see the module docstring). case_HE_m: metres."""

    enabled: bool = True
    kinds: list[str] = field(default_factory=lambda: ["l_turn", "u_turn", "spiral", "winder"])
    scenes: int = 2
    views: int = 2
    sensor: str = "clean"
    case_HE_m: float = 0.005
    num_steps: list[int] = field(default_factory=lambda: [5, 10])
    seed: int = 0

    def validate(self) -> None:
        bad = [k for k in self.kinds if k not in KINDS]
        if bad:
            raise ValueError(f"KindCasesConfig.kinds: unknown kind(s) {bad} (allowed {KINDS})")
        check_ints(self, ("scenes", "views"), ge=1, owner="KindCasesConfig")
        check_numbers(self, ("case_HE_m",), gt=0, owner="KindCasesConfig")
        sensor_preset(self.sensor)  # names the preset when unknown


def run_kind_cases(cfg: KindCasesConfig, n_points: int = 10000, backend: str = "mujoco",
                   modeling: ModelingConfig | None = None, min_visible_points: int = 30,
                   progress: bool = True) -> dict[str, Any]:
    """Run the cases; returns {"cases": [...], "ok": bool}."""
    from tqdm import tqdm

    cfg.validate()
    vcfg = ViewpointConfig(approach_weights={"ascending": 1.0}, height_m=[0.8, 1.4],
                           distance_m=[0.8, 2.0])
    jobs = [(ki, kind, s, v) for ki, kind in enumerate(cfg.kinds) for s in range(cfg.scenes)
            for v in range(cfg.views)]
    rows, renderer = [], None
    for ki, kind, s, v in tqdm(jobs, desc="regress kinds", disable=not progress):
        ranges = StairRanges(kind_weights={kind: 1.0}, num_steps=list(cfg.num_steps))
        spec = sample_spec(ranges, np.random.default_rng([cfg.seed, 7, ki, s]))
        rng = np.random.default_rng([cfg.seed, 8, ki, s, v])
        vp = sample_viewpoint(stair_truth(spec), vcfg, rng)
        cloud, renderer = render_cloud(spec, vp, sensor_preset(cfg.sensor), n_points, rng,
                                       backend=backend, renderer=renderer)
        truth = frame_truth(cloud, min_visible_points)
        model = model_stairs(cloud.points, cloud.label, cfg=modeling)
        fe = frame_errors(model, truth)
        scored = int(fe["num_true"]) >= 2
        fails = []
        if scored and (fe["height_error_m"] is None or fe["height_error_m"] > cfg.case_HE_m):
            fails.append(f"HE {fe['height_error_m']} > {cfg.case_HE_m}")
        rows.append({"kind": kind, "scene": s, "view": v, "visible": int(fe["num_true"]),
                     "scored": scored, "HE_m": fe["height_error_m"],
                     "DE_m": fe["depth_error_m"], "h_m": model.step_height_m,
                     "d_m": model.step_depth_m,
                     "flight": None if model.flight is None else model.flight.kind,
                     "reason": model.reason, "fails": fails})
    if renderer is not None:
        renderer.close()
    return {"cases": rows, "ok": all(not r["fails"] for r in rows)}


def format_kind_cases(res: dict[str, Any]) -> str:
    """Markdown: one row per kind (scored cases, mean / max HE, mean DE, flight shapes)."""
    mm = lambda v: "-" if v is None else f"{1000 * v:.1f}"  # noqa: E731
    out = ["| kind | cases (scored) | mean HE mm | max HE mm | mean DE mm | flight | outside |",
           "|---|---|---|---|---|---|---|"]
    for kind in dict.fromkeys(r["kind"] for r in res["cases"]):
        sel = [r for r in res["cases"] if r["kind"] == kind]
        sc = [r for r in sel if r["scored"]]
        he = [r["HE_m"] for r in sc if r["HE_m"] is not None]
        de = [r["DE_m"] for r in sc if r["DE_m"] is not None]
        flights = ", ".join(f"{k} {n}" for k, n in sorted(
            {f: sum(r["flight"] == f for r in sc) for f in {r["flight"] for r in sc}}.items(),
            key=lambda kv: str(kv[0])))
        out.append(f"| {kind} | {len(sel)} ({len(sc)}) | {mm(np.mean(he) if he else None)} | "
                   f"{mm(max(he) if he else None)} | {mm(np.mean(de) if de else None)} | "
                   f"{flights} | {sum(bool(r['fails']) for r in sel)} |")
    return "\n".join(out)
