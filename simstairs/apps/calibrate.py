"""`simstairs calibrate real=FILE ... out=DIR name=NAME`: a sensor preset fitted to a capture.

Writes out/<name>.yaml (a sensor preset: `camera:` + `noise:`, like conf/sensor/d455.yaml;
copy it to conf/sensor/ to use it as `sensor=<name>`), out/calibration.json (fitted values,
objective before/after, scene estimate, every evaluation), out/before/ and out/after/
(realism.json + realism.png + depth.png: the base preset's noise and the calibrated one on
the same simulated scenes, each against the capture) and out/report.png (real, before and
after in one figure). The method: `simstairs.sim2real.calibrate`.
"""

from __future__ import annotations

import sys
from dataclasses import asdict
from pathlib import Path
from typing import Any

from simstairs.io.files import ensure_out_dir, write_json
from simstairs.sim2real import (CalibrateConfig, calibrate, load_capture, plot_depths, plot_stats,
                                write_preset, write_report)
from simstairs.sim2real.calibrate import validate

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
        return ", ".join(f"{k} {d[k]['log_ratio_rms']:.2f}" for k in
                         ("plane_noise_m", "local_noise_m", "invalid_fraction_by_range")
                         if d[k]["log_ratio_rms"] is not None)

    def curve(s, key, at):
        o = s["organized"] if key == "local_noise_m" else s
        e = s["range_bins_m"]
        out = []
        for r in at:
            b = next((i for i in range(len(e) - 1) if e[i] <= r < e[i + 1]), None)
            v = None if b is None else o[key][b]
            out.append("-" if v is None else f"{v * 1000:.1f}")
        return "/".join(out)

    at = (0.9, 1.4, 2.2)
    lines = [f"fit loss {res.loss_before:.3f} (base preset {cfg.base_sensor} noise) -> "
             f"{res.loss_after:.3f} on {cfg.n_views} simulated views of a matched scene;",
             f"log-ratio RMS sim vs real, before: {fmt(d0)}; after: {fmt(d1)};"]
    for key, lab in (("local_noise_m", "pixel noise"), ("plane_noise_m", "plane noise")):
        lines.append(f"{lab} (mm) at {'/'.join(str(a) for a in at)} m: real "
                     f"{curve(res.real, key, at)}, {cfg.base_sensor} {curve(res.before, key, at)},"
                     f" calibrated {curve(res.after, key, at)};")
    lines.append(f"invalid pixels: real {res.real['organized']['invalid_fraction']:.3f}, "
                 f"{cfg.base_sensor} {res.before['organized']['invalid_fraction']:.3f}, "
                 f"calibrated {res.after['organized']['invalid_fraction']:.3f}.")
    if cfg.notes:
        lines += [x.rstrip() for x in cfg.notes.strip().splitlines()]
    summary = "\n".join(lines)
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
