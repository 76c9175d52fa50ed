"""Pinhole depth-camera model (RealSense D455-like), pure numpy.

Frames and units (docs/design.md §3):

- Camera optical frame: x right, y down, z forward (RealSense convention), metres.
- Pixel (u, v): u is the column (0 .. width-1, left to right), v the row (0 .. height-1,
  top to bottom); pixel centres sit on integer coordinates.
- Depth is z-depth along the optical axis, not ray length.

`CameraConfig` is the structured-config schema (plain dataclass, used with OmegaConf/Hydra);
`Intrinsics` is the frozen, validated pinhole model the rest of the pipeline consumes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from simstairs.validation import check_int, check_ints, check_number, check_numbers

__all__ = [
    "CAMERA_PRESETS",
    "CameraConfig",
    "Intrinsics",
    "camera_preset",
    "intrinsics",
]


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics of the depth (left) imager; no lens distortion (D4xx depth is rectified).

    width, height: image size in pixels. fx, fy: focal lengths in pixels. cx, cy: principal
    point in pixels (pixel centres on integer coordinates, so the image centre is
    ((width-1)/2, (height-1)/2)).
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    def __post_init__(self) -> None:
        check_ints(self, ("width", "height"))
        check_numbers(self, ("fx", "fy"), gt=0)
        check_numbers(self, ("cx", "cy"))

    @classmethod
    def from_fov(cls, width: int, height: int, hfov_deg: float, vfov_deg: float) -> "Intrinsics":
        """Intrinsics from the full horizontal/vertical fields of view (degrees).

        fx = (W/2) / tan(HFOV/2), fy = (H/2) / tan(VFOV/2), cx = (W-1)/2, cy = (H-1)/2.
        """
        check_int(width, "Intrinsics.width")
        check_int(height, "Intrinsics.height")
        check_number(hfov_deg, "Intrinsics.hfov_deg", gt=0, lt=180)
        check_number(vfov_deg, "Intrinsics.vfov_deg", gt=0, lt=180)
        fx = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
        fy = (height / 2.0) / math.tan(math.radians(vfov_deg) / 2.0)
        return cls(int(width), int(height), fx, fy, (width - 1) / 2.0, (height - 1) / 2.0)

    @property
    def K(self) -> np.ndarray:
        """(3, 3) float64 camera matrix [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] (a new array)."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def shape(self) -> tuple[int, int]:
        """Image shape (height, width), as numpy orders it."""
        return (self.height, self.width)

    def pixel_rays(self) -> np.ndarray:
        """(H, W, 3) float64 rays with unit z in the optical frame: [(u-cx)/fx, (v-cy)/fy, 1].

        Multiplying a ray by a pixel's z-depth gives its 3D point (see `backproject`).
        """
        x = (np.arange(self.width, dtype=np.float64) - self.cx) / self.fx
        y = (np.arange(self.height, dtype=np.float64) - self.cy) / self.fy
        rays = np.empty((self.height, self.width, 3), dtype=np.float64)
        rays[..., 0] = x[None, :]
        rays[..., 1] = y[:, None]
        rays[..., 2] = 1.0
        return rays

    def backproject(self, depth_m: np.ndarray) -> np.ndarray:
        """Back-project a z-depth image to 3D points in the camera optical frame.

        depth_m: (H, W) float, metres, z-depth (not ray length).
        Returns (H, W, 3) float64 points_cam with points_cam[..., 2] == depth_m. Pixels with
        no surface keep whatever their depth encodes: 0 gives (0, 0, 0), nan gives nan.
        """
        depth = np.asarray(depth_m)
        if depth.shape != self.shape:
            raise ValueError(f"depth_m must have shape (height, width) = {self.shape}, "
                             f"got {depth.shape}")
        if not np.issubdtype(depth.dtype, np.floating):
            raise ValueError(f"depth_m must be a float array (metres), got dtype {depth.dtype}")
        z = depth.astype(np.float64, copy=False)
        x = (np.arange(self.width, dtype=np.float64) - self.cx) / self.fx
        y = (np.arange(self.height, dtype=np.float64) - self.cy) / self.fy
        points = np.empty((self.height, self.width, 3), dtype=np.float64)
        np.multiply(z, x[None, :], out=points[..., 0])
        np.multiply(z, y[:, None], out=points[..., 1])
        points[..., 2] = z
        return points


@dataclass
class CameraConfig:
    """Depth-camera schema (structured config; Hydra group `sensor`, key `camera`).

    Defaults are the D455 depth stream at 848x480. `hfov_deg`/`vfov_deg` are full fields of
    view (degrees) fed to `Intrinsics.from_fov`; `baseline_m` is the distance from the depth
    (left) imager to the second (right) imager, which sits on the +x side; `min_range_m` /
    `max_range_m` are the device's working range (the noise model has its own, enforced,
    copy in `NoiseConfig`).

    The vertical FOV default is 56.48 deg rather than the datasheet's nominal 58 (+-3): the
    D4xx depth stream has square pixels, and 87 x 58 at 848x480 would give fx = 447 but
    fy = 433 px. 56.48 deg makes fy == fx to 0.01%.
    """

    name: str = "d455"
    width: int = 848
    height: int = 480
    hfov_deg: float = 87.0
    vfov_deg: float = 56.48
    baseline_m: float = 0.095
    min_range_m: float = 0.4
    max_range_m: float = 6.0

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Raise ValueError naming the first bad field and the value received."""
        o = "CameraConfig"
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"{o}.name must be a non-empty string, got {self.name!r}")
        check_ints(self, ("width", "height"), owner=o)
        check_numbers(self, ("hfov_deg", "vfov_deg"), gt=0, lt=180, owner=o)
        check_numbers(self, ("baseline_m",), gt=0, owner=o)
        check_numbers(self, ("min_range_m",), ge=0, owner=o)
        check_numbers(self, ("max_range_m",), gt=0, finite=False, owner=o)
        if not self.min_range_m < self.max_range_m:
            raise ValueError(f"{o}.min_range_m must be < max_range_m, got min_range_m="
                             f"{self.min_range_m!r}, max_range_m={self.max_range_m!r}")


# D455 depth modes, derived from one imager model so that pixels stay square: the native
# 1280x800 imager with HFOV 87 deg (f = 674.4 px at 1280 wide); 1280x720 and 848x480 are
# vertical crops (848x480 scaled by 0.6625); 640x480 is scaled by 0.6 (768x480) and cropped
# horizontally, hence its narrower HFOV (76.7 deg) and taller VFOV (61.3 deg), f = 404.7 px.
# Minimum range 0.6 m at full resolution per the datasheet, 0.4 m otherwise.
_CAMERA_PRESETS: dict[str, CameraConfig] = {
    "d455": CameraConfig(),
    "d455_640": CameraConfig(name="d455_640", width=640, height=480,
                             hfov_deg=76.67, vfov_deg=61.34),
    "d455_1280": CameraConfig(name="d455_1280", width=1280, height=720,
                              hfov_deg=87.0, vfov_deg=56.19, min_range_m=0.6),
}
# Other cameras, from their published specifications; each VFOV is the one that gives
# square pixels at the published HFOV (as for the D455), within the published VFOV's
# tolerance:
# - D435: the D4xx depth imager (848x480, 87 x 58 deg -> 56.48), 50 mm baseline; minimum Z
#   f*B/126 px = 0.18 m, 0.2 m quoted.
# - Kinect v1: structured light, 640x480 depth, 57 x 43 deg -> 44.31 (fx = 589 px, as
#   calibrated units give 580-590), 75 mm projector-camera baseline, 0.8-4.0 m.
# - Kinect v2: time of flight, 512x424, 70.6 x 60 deg -> 60.77 (fx = 362 px, as its
#   factory intrinsics), 0.5-4.5 m (baseline: a nominal 0.1 m that only scales the
#   disparity-domain parts the noise model shares, the undulation and flying pixels).
# - L515: a LiDAR (MEMS-scanned ToF) camera, 1024x768, 70 x 55 deg -> 55.41, 0.25-9 m
#   (nominal baseline as for the Kinect v2).
_CAMERA_PRESETS.update({
    "d435": CameraConfig(name="d435", baseline_m=0.050, min_range_m=0.2),
    "kinect_v1": CameraConfig(name="kinect_v1", width=640, height=480, hfov_deg=57.0,
                              vfov_deg=44.31, baseline_m=0.075, min_range_m=0.8,
                              max_range_m=4.0),
    "kinect_v2": CameraConfig(name="kinect_v2", width=512, height=424, hfov_deg=70.6,
                              vfov_deg=60.77, baseline_m=0.1, min_range_m=0.5,
                              max_range_m=4.5),
    "l515": CameraConfig(name="l515", width=1024, height=768, hfov_deg=70.0, vfov_deg=55.41,
                         baseline_m=0.1, min_range_m=0.25, max_range_m=9.0),
})
CAMERA_PRESETS: tuple[str, ...] = tuple(_CAMERA_PRESETS)


def camera_preset(name: str) -> CameraConfig:
    """A fresh CameraConfig for a named preset: "d455" (848x480), "d455_640", "d455_1280",
    "d435", "kinect_v1", "kinect_v2", "l515"."""
    if name not in _CAMERA_PRESETS:
        raise ValueError(f"unknown camera preset name={name!r}; known: {', '.join(CAMERA_PRESETS)}")
    return replace(_CAMERA_PRESETS[name])


def intrinsics(cfg: CameraConfig) -> Intrinsics:
    """Intrinsics of a (validated) camera config."""
    if not isinstance(cfg, CameraConfig):
        raise ValueError(f"cfg must be a CameraConfig, got {type(cfg).__name__}")
    cfg.validate()
    return Intrinsics.from_fov(cfg.width, cfg.height, cfg.hfov_deg, cfg.vfov_deg)
