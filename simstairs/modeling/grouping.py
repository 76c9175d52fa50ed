"""Grouping of labelled points into tread candidates (paper III.D "point cloud grouping").

Labels follow the paper: 0 = non-step, k >= 1 = step order. A group is the set of point
indices sharing one label; groups smaller than `min_points` are dropped. A group that holds
two height clusters (e.g. a network that gave two treads the same order) is split by
`split_by_height` along the group's own plane normal.
"""

from __future__ import annotations

import numpy as np

__all__ = ["group_by_label", "split_by_height"]


def group_by_label(labels: np.ndarray, min_points: int) -> tuple[list[tuple[int, np.ndarray]], list[int]]:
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
                    sparse_frac: float = 0.01) -> list[np.ndarray]:
    """Split a group at (almost) empty runs of its 1-D height histogram.

    heights: (M,) metres along the group's plane normal. Bins are gap_m / 4 wide; a bin is
    "empty" when it holds at most max(2, sparse_frac * M) points, so a few stray points
    between two treads do not hide the gap. A run of empty bins at least gap_m long splits
    the group. Pieces with fewer than `min_points` points are discarded (they are stray
    points, not a tread). Returns index arrays into `heights`, ordered by increasing height;
    a single piece (all indices) when there is nothing to split.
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
    empty = counts <= max(2, int(sparse_frac * m))
    need = int(np.ceil(gap_m / width))  # bins in a run as long as the gap
    # Cut points: the middle bin of every empty run of at least `need` bins.
    cuts: list[int] = []
    run_start = None
    for i in range(nbins + 1):
        if i < nbins and empty[i]:
            if run_start is None:
                run_start = i
        elif run_start is not None:
            if i - run_start >= need:
                cuts.append((run_start + i) // 2)
            run_start = None
    if not cuts:
        return everything
    piece_of_bin = np.searchsorted(np.asarray(cuts), np.arange(nbins), side="right")
    piece = piece_of_bin[bins]
    pieces = [np.flatnonzero(piece == j) for j in range(len(cuts) + 1)]
    pieces = [p for p in pieces if p.size >= min_points]
    return pieces if len(pieces) > 1 else everything
