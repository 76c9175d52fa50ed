"""Percentiles and medians of small 1-D arrays, without numpy's per-call overhead.

The modeling takes a few hundred percentiles and medians a frame, mostly of tens to a
few thousand values; `np.percentile` and `np.median` spend more time dispatching than
partitioning there. These give numpy's default results ("linear" interpolation, the
mean of the two middle values) to the last bit for finite float arrays (tested against
numpy); NaN handling and axes are numpy's business.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["percentile", "percentile_columns", "median"]


def percentile(a: np.ndarray, q) -> np.ndarray | float:
    """numpy.percentile(a, q) of a finite 1-D array a (any float dtype is taken as float64).

    q: a float in [0, 100] (returns a float) or a sequence of them (returns (len(q),))."""
    x = np.asarray(a, dtype=np.float64).ravel()
    n = x.size
    if n == 0:
        raise ValueError("percentile of an empty array")
    scalar = np.ndim(q) == 0
    qs = [float(q)] if scalar else [float(v) for v in q]
    # as numpy: the virtual index (n - 1) q / 100, its floor and the next, clamped to the
    # array; gamma against the clamped lower index (-1 above the top, as numpy's)
    spots = []
    for qv in qs:
        v = (n - 1) * (qv / 100.0)
        if v >= n - 1:
            spots.append((n - 1, n - 1, v + 1.0))
        elif v < 0:
            spots.append((0, 0, v))
        else:
            lo = math.floor(v)
            spots.append((lo, lo + 1, v - lo))
    part = np.partition(x, sorted({i for s in spots for i in s[:2]}))
    out = []
    for i0, i1, g in spots:
        x0, x1 = float(part[i0]), float(part[i1])
        d = x1 - x0
        out.append(x1 - d * (1.0 - g) if g >= 0.5 else x0 + d * g)
    return out[0] if scalar else np.array(out)


def percentile_columns(a: np.ndarray, q) -> np.ndarray:
    """numpy.percentile(a, q, axis=0) of a finite 2-D array a (M, C): (len(q), C)."""
    x = np.asarray(a, dtype=np.float64)
    n = x.shape[0]
    if n == 0:
        raise ValueError("percentile of an empty array")
    srt = np.sort(x, axis=0)
    out = []
    for qv in (float(v) for v in q):
        v = (n - 1) * (qv / 100.0)
        if v >= n - 1:
            i0 = i1 = n - 1
            g = v + 1.0
        elif v < 0:
            i0 = i1 = 0
            g = v
        else:
            i0 = math.floor(v)
            i1, g = i0 + 1, v - i0
        x0, x1 = srt[i0], srt[i1]
        d = x1 - x0
        out.append(x1 - d * (1.0 - g) if g >= 0.5 else x0 + d * g)
    return np.array(out)


def median(a: np.ndarray) -> float:
    """numpy.median(a) of a finite 1-D array a."""
    x = np.asarray(a, dtype=np.float64).ravel()
    n = x.size
    if n == 0:
        raise ValueError("median of an empty array")
    k = n // 2
    if n % 2:
        return float(np.partition(x, k)[k])
    part = np.partition(x, [k - 1, k])
    return float((part[k - 1] + part[k]) / 2.0)
