"""The up of the camera optical frame, and the cross product of two 3-vectors without
numpy's per-call overhead (`np.cross` spends about 20 us a call on axis handling; the
modeling takes some fifty a frame). Same formula, so the same bits as `np.cross` (tested)."""

from __future__ import annotations

import numpy as np

__all__ = ["CAM_UP", "cross3"]

# gravity up of a level camera in its optical frame (x right, y down, z forward)
CAM_UP = np.array([0.0, -1.0, 0.0])


def cross3(a, b) -> np.ndarray:
    """np.cross(a, b) of two (3,) vectors, as a (3,) float64 array."""
    a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])
