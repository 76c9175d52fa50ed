"""A real capture read for the statistics: `CaptureConfig` (the fields `simstairs realism` and
`simstairs calibrate` share) -> `load_capture` -> `Capture` (points, and the depth image with
its intrinsics when there is one).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional

import numpy as np

__all__ = ["Capture", "CaptureConfig", "capture_intrinsics", "load_capture", "sensor_from_preset"]


@dataclass
class CaptureConfig:
    """How to read a real capture (shared by `simstairs realism` and `simstairs calibrate`).

    real: the capture: a 16-bit depth PNG (mm) or .npy depth image, a .pcd / .ply / .txt
        cloud, or one of our shards / dataset folders (`real_index` picks the sample).
    fx, fy, cx, cy, width, height: pinhole intrinsics (px) of a depth image; width/height
        None: the image's own size. Or `camera`: a sensor preset name (conf/sensor/<name>.yaml)
        whose camera gives them (centred principal point). Explicit fx.. win.
    depth_scale_m: metres per integer unit of a depth image.
    up: gravity-up (3,) in the capture's frame, or attitude: [roll_deg, pitch_deg] of an IMU
        (simstairs.io.depth: pitch positive looking down). Neither: the sample's own
        up, else estimated from the cloud (camera frames only).
    """

    real: str = ""
    real_index: int = 0
    fx: Optional[float] = None
    fy: Optional[float] = None
    cx: Optional[float] = None
    cy: Optional[float] = None
    width: Optional[int] = None
    height: Optional[int] = None
    camera: str = ""
    depth_scale_m: float = 0.001
    up: Optional[list[float]] = None
    attitude: Optional[list[float]] = None


# ---------------------------------------------------------------------------------------------
# Reading a capture


@dataclass(frozen=True)
class Capture:
    """A capture ready for `cloud_stats`: points (N, 3) in `frame`; depth_m (H, W) float64
    z-depth (0 = invalid) and intr for organized depth images, else None; up (3,) or None."""

    points: np.ndarray
    depth_m: np.ndarray | None
    intr: Any
    up: np.ndarray | None
    optical: bool
    source: str


def _image_size(p: Path) -> tuple[int, int]:
    """(height, width) of a depth image file, or a ReadError-like ValueError naming it."""
    from simstairs.io.cloud import ReadError

    try:
        if p.suffix.lower() == ".npy":
            a = np.load(p, mmap_mode="r", allow_pickle=False)
            return int(a.shape[0]), int(a.shape[1])
        from PIL import Image

        with Image.open(p) as im:
            return int(im.size[1]), int(im.size[0])
    except Exception as e:  # noqa: BLE001 - any failure is an unreadable file
        raise ReadError(f"{p}: unreadable depth image ({type(e).__name__}: {e})") from e


def capture_intrinsics(cfg: CaptureConfig, path: Path | None = None):
    """Intrinsics of a depth-image capture from `cfg`, or ValueError naming the missing fields."""
    from simstairs.sensor.camera import Intrinsics

    explicit = {k: getattr(cfg, k) for k in ("fx", "fy", "cx", "cy")}
    given = [k for k, v in explicit.items() if v is not None]
    if given and len(given) < 4:
        missing = [k for k, v in explicit.items() if v is None]
        raise ValueError(f"real={cfg.real!r}: intrinsics incomplete: set {', '.join(missing)} "
                         f"too (got {', '.join(given)})")
    if not given and not cfg.camera:
        raise ValueError(f"real={cfg.real!r}: a depth image needs intrinsics: set fx, fy, cx, "
                         f"cy (and width, height) or camera=<sensor preset name>")
    if given:
        if cfg.width is None or cfg.height is None:
            if path is None:
                raise ValueError("width and height are needed without an image file")
            h, w = _image_size(path)
            width = w if cfg.width is None else cfg.width
            height = h if cfg.height is None else cfg.height
        else:
            width, height = cfg.width, cfg.height
        return Intrinsics(int(width), int(height), float(cfg.fx), float(cfg.fy),
                          float(cfg.cx), float(cfg.cy))
    from simstairs.sensor.camera import intrinsics

    return intrinsics(sensor_from_preset(cfg.camera).camera)


def sensor_from_preset(name: str, field_name: str = "camera"):
    """SensorConfig of conf/sensor/<name>.yaml, or of a YAML file path (validated);
    ValueError naming `field_name` when there is none."""
    from simstairs.config import conf_dir
    from simstairs.sensor.config import sensor_config

    if not isinstance(name, str) or not name:
        raise ValueError(f"{field_name} must name a sensor preset, got {name!r}")
    p = Path(name)
    if p.suffix.lower() not in (".yaml", ".yml"):
        p = conf_dir() / "sensor" / f"{name}.yaml"
    if not p.is_file():
        known = sorted(q.stem for q in (conf_dir() / "sensor").glob("*.yaml"))
        raise ValueError(f"{field_name}={name!r}: no sensor preset {p}; known: "
                         f"{', '.join(known)} (or a path to a preset .yaml)")
    try:
        return sensor_config(p)
    except Exception as e:  # omegaconf errors name the key
        raise ValueError(f"{field_name}={name!r}: invalid sensor preset {p}: {e}") from e


def load_capture(cfg: CaptureConfig) -> Capture:
    """Read `cfg.real` into a Capture (ValueError / ReadError naming the field or the file)."""
    from simstairs.io.cloud import ReadError, check_up
    from simstairs.io.readers import DEPTH_SUFFIXES, read_cloud, read_depth_image

    if not cfg.real:
        raise ValueError("real: no capture given (set real=FILE)")
    if cfg.up is not None and cfg.attitude is not None:
        raise ValueError("give up= or attitude=, not both")
    up = check_up(cfg.up, "up") if cfg.up is not None else None
    attitude = None
    if cfg.attitude is not None:
        a = list(cfg.attitude)
        if len(a) != 2:
            raise ValueError(f"attitude must be [roll_deg, pitch_deg], got {cfg.attitude!r}")
        attitude = (float(a[0]), float(a[1]))
    p = Path(cfg.real)
    if not p.exists():
        raise ReadError(f"real={cfg.real!r}: no such file or dataset folder")
    if p.is_file() and p.suffix.lower() in DEPTH_SUFFIXES:
        intr = capture_intrinsics(cfg, p)
        ic = read_depth_image(p, intr, depth_scale_m=cfg.depth_scale_m, up=up, attitude=attitude)
        if ic.num_points == 0:
            raise ValueError(f"real={cfg.real!r}: the depth image has no valid pixel")
        depth = np.zeros(intr.width * intr.height)
        depth[ic.file_index] = ic.points[:, 2]
        return Capture(ic.points, depth.reshape(intr.shape), intr, ic.up, True, str(p))
    if attitude is not None:
        from simstairs.io.depth import attitude_to_up

        up = attitude_to_up(*attitude)
    ic = read_cloud(p, up=up, index=cfg.real_index)
    if ic.num_points == 0:
        raise ValueError(f"real={cfg.real!r}: the cloud has no valid point")
    depth, intr = None, None
    if ic.sample is not None and ic.sample.cloud.depth_mm is not None:
        c = ic.sample.cloud
        depth, intr = c.depth_mm.astype(np.float64) / 1000.0, c.intr
    optical = ic.frame == "camera"
    if ic.up is None and not optical:
        raise ValueError(f"real={cfg.real!r}: the cloud is not in a camera frame, so up cannot "
                         f"be estimated: give up=[x, y, z] (gravity-up in the file's frame)")
    return Capture(ic.points, depth, intr, ic.up, optical, str(p))
