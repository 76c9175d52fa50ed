"""Tread completion: find a tread the segmentation missed where the flight puts one.

After the measurement correction the treads found lie on a line: in the corrected frame
(x right, y down, z forward from step 1 to step 2) their heights -y and forward positions z
grow linearly with the step index. A missing index inside that run (a gap), or just before
step 1 when the robot's stand surface is two rises or more from it (the net often calls a
near, low step 1 floor), predicts where a tread must be: one rise and one going from its
neighbours. The unlabelled points there, within a band about that height, form the tread
when they are enough, deep enough along the flight to be a tread (not a riser's or
nosing's strip), their flat surface (`footprint.surface_depth`) is no deeper than a tread,
and they do not run on towards the robot at the same height: before step 1 an ascending
flight has the floor there and a descending one the landing the robot stands on. A patch
under the camera itself is the robot's own tread (the truth's step 0), and is not taken.

Frames: the points' frame (camera origin at 0 for the under-the-camera test); R rows are
the corrected axes in it.
"""

from __future__ import annotations

import numpy as np

from simstairs.geometry.footprint import components, flat_surface_depth
from simstairs.geometry.quantile import median, percentile

__all__ = ["missing_treads"]


def missing_treads(points: np.ndarray, free: np.ndarray, R: np.ndarray, centres: np.ndarray,
                   indices: np.ndarray, lateral: tuple[float, float], *, band_frac: float,
                   band_max_m: float, min_points: int, cell_m: float, min_depth_frac: float,
                   max_surface_m: float, front_m: float = 0.25, front_frac: float = 0.3,
                   stand_height_m: float | None = None,
                   min_stand_rises: float = 1.6) -> list[tuple[int, np.ndarray]]:
    """(index, point indices) of each missing tread found (module docstring).

    points: (N, 3) m. free: (N,) bool, points of no tread. R: (3, 3) corrected axes (rows).
    centres: (K, 3) m tread centres, K >= 2; indices: (K,) their step indices (distinct).
    lateral: (lo, hi) m, the treads' extent along R[0] the candidates must lie in.
    band_frac, band_max_m: points within min(band_frac x rise, band_max_m) of the
    predicted height. min_points: fewest points of a tread. cell_m: grid (m) of the
    connectivity in the horizontal plane (the largest component is the candidate).
    min_depth_frac: its 5-95 % extent along the flight must be this fraction of the going.
    max_surface_m: its flat surface must be no deeper. front_m, front_frac: the free points
    at its height in the front_m beyond its edge towards the lower steps (past a 5 cm gap)
    must be fewer than front_frac x what its own density gives over front_m (0: no check).
    stand_height_m: the height (m, along -R[1], camera at 0) of the surface the robot
    stands on, when known: then a tread is also looked for before the first one (index
    indices.min() - 1; 0 when the first is step 1, and the caller renumbers) if the first
    lies at least `min_stand_rises` rises from it (without a known stand height the floor
    or landing there passes as a tread too often). Returns a list of (index, (M,) int64)
    in increasing index.
    """
    c = centres @ R.T
    n = indices.astype(np.float64)
    A = np.c_[np.ones_like(n), n]
    (h0, rise), *_ = np.linalg.lstsq(A, -c[:, 1], rcond=None)
    (z0, going), *_ = np.linalg.lstsq(A, c[:, 2], rcond=None)
    if abs(rise) < 0.05 or abs(going) < 0.1:
        return []  # no flight to extrapolate (a tread and a patch, or two patches)
    band = min(band_frac * abs(rise), band_max_m)
    have = set(indices.tolist())
    wanted = [k for k in range(int(indices.min()) + 1, int(indices.max())) if k not in have]
    first = int(indices.min())
    if stand_height_m is not None \
            and abs(h0 + rise * first - stand_height_m) >= min_stand_rises * abs(rise):
        wanted.insert(0, first - 1)
    if not wanted:
        return []
    q = points @ R.T
    height, fwd, lat = -q[:, 1], q[:, 2], q[:, 0]
    xy_all = q[:, [0, 2]]
    found = []
    for k in wanted:
        sel = (free & (np.abs(height - (h0 + rise * k)) < band)
               & (np.abs(fwd - (z0 + going * k)) < 0.5 * abs(going))
               & (lat >= lateral[0]) & (lat <= lateral[1]))
        idx = np.flatnonzero(sel)
        if idx.size < min_points:
            continue
        comp = max(components(xy_all[idx], cell_m), key=len)
        idx = idx[comp]
        if idx.size < min_points:
            continue
        f5, f95 = percentile(fwd[idx], [5.0, 95.0])
        if f95 - f5 < min_depth_frac * abs(going):
            continue  # a strip: a riser's foot or a nosing, not a tread
        l5, l95 = percentile(lat[idx], [5.0, 95.0])
        if f5 <= 0.0 <= f95 and l5 <= 0.0 <= l95:
            continue  # under the camera: the robot's own tread
        if front_m > 0:
            # a tread ends at its nosing; a floor or landing runs on towards the robot at
            # the same height (tilted by a degree of IMU error it can also look shallow)
            toward = -np.sign(going)  # towards lower indices
            edge = f5 if toward < 0 else f95
            gap = toward * (fwd - edge)
            front = (free & (np.abs(height - median(height[idx])) < band)
                     & (lat >= l5) & (lat <= l95) & (gap > 0.05) & (gap < 0.05 + front_m))
            expected = idx.size / max(f95 - f5, 1e-3) * front_m
            if np.count_nonzero(front) > front_frac * expected:
                continue
        if max_surface_m > 0 and flat_surface_depth(height, xy_all, idx) > max_surface_m:
            continue  # part of a floor or landing
        found.append((k, idx.astype(np.int64)))
    return found
