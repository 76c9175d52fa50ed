"""Step height and depth from corrected tread centres (paper Eq. 5/6).

In the corrected frame (see `correction`), for a pair of treads p < n with index difference
N = n - p:
    d = (CP_z,n - CP_z,p) / N                       (Eq. 5)
    h = -(CP_y,n - CP_y,p) / N                      (Eq. 6; y points down, so the sign is
                                                     flipped to make h > 0 when stepping up)
h > 0 for ascending stairs and < 0 for descending ones; `step_parameters` returns these
signed values and the caller reports |h| with a direction.

The centres are means of the visible inliers (the paper's method). With every tread fully
visible, centre differences are exactly the going and the rise. With partly visible treads
(image border, occlusion by the nosing above on descending stairs) the visible centres are
biased towards the visible part, and so are d (mostly) and h (through a residual tilt);
that is kept deliberately to match the paper.
"""

from __future__ import annotations

import numpy as np

from simstairs.geometry.quantile import median

__all__ = ["step_parameters"]


def step_parameters(centres: np.ndarray, indices: np.ndarray):
    """Per-pair and overall signed height and depth.

    centres: (K, 3) corrected centres (metres) ordered by step index; indices: (K,) strictly
    increasing step indices. h and d are the medians of the consecutive-pair values.
    Returns (pairs, h_pairs, d_pairs, h, d): pairs is a list of (p, n) indices, h_pairs and
    d_pairs (K-1,) float arrays, h and d floats; for K < 2 the arrays are empty and h, d None.
    """
    k = centres.shape[0]
    if k < 2:
        return [], np.empty(0), np.empty(0), None, None
    idx = indices.astype(np.float64)
    steps = np.diff(idx)
    h_pairs = -np.diff(centres[:, 1]) / steps
    d_pairs = np.diff(centres[:, 2]) / steps
    pairs = [(int(a), int(b)) for a, b in zip(indices[:-1], indices[1:])]
    h, d = float(median(h_pairs)), float(median(d_pairs))
    return pairs, h_pairs, d_pairs, h, d
