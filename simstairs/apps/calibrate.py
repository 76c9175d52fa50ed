"""`simstairs calibrate real=FILE ... out=DIR name=NAME`: a sensor preset fitted to a capture.

Writes out/<name>.yaml (a sensor preset: `camera:` + `noise:`, like conf/sensor/d455.yaml;
copy it to conf/sensor/ to use it as `sensor=<name>`), out/calibration.json (fitted values,
objective before/after, scene estimate, every evaluation), out/before/ and out/after/
(realism.json + realism.png + depth.png: the base preset's noise and the calibrated one on
the same simulated scenes, each against the capture) and out/report.png (real, before and
after in one figure). The method: `simstairs.calibrate`.
"""

from __future__ import annotations

import sys
from dataclasses import asdict
from pathlib import Path
from typing import Any

from simstairs.calibrate import CalibrateConfig, calibrate, validate, write_preset
from simstairs.io_utils import ensure_out_dir, write_json
from simstairs.realism import load_capture, plot_depths, plot_stats, write_report

__all__ = ["CalibrateConfig", "run"]


def run(cfg: CalibrateConfig) -> dict[str, Any]:
    validate(cfg)
    out = ensure_out_dir(cfg.out)
    cap = load_capture(cfg)

    def log(msg: str) -> None:
        print(f"calibrate: {msg}", file=sys.stderr)

    res = calibrate(cap, cfg, log=log)
    d0, d1 = res.dist_before, res.dist_after

    def fmt(d):
        return ", ".join(f"{k} {d[k]['log_ratio_rms']:.3f}" for k in
                         ("plane_noise_m", "local_noise_m") if d[k]["log_ratio_rms"] is not None)

    summary = (f"fit loss {res.loss_before:.4f} (base preset {cfg.base_sensor}) -> "
               f"{res.loss_after:.4f}; log-ratio RMS vs the capture before: {fmt(d0)}; "
               f"after: {fmt(d1)}")
    preset = write_preset(out / f"{cfg.name}.yaml", res.sensor, source=Path(cfg.real).name,
                          params=res.params, tof=cfg.tof, summary=summary)
    meta = {"real_source": cap.source}
    before = write_report(out / "before", res.real, res.before,
                          {**meta, "sim": f"base preset {cfg.base_sensor} noise"},
                          real_depth=cap.depth_m, sim_depth=res.before_depth, plots=cfg.plots,
                          sim_label=f"sim ({cfg.base_sensor} noise)")
    after = write_report(out / "after", res.real, res.after,
                         {**meta, "sim": f"calibrated {cfg.name}"}, real_depth=cap.depth_m,
                         sim_depth=res.after_depth, plots=cfg.plots,
                         sim_label=f"sim ({cfg.name})")
    paths: dict[str, Any] = {"preset": preset, "before": before["json"], "after": after["json"]}
    if cfg.plots:
        paths["report_png"] = plot_stats(
            out / "report.png",
            {"real": res.real, f"sim {cfg.base_sensor}": res.before, f"sim {cfg.name}": res.after},
            title=f"calibration: score {d0['score']:.3f} -> {d1['score']:.3f}")
        plot_depths(out / "depth.png", {"real": cap.depth_m, f"sim {cfg.base_sensor}":
                                        res.before_depth, f"sim {cfg.name}": res.after_depth})
    doc = {"name": cfg.name, "real_source": cap.source, "params": res.params,
           "loss_before": res.loss_before, "loss_after": res.loss_after,
           "score_before": d0["score"], "score_after": d1["score"],
           "distances_before": d0, "distances_after": d1,
           "scene": res.scene, "sensor": asdict(res.sensor), "evaluations": res.history,
           "config": {k: v for k, v in asdict(cfg).items()}}
    paths["json"] = write_json(out / "calibration.json", _jsonable(doc))
    return {**paths, **{k: round(v, 5) for k, v in res.params.items()},
            "loss": f"{res.loss_before:.4f} -> {res.loss_after:.4f}"}


def _jsonable(o):
    import math

    if isinstance(o, dict):
        return {str(k): _jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_jsonable(v) for v in o]
    if isinstance(o, float) and not math.isfinite(o):
        return str(o)  # inf ranges
    return o
