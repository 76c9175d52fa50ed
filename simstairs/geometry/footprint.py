"""Footprints of surfaces: coordinates in a horizontal plane and robust extents."""

from __future__ import annotations

import numpy as np

from .quantile import percentile_columns
from .vec import cross3

__all__ = ["horizontal", "minor_extent", "minor_extent_2d"]


def horizontal(points: np.ndarray, u: np.ndarray) -> np.ndarray:
    """(N, 2) coordinates of points (N, 3) in a plane perpendicular to unit `u`."""
    e1 = cross3(u, [1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 0.0, 1.0])
    e1 /= np.linalg.norm(e1)
    return points @ np.stack([e1, cross3(u, e1)], axis=1)


def minor_extent_2d(xy: np.ndarray) -> float:
    """Robust (5-95 %) extent, m, of plane coordinates (M, 2) along their minor axis: the
    least 5-95 % extent over directions 5 deg apart. Percentiles along each direction
    ignore a few stray points, where the scatter matrix's axes do not (a few points metres
    away turn them)."""
    ang = np.radians(np.arange(0.0, 180.0, 5.0))
    # every k-th point beyond 512 (deterministic; percentiles of 512 points are within ~1 %)
    xy = xy[::max(1, xy.shape[0] // 512)]
    proj = xy @ np.stack([np.cos(ang), np.sin(ang)])
    lo, hi = percentile_columns(proj, [5.0, 95.0])
    return float(np.min(hi - lo))


def minor_extent(p: np.ndarray, u: np.ndarray) -> float:
    """Robust (5-95 %) extent, m, of points (M, 3) along the minor axis of their footprint
    in the plane perpendicular to unit `u`: a tread's depth however the stair is yawed."""
    return minor_extent_2d(horizontal(p, u))
