"""Depth images to clouds in the camera optical frame (x right, y down, z forward).

- `.png`: a 16-bit single-channel image of z-depth in units of `depth_scale_m` (millimetres
  by default, as RealSense and Kinect tools save it), 0 = no return.
- `.npy`: (H, W) float z-depth in metres (NaN, inf, <= 0 = no return), or integers in units
  of `depth_scale_m` (0 = no return).

IMU attitude convention (`attitude=(roll_deg, pitch_deg)`, `attitude_to_up`): start from a
level camera (optical axis horizontal, image rows horizontal, up = (0, -1, 0) in the camera
frame); pitch it about its x axis so that the optical axis points `pitch` below the horizon
(positive = looking down); then roll it about the optical axis by `roll`, positive turning
the image's right side down (a rotation from +x towards +y about +z). Then

    up_cam = (-sin(roll) cos(pitch), -cos(roll) cos(pitch), -sin(pitch)).

Yaw does not change the up vector. Check the sign of your IMU's roll: some report the other
sense (for near-zero roll it hardly matters).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from simstairs.io.cloud import InputCloud, ReadError, check_up, finish
from simstairs.validation import check_number

__all__ = ["attitude_to_up", "read_depth_image"]


def attitude_to_up(roll_deg: float, pitch_deg: float) -> np.ndarray:
    """(3,) unit gravity-up vector in the camera optical frame from IMU roll and pitch (degrees);
    convention in the module docstring."""
    for name, v in (("roll_deg", roll_deg), ("pitch_deg", pitch_deg)):
        check_number(v, f"attitude {name}", unit=" of degrees")
    r, p = math.radians(roll_deg), math.radians(pitch_deg)
    return np.array([-math.sin(r) * math.cos(p), -math.cos(r) * math.cos(p), -math.sin(p)])


def _load(p: Path) -> np.ndarray:
    """The raw image array (any dtype) of a .png or .npy file, or a ReadError naming it."""
    if not p.exists():
        raise ReadError(f"{p}: no such file")
    if p.suffix.lower() == ".npy":
        try:
            return np.load(p, allow_pickle=False)
        except Exception as e:  # ValueError, EOFError, OSError: truncated / not .npy
            raise ReadError(f"{p}: unreadable or truncated .npy ({type(e).__name__}: {e})") from e
    from PIL import Image

    try:
        with Image.open(p) as im:
            im.load()  # decode now: a truncated PNG fails here, not later
            mode = im.mode
            if not (mode.startswith("I;16") or mode == "I"):
                raise ReadError(f"{p}: not a 16-bit depth image (PIL mode {mode}, "
                                f"{len(im.getbands())} band(s))")
            a = np.array(im)
    except ReadError:
        raise
    except Exception as e:  # UnidentifiedImageError, OSError (truncated), SyntaxError ...
        raise ReadError(f"{p}: unreadable or truncated image ({type(e).__name__}: {e})") from e
    if mode == "I" and a.size and (a.min() < 0 or a.max() > 65535):
        raise ReadError(f"{p}: not a 16-bit depth image (values {a.min()} .. {a.max()})")
    return a


def read_depth_image(path: str | os.PathLike, intr, depth_scale_m: float = 0.001, up=None,
                     attitude=None) -> InputCloud:
    """Back-project a depth image into a cloud in the camera optical frame.

    intr: simstairs.sensor.camera.Intrinsics of the depth image (its (height, width) must
        match the image). depth_scale_m: metres per integer unit (0.001: millimetres);
        float .npy images are metres already and ignore it.
    up: optional (3,) gravity-up in the camera frame; or attitude: optional (roll, pitch) in
        degrees from an IMU (module docstring), converted with `attitude_to_up`.
    Returns points (N, 3) float64 metres of the valid pixels in row-major order,
    fields["pixels"] (N, 2) int32 (u, v), organized_shape (H, W), file_index the flat pixel
    index, frame "camera"; num_invalid_dropped counts the pixels with no return.
    """
    from simstairs.sensor.camera import Intrinsics

    p = Path(path)
    if not isinstance(intr, Intrinsics):
        raise ValueError(f"intr must be a simstairs.sensor.camera.Intrinsics, got "
                         f"{type(intr).__name__}")
    check_number(depth_scale_m, "depth_scale_m", gt=0)
    if attitude is not None:
        if up is not None:
            raise ValueError("give up= or attitude=, not both")
        try:
            roll, pitch = attitude
        except (TypeError, ValueError):
            raise ValueError(f"attitude must be (roll_deg, pitch_deg), got {attitude!r}") from None
        up = attitude_to_up(roll, pitch)
    up = check_up(up)
    a = _load(p)
    if a.ndim == 3 and a.shape[2] == 1:
        a = a[..., 0]
    if a.shape != intr.shape:
        raise ReadError(f"{p}: depth image has shape {a.shape}, intrinsics expect "
                        f"(height, width) = {intr.shape}")
    if np.issubdtype(a.dtype, np.floating):
        z = a.astype(np.float64)
    elif np.issubdtype(a.dtype, np.integer):
        z = a.astype(np.float64) * depth_scale_m
    else:
        raise ReadError(f"{p}: depth image has dtype {a.dtype}, expected float (metres) or "
                        f"integers (units of depth_scale_m)")
    # zero the pixels with no return, so back-projection makes them (0, 0, 0) and `finish`
    # drops and counts them; negative depths are no returns too, never points behind the camera
    z = np.where(np.isfinite(z) & (z > 0), z, 0.0)
    pts = intr.backproject(z).reshape(-1, 3)
    v, u = np.divmod(np.arange(z.size), intr.width)
    return finish(p, pts, fields={"pixels": np.stack([u, v], axis=1).astype(np.int32)}, up=up,
                  frame="camera", organized_shape=intr.shape)
