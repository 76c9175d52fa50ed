"""Sensor structured config: the schema of the Hydra group `sensor` (conf/sensor/*.yaml).

Each YAML preset has the top-level keys `camera:` (CameraConfig fields), `noise:`
(NoiseConfig fields) and, for a mixture of cameras, `mix:` (SensorMix fields); each
mirrors `sensor_preset(name)` exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from simstairs.validation import check_number, check_weights

from .camera import CameraConfig, camera_preset
from .noise import NoiseConfig, noise_preset

__all__ = ["SENSOR_PRESETS", "SensorConfig", "SensorMix", "DrawnSensor", "draw_sensor",
           "sensor_config", "sensor_preset"]


# name -> (camera preset, noise preset)
_SENSORS: dict[str, tuple[str, str]] = {
    "clean": ("d455", "clean"), "d455": ("d455", "d455"), "d455_harsh": ("d455", "d455_harsh"),
    "d435": ("d435", "d435"), "kinect_v1": ("kinect_v1", "kinect_v1"),
    "kinect_v2_tof": ("kinect_v2", "kinect_v2_tof"), "l515": ("l515", "l515"),
}


@dataclass
class SensorMix:
    """A camera drawn per frame (`draw_sensor`): a preset by weight, then jittered.

    presets: sensor preset name -> weight >= 0 (empty: every frame uses the config's own
      camera and noise). focal_jitter_frac: both focal lengths scaled by one factor
      U(1 - j, 1 + j) per frame (the unit-to-unit spread of a model's intrinsics).
    pitch_jitter_deg, roll_jitter_deg: the camera's mounting on the robot: U(-j, j) deg added
      to the sampled view's pitch and roll. noise_jitter_frac: the noise levels (sigma_d, the
      ToF sigmas, undulation, dropout fraction) each scaled by U(1 - j, 1 + j).
    """

    presets: dict[str, float] = field(default_factory=dict)
    focal_jitter_frac: float = 0.0
    pitch_jitter_deg: float = 0.0
    roll_jitter_deg: float = 0.0
    noise_jitter_frac: float = 0.0

    def __post_init__(self) -> None:
        self.presets = dict(self.presets)
        self.validate()

    def validate(self) -> None:
        o = "SensorMix"
        check_weights(self.presets, f"{o}.presets", _SENSORS, "sensor preset")
        for name, hi in (("focal_jitter_frac", 0.5), ("pitch_jitter_deg", 30.0),
                         ("roll_jitter_deg", 30.0), ("noise_jitter_frac", 1.0)):
            check_number(getattr(self, name), f"{o}.{name}", ge=0, le=hi)


@dataclass
class SensorConfig:
    """Camera geometry plus depth-noise model, and optionally a per-frame mixture."""

    camera: CameraConfig = field(default_factory=CameraConfig)
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    mix: SensorMix = field(default_factory=SensorMix)


# the mixture used to train for other cameras: every camera above but the clean one, the
# d455 (our main camera) most often
_MIXED = SensorMix(presets={"d455": 0.3, "d435": 0.2, "kinect_v1": 0.2, "kinect_v2_tof": 0.15,
                            "l515": 0.15},
                   focal_jitter_frac=0.03, pitch_jitter_deg=3.0, roll_jitter_deg=2.0,
                   noise_jitter_frac=0.3)
SENSOR_PRESETS: tuple[str, ...] = tuple(_SENSORS) + ("mixed",)


def sensor_preset(name: str) -> SensorConfig:
    """SensorConfig of a built-in preset (SENSOR_PRESETS; conf/sensor/<name>.yaml mirrors
    each), or of any other preset file conf/sensor/<name>.yaml (e.g. the calibrated
    kinect_v2)."""
    if name in _SENSORS:
        cam, noise = _SENSORS[name]
        return SensorConfig(camera=camera_preset(cam), noise=noise_preset(noise))
    if name == "mixed":
        return SensorConfig(camera=camera_preset("d455"), noise=noise_preset("d455"),
                            mix=replace(_MIXED, presets=dict(_MIXED.presets)))
    path = Path(__file__).resolve().parents[2] / "conf" / "sensor" / f"{name}.yaml"
    if path.is_file():
        return sensor_config(path)
    raise ValueError(f"unknown sensor preset name={name!r}; known: {', '.join(SENSOR_PRESETS)} "
                     f"and the files in conf/sensor/")


@dataclass(frozen=True)
class DrawnSensor:
    """One frame's sensor: `sensor` (mix empty), the preset it was drawn from, and the
    mounting offsets (rad) to add to the view's pitch and roll."""

    sensor: SensorConfig
    preset: str
    pitch_offset_rad: float = 0.0
    roll_offset_rad: float = 0.0


def draw_sensor(cfg: SensorConfig, rng: np.random.Generator) -> DrawnSensor:
    """The frame's sensor: cfg itself (no draw from rng) when cfg.mix.presets is empty, else a
    preset drawn by weight and jittered as SensorMix says (a fixed number of draws)."""
    mix = cfg.mix
    if not mix.presets:
        return DrawnSensor(cfg, cfg.camera.name)
    names = list(mix.presets)
    w = np.array([float(mix.presets[n]) for n in names])
    name = names[int(rng.choice(len(names), p=w / w.sum()))]
    u = rng.uniform(-1.0, 1.0, size=7)
    base = sensor_preset(name)
    cam = base.camera
    s = 1.0 + mix.focal_jitter_frac * u[0]
    cam = replace(cam, hfov_deg=2 * math.degrees(math.atan(math.tan(math.radians(
        cam.hfov_deg) / 2) / s)), vfov_deg=2 * math.degrees(math.atan(math.tan(math.radians(
            cam.vfov_deg) / 2) / s)))
    n = base.noise
    j = mix.noise_jitter_frac
    lo, hi = n.sigma_d_px_range
    noise = replace(
        n, sigma_d_px_range=(lo * (1 + j * u[1]), hi * (1 + j * u[1])),
        tof_sigma_m=n.tof_sigma_m * (1 + j * u[2]), tof_sigma_frac=n.tof_sigma_frac * (1 + j * u[2]),
        undulation_px=n.undulation_px * (1 + j * u[3]),
        dropout_fraction=min(1.0, n.dropout_fraction * (1 + j * u[4])),
        material_dropout=dict(n.material_dropout),
        multipath_materials=list(n.multipath_materials))
    return DrawnSensor(SensorConfig(camera=cam, noise=noise), name,
                       math.radians(mix.pitch_jitter_deg * u[5]),
                       math.radians(mix.roll_jitter_deg * u[6]))


def sensor_config(cfg: Any) -> SensorConfig:
    """Typed, validated SensorConfig from a DictConfig, a plain mapping or a YAML path.

    The input is merged onto the schema's defaults, so unknown keys raise OmegaConf's
    ConfigKeyError (naming the key) and badly typed values its ValidationError; bad values
    raise ValueError from the dataclasses' validation.
    """
    from omegaconf import OmegaConf  # kept local: only config loading needs it

    if isinstance(cfg, (str, Path)):
        cfg = OmegaConf.load(cfg)
    merged = OmegaConf.merge(OmegaConf.structured(SensorConfig), cfg)
    return OmegaConf.to_object(merged)
