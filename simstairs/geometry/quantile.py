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


def _spots(n: int, qs) -> list[tuple[int, int, float]]:
    """Per percentile q (0-100) of n sorted values, numpy's (lower index, upper index,
    gamma): the virtual index (n - 1) q / 100, its floor and the next, clamped to the
    array, gamma against the clamped lower index (-1 above the top, as numpy's)."""
    out = []
    for qv in qs:
        v = (n - 1) * (float(qv) / 100.0)
        if v >= n - 1:
            out.append((n - 1, n - 1, v + 1.0))
        elif v < 0:
            out.append((0, 0, v))
        else:
            lo = math.floor(v)
            out.append((lo, lo + 1, v - lo))
    return out


def _lerp(x0, x1, g: float):
    """numpy's linear interpolation between x0 and x1 at gamma g."""
    d = x1 - x0
    return x1 - d * (1.0 - g) if g >= 0.5 else x0 + d * g


def percentile(a: np.ndarray, q) -> np.ndarray | float:
    """numpy.percentile(a, q) of a finite 1-D array a (any float dtype is taken as float64).

    q: a float in [0, 100] (returns a float) or a sequence of them (returns (len(q),))."""
    x = np.asarray(a, dtype=np.float64).ravel()
    if x.size == 0:
        raise ValueError("percentile of an empty array")
    scalar = np.ndim(q) == 0
    spots = _spots(x.size, [q] if scalar else q)
    part = np.partition(x, sorted({i for s in spots for i in s[:2]}))
    out = [_lerp(float(part[i0]), float(part[i1]), g) for i0, i1, g in spots]
    return out[0] if scalar else np.array(out)


def percentile_columns(a: np.ndarray, q) -> np.ndarray:
    """numpy.percentile(a, q, axis=0) of a finite 2-D array a (M, C): (len(q), C)."""
    x = np.asarray(a, dtype=np.float64)
    if x.shape[0] == 0:
        raise ValueError("percentile of an empty array")
    srt = np.sort(x, axis=0)
    return np.array([_lerp(srt[i0], srt[i1], g) for i0, i1, g in _spots(x.shape[0], q)])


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
