"""Sim to real: how a real sensor's frames differ from simulated ones, and a noise model fitted
to a real capture.

    cap = load_capture(CaptureConfig(real="frame.png", camera="d455", attitude=[0, 25]))
    real = cloud_stats(cap.points, up=cap.up, organized=cap.depth_m, intr=cap.intr,
                       optical=cap.optical)
    dist = compare(real, sim)                       # sim: cloud_stats of simulated frames
    result = calibrate(cap, CalibrateConfig(...))   # a sensor preset fitted to the capture

- `stats`: the measurements of one depth image / cloud (plane and pixel noise, normals,
  density, holes, flying pixels per range bin) and their merge over frames;
- `capture`: a real capture read for them (`CaptureConfig`, `load_capture`);
- `report`: real vs simulated statistics: distances, score, PNGs, realism.json;
- `calibrate`: the noise parameters that make simulated frames match a capture.

The commands are `simstairs realism` and `simstairs calibrate` (simstairs.apps).
"""

from simstairs.sim2real.calibrate import (FIT_PARAMS, CalibrateConfig, CalibrationResult,
                                          calibrate, estimate_scene, loss, preset_yaml,
                                          write_preset)
from simstairs.sim2real.capture import (Capture, CaptureConfig, capture_intrinsics, load_capture,
                                        sensor_from_preset)
from simstairs.sim2real.report import compare, plot_depths, plot_stats, score, write_report
from simstairs.sim2real.stats import (PlaneSet, StatsConfig, cloud_stats, depth_stats,
                                      find_planes, merge_stats)

__all__ = [
    "FIT_PARAMS", "CalibrateConfig", "CalibrationResult", "Capture", "CaptureConfig", "PlaneSet",
    "StatsConfig", "calibrate", "capture_intrinsics", "cloud_stats", "compare", "depth_stats",
    "estimate_scene", "find_planes", "load_capture", "loss", "merge_stats", "plot_depths",
    "plot_stats", "preset_yaml", "score", "sensor_from_preset", "write_preset", "write_report",
]
