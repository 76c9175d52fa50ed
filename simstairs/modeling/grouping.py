"""Grouping of labelled points into tread candidates (paper III.D "point cloud grouping").

Labels follow the paper: 0 = non-step, k >= 1 = step order. A group is the set of point
indices sharing one label; groups smaller than `min_points` are dropped. A group that holds
two height clusters (e.g. a network that gave two treads the same order) is split by
`split_by_height` along the group's own plane normal.
"""

from __future__ import annotations

import numpy as np

__all__ = ["group_by_label", "split_by_height"]


def group_by_label(labels: np.ndarray,
                   min_points: int) -> tuple[list[tuple[int, np.ndarray]], list[int]]:
    """Split point indices by label.

    labels: (N,) int, >= 0. Returns (groups, dropped): groups is a list of (label, (M,) int64
    indices) for every label >= 1 with at least `min_points` points, in increasing label
    order; dropped lists the labels >= 1 that had fewer points.
    """
    order = np.argsort(labels, kind="stable")  # one sort instead of a mask per label
    values, starts, counts = np.unique(labels[order], return_index=True, return_counts=True)
    groups: list[tuple[int, np.ndarray]] = []
    dropped: list[int] = []
    for value, start, count in zip(values.tolist(), starts.tolist(), counts.tolist()):
        if value < 1:
            continue
        if count < min_points:
            dropped.append(int(value))
            continue
        groups.append((int(value), order[start:start + count]))
    return groups, dropped


def split_by_height(heights: np.ndarray, gap_m: float, min_points: int,
                    sparse_frac: float = 0.01, min_frac: float = 0.1) -> list[np.ndarray]:
    """Split a group into the dense clusters of its 1-D height histogram.

    heights: (M,) metres along the group's plane normal. Bins are gap_m / 4 wide; a bin is
    dense when it holds more than max(2, sparse_frac * M) points, so stray points (RANSAC
    outliers, flying pixels) between or around treads neither bridge a gap nor form a
    cluster. Dense bins separated by fewer than gap_m of sparse bins belong to one cluster.
    A cluster (the points from its first to its last dense bin) counts when it holds at
    least `min_points` points and `min_frac` of the group. With two or more such clusters
    the group is cut half-way between them, so every point (stray ones too) lands in the
    nearer cluster's piece; returns those index arrays ordered by increasing height.
    Otherwise a single piece holding every index (nothing to split).
    """
    m = heights.size
    everything = [np.arange(m)]
    if m < 2 * min_points:
        return everything
    lo, hi = float(heights.min()), float(heights.max())
    if hi - lo < gap_m:
        return everything
    width = gap_m / 4.0
    nbins = int(np.ceil((hi - lo) / width)) + 1
    bins = np.minimum(((heights - lo) / width).astype(np.int64), nbins - 1)
    counts = np.bincount(bins, minlength=nbins)
    dense = np.flatnonzero(counts > max(2, int(sparse_frac * m)))
    if dense.size == 0:
        return everything
    need = int(np.ceil(gap_m / width))  # sparse bins in a gap as long as gap_m
    # Consecutive dense bins further apart than the gap start a new cluster.
    breaks = np.flatnonzero(np.diff(dense) > need)
    firsts = np.concatenate([dense[:1], dense[breaks + 1]])
    lasts = np.concatenate([dense[breaks], dense[-1:]])
    if firsts.size < 2:
        return everything
    members = [np.count_nonzero((bins >= a) & (bins <= b)) for a, b in zip(firsts, lasts)]
    keep = [i for i, c in enumerate(members) if c >= min_points and c >= min_frac * m]
    if len(keep) < 2:
        return everything
    # Cut half-way between kept clusters; stray points go to the nearer cluster (the
    # plane refit treats them as outliers).
    cuts = np.array([(lasts[i] + firsts[j] + 1) / 2.0 for i, j in zip(keep[:-1], keep[1:])])
    piece = np.searchsorted(cuts, bins + 0.5)
    return [np.flatnonzero(piece == j) for j in range(len(keep))]
