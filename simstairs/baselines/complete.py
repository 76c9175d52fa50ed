"""Sequence completion of the learning-free segmenter: the steps its plane extraction
missed, looked for where the staircase found so far predicts them (`complete_steps`)."""

from __future__ import annotations

import math

import numpy as np

from simstairs.geometry.footprint import horizontal_basis
from simstairs.ordering.surfaces import ORDER_TOL_M, SurfaceDesc

from .config import ASSIGN_MAX_TILT_DEG, ASSIGN_MIN_M, ASSIGN_SIGMA, BaselineConfig

__all__ = ["complete_steps"]


def complete_steps(points: np.ndarray, normals: np.ndarray, owner: np.ndarray,
                   labels: np.ndarray, descs: list[SurfaceDesc], up: np.ndarray,
                   ascent_dir: np.ndarray, rise: float, direction: str,
                   cfg: BaselineConfig) -> np.ndarray:
    """Sequence completion: look for the steps the plane extraction missed (far treads
    whose estimated normals are too poor to make candidates) where the staircase found so
    far predicts them, and label them.

    Needs at least two labelled steps (for the going g: median distance along the ascent
    axis per step). For each missing number k - inside the flight (gaps) and beyond its
    last step (one missing step may be skipped) - the step is predicted at height
    h_last + k' * rise (signed by the direction) and centre s_last + k' * g; it is accepted
    when at least min_plane_points points that belong to no plane lie there: within the
    last step's assignment band of that height, within 0.6 g of that centre along the
    axis, inside the steps' lateral span (+ order_tol_m), normal not near-vertical
    (assign_max_tilt_deg). Its height is then refined as their mean, and the search goes
    on from it. labels: (N,) int16, updated copy returned.
    """
    by_k: dict[int, SurfaceDesc] = {}
    for d in descs:  # one surface per step number: the largest
        if d.role == "step" and (d.step not in by_k or d.count > by_k[d.step].count):
            by_k[d.step] = d
    steps = [by_k[k] for k in sorted(by_k)]
    if len(steps) < 2 or direction not in ("up", "down"):
        return labels
    sign = 1.0 if direction == "up" else -1.0
    basis = horizontal_basis(up)
    f2 = basis @ ascent_dir
    f2 /= np.linalg.norm(f2)
    perp = np.array([-f2[1], f2[0]])
    ks = np.array([d.step for d in steps], dtype=np.float64)
    sm = np.array([d.s_mid for d in steps])
    per = np.diff(sm) / np.diff(ks)
    g = float(np.median(per))
    if not g > 0.05:
        return labels
    free = np.flatnonzero(owner < 0)
    if free.size < cfg.min_plane_points:
        return labels
    ab = points[free] @ basis.T
    s_f, l_f, h_f = ab @ f2, ab @ perp, points[free] @ up
    with np.errstate(invalid="ignore"):
        flat = ~(np.abs(normals[free] @ up) < math.cos(math.radians(ASSIGN_MAX_TILT_DEG)))
    lat_lo = min(float(np.quantile(d.ab @ perp, 0.02)) for d in steps) - ORDER_TOL_M
    lat_hi = max(float(np.quantile(d.ab @ perp, 0.98)) for d in steps) + ORDER_TOL_M
    ok_f = flat & (l_f >= lat_lo) & (l_f <= lat_hi)
    taken = np.zeros(free.size, dtype=bool)
    out = labels.copy()

    def search(k_from: int, h_from: float, s_from: float, band: float, k: int):
        """Points of step k predicted from a step (k_from, h_from, s_from): (sel, h)."""
        n = k - k_from
        h0, s0 = h_from + sign * rise * n, s_from + g * n
        sel = ok_f & ~taken & (np.abs(s_f - s0) <= 0.6 * g)
        for _ in range(2):
            cand = sel & (np.abs(h_f - h0) < band)
            if np.count_nonzero(cand) < cfg.min_plane_points:
                return None, h0
            h0 = float(h_f[cand].mean())
        return cand, h0

    def band_of(d: SurfaceDesc) -> float:
        return min(max(ASSIGN_MIN_M, ASSIGN_SIGMA * d.plane.spread_m),
                   0.4 * rise)

    # gaps inside the flight, then beyond its last step
    anchors = [(d.step, d.height, d.s_mid, band_of(d)) for d in steps]
    for (k0, h0, s0, b0), (k1, _, _, _) in zip(anchors[:-1], anchors[1:]):
        for k in range(k0 + 1, k1):
            sel, _ = search(k0, h0, s0, b0, k)
            if sel is not None:
                taken |= sel
                out[free[sel]] = k
    k0, h0, s0, b0 = anchors[-1]
    k, misses = k0 + 1, 0
    while misses <= 1 and k <= k0 + 30:
        sel, h_new = search(k0, h0, s0, b0, k)
        if sel is None:
            misses += 1
        else:
            taken |= sel
            out[free[sel]] = k
            k0, h0, s0 = k, h_new, float(np.median(s_f[sel]))
            misses = 0
        k += 1
    return out
