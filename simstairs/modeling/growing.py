"""Tread growing: extend each fitted tread over the unlabelled points of its own plane.

A segmentation net often labels only part of a far tread (a wide tread labelled over one
side of it, stringer faces included), so
the tread's centre sits tens of centimetres beside the visible tread's. The plane fitted to
the labelled part still predicts where the rest of the tread is: the label-0 points within
`band_m` of that plane, connected to the labelled inliers across the tread (lateral) axis,
belong to it when they widen it by `min_extension_m` or more (else the tread was labelled
across, and what joined are stray points of its risers and side faces, which growing
anyway turns into false treads on perfect labels). Growth is lateral
only: the points must also lie within the inliers' extent along the ascent axis (plus
`forward_margin_m`), because forward the plane runs into what is not the tread (a side wall
cut by the band is a line of points along the flight; an ascending flight's top tread runs
into the landing) while risers and nosings bound a tread there anyway.

Frames: the points' frame; R is the corrected frame's rotation (rows right, down, forward).
"""

from __future__ import annotations

import numpy as np

from simstairs.geometry.footprint import cell_labels
from simstairs.geometry.quantile import percentile

__all__ = ["grow_treads"]


def grow_treads(points: np.ndarray, free: np.ndarray, seeds: list[np.ndarray],
                planes: list[tuple[np.ndarray, float]], R: np.ndarray, *, band_m: float,
                cell_m: float, forward_margin_m: float, min_extension_m: float = 0.15,
                edge_percentile: float = 2.0) -> list[np.ndarray]:
    """Indices of the free points each tread grows over (module docstring).

    points: (N, 3) m. free: (N,) bool, the points no tread group holds (label 0). seeds: per
    tread, (M_i,) int indices of its plane inliers. planes: per tread (normal (3,) unit,
    offset m) with normal . p + offset = 0. R: (3, 3) rows lateral (x), down (y), forward
    (z) axes. band_m: most point-to-plane distance. cell_m: grid cell (m) of the
    connectivity test in the (lateral, forward) plane: a free point joins when its cell
    connects to a cell of the seed through occupied cells (`footprint.cell_labels`,
    8-connected: a diagonal neighbour is a neighbour, for sparse far points).
    forward_margin_m: how far beyond the seed's extent along the forward axis (its
    edge_percentile and 100 - edge_percentile percentiles) a point may lie. min_extension_m: a tread grows only when the joining
    points extend its lateral extent (same percentiles) by at least this much, in all.

    Returns one (G_i,) int64 array per tread; a point within the band of two treads goes to
    the nearer plane.
    """
    n = points.shape[0]
    free_idx = np.flatnonzero(free)
    q = points @ R.T
    fwd_free = q[free_idx, 2]
    best = np.full(n, np.inf)
    dist = np.full(n, np.inf)
    owner = np.full(n, -1, dtype=np.int64)
    for i, (seed, (normal, offset)) in enumerate(zip(seeds, planes)):
        if seed.size == 0:
            continue
        lo, hi = percentile(q[seed, 2], [edge_percentile, 100.0 - edge_percentile])
        # + 1 um: after the rotation, points of one row across the tread differ in the last
        # bits, and a margin of 0 must still take the whole row
        lo, hi = lo - 1e-6 - forward_margin_m, hi + 1e-6 + forward_margin_m
        # the forward window first (one coordinate), the plane distance on what is left
        cand_idx = free_idx[(fwd_free >= lo) & (fwd_free <= hi)]
        d = np.abs(points[cand_idx] @ normal + offset)
        cand_idx = cand_idx[d < band_m]
        dist[cand_idx] = d[d < band_m]
        if cand_idx.size == 0:
            continue
        xlo, xhi = percentile(q[seed, 0], [edge_percentile, 100.0 - edge_percentile])
        xc = q[cand_idx, 0]
        if max(0.0, xc.max() - xhi) + max(0.0, xlo - xc.min()) < min_extension_m:
            continue  # connected or not, the candidates cannot widen it enough (below)
        comp_of, _ = cell_labels(q[np.r_[seed, cand_idx]][:, [0, 2]], cell_m)
        joined = np.isin(comp_of[seed.size:], np.unique(comp_of[:seed.size]))
        idx = cand_idx[joined]
        if idx.size:
            # no lateral extension: the tread was labelled across; what joined are stray
            # points of its risers and side faces, which would only move its centre
            xg = q[idx, 0]
            if max(0.0, xg.max() - xhi) + max(0.0, xlo - xg.min()) < min_extension_m:
                continue
        nearer = dist[idx] < best[idx]
        best[idx[nearer]] = dist[idx[nearer]]
        owner[idx[nearer]] = i
    order = np.argsort(owner, kind="stable")
    bounds = np.searchsorted(owner[order], np.arange(len(seeds) + 1))
    return [order[bounds[i]:bounds[i + 1]].astype(np.int64) for i in range(len(seeds))]
