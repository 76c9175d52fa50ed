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

__all__ = ["nosing_depths", "step_parameters"]


def nosing_depths(inliers_corrected: list[np.ndarray], indices: np.ndarray, ascending: bool,
                  percentile: float, aggregate: str = "median",
                  centres_z: np.ndarray | None = None, check_frac: float = 0.0):
    """Per-pair and overall step depth from nosing edges instead of centres.

    inliers_corrected: per tread (M_k, 3) inlier points in the corrected frame (z = ascent
    axis from step 1 towards step 2). A tread's nosing faces the lower steps: the low-z edge
    when ascending, the high-z edge when descending; it is taken as the `percentile` (or
    100 - percentile) of the tread's z. Returns (d_pairs (K-1,), d).
    centres_z (K,), check_frac > 0: a pair whose edge depth differs from its centre depth
    (Eq. 5 on centres_z, the corrected centres' z) by more than check_frac of the larger
    of the two takes the centre depth: a tread whose points run into clutter beyond its
    nosing moves its edge percentile by up to metres, its centre by a fraction of that (a
    tread half hidden moves its centre by a quarter going: 1/4 of the larger, kept at 0.3).
    """
    q = percentile if ascending else 100.0 - percentile
    edge = np.array([np.percentile(p[:, 2], q) for p in inliers_corrected])
    steps = np.diff(indices.astype(np.float64))
    d_pairs = np.diff(edge) / steps
    if check_frac > 0 and centres_z is not None:
        d_c = np.diff(np.asarray(centres_z, dtype=np.float64)) / steps
        off = np.abs(d_pairs - d_c) > check_frac * np.maximum(np.abs(d_c), np.abs(d_pairs))
        d_pairs = np.where(off, d_c, d_pairs)
    if aggregate == "median":
        return d_pairs, float(np.median(d_pairs))
    x = indices - indices.mean()
    return d_pairs, float(x @ (edge - edge.mean()) / float(x @ x))


def step_parameters(centres: np.ndarray, indices: np.ndarray, aggregate: str = "median"):
    """Per-pair and overall signed height and depth.

    centres: (K, 3) corrected centres (metres) ordered by step index; indices: (K,) strictly
    increasing step indices. aggregate: "median" (median of the consecutive-pair values) or
    "lstsq" (slope of the least-squares line of -y and z against step index over all
    treads; equals the pair values when the centres are exactly collinear).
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
    if aggregate == "median":
        h, d = float(np.median(h_pairs)), float(np.median(d_pairs))
    elif aggregate == "lstsq":
        x = idx - idx.mean()
        denom = float(x @ x)
        h = float(-(x @ (centres[:, 1] - centres[:, 1].mean())) / denom)
        d = float((x @ (centres[:, 2] - centres[:, 2].mean())) / denom)
    else:
        raise ValueError(f"aggregate must be 'median' or 'lstsq'; got {aggregate!r}")
    return pairs, h_pairs, d_pairs, h, d
