"""Sensor structured config: the schema of the Hydra group `sensor` (conf/sensor/*.yaml).

Each YAML preset has two top-level keys, `camera:` (CameraConfig fields) and `noise:`
(NoiseConfig fields), and mirrors `sensor_preset(name)` exactly.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .camera import CameraConfig, camera_preset
from .noise import NOISE_PRESETS, NoiseConfig, noise_preset

__all__ = ["SENSOR_PRESETS", "SensorConfig", "sensor_config", "sensor_preset"]


@dataclass
class SensorConfig:
    """Camera geometry plus depth-noise model."""

    camera: CameraConfig = field(default_factory=CameraConfig)
    noise: NoiseConfig = field(default_factory=NoiseConfig)


# Every sensor preset uses the D455 848x480 camera; they differ in the noise model.
SENSOR_PRESETS: tuple[str, ...] = NOISE_PRESETS


def sensor_preset(name: str) -> SensorConfig:
    """SensorConfig for "clean", "d455" or "d455_harsh" (conf/sensor/<name>.yaml mirrors
    them), or any other preset file conf/sensor/<name>.yaml (e.g. a calibrated kinect_v2)."""
    if name in SENSOR_PRESETS:
        return SensorConfig(camera=camera_preset("d455"), noise=noise_preset(name))
    path = Path(__file__).resolve().parents[2] / "conf" / "sensor" / f"{name}.yaml"
    if path.is_file():
        return sensor_config(path)
    raise ValueError(f"unknown sensor preset name={name!r}; known: {', '.join(SENSOR_PRESETS)} "
                     f"and the files in conf/sensor/")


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
