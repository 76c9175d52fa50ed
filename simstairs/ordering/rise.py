"""The rise of a staircase from the heights of its levels: one estimator for both orderings.

`rise_on_grid(u)`: u are level heights above a reference level (the stand surface, or the
first tread), m. Candidates are the gaps u_i - u_j and the heights u_i divided by 1, 2 or 3
that lie in StairPriors.rise_m. Each candidate r is refitted by least squares over its
on-grid levels (within RISE_TOL of a whole number n >= 1 of rises: u ~ n r) and scored by
the number of distinct grid slots n taken minus half the number of empty slots below the
highest one; ties go to the larger rise. Half the true rise also fits every level, but
leaves every other slot empty, and loses. A missed tread or a mid landing leaves one empty
slot (a gap of two rises), which a median of consecutive gaps cannot tell from a rise of
twice the size; a box or clutter patch between two levels takes no slot, where it would
halve a median gap. A candidate needs two surfaces one rise apart (the reference counts), so a
floor and a table are no staircase: None.
"""

from __future__ import annotations

import numpy as np

from simstairs.geometry import PRIORS

__all__ = ["CAM_HEIGHT_TOL_M", "RISE_FRAC_TOL", "RISE_TOL", "rise_on_grid", "step_numbers"]

# a level within this of -cam_height_m (the camera's height above the surface the robot
# stands on, from leg kinematics) is that surface (an IMU up a degree off raises a floor
# 3 m away by 5 cm)
CAM_HEIGHT_TOL_M = 0.08
# a level further than this fraction of a rise from a whole number of rises above the
# reference is off the step grid (tables, boxes) in the surface ordering
RISE_FRAC_TOL = 0.3
# ... and what the rise fit itself counts as on the grid
RISE_TOL = min(0.15, 0.5 * RISE_FRAC_TOL)


def rise_on_grid(u: np.ndarray) -> float | None:
    """The rise (m) that puts the most levels u (L,) m, heights above the reference, on a
    grid of whole rises (see the module docstring); None when no candidate qualifies."""
    u = np.asarray(u, dtype=np.float64)
    if u.size == 0:
        return None
    diffs = np.abs(u[:, None] - u[None, :])[np.triu_indices(u.size, 1)]
    base = np.concatenate([u, diffs])
    cands = np.concatenate([base / n for n in (1, 2, 3)])
    cands = np.unique(np.round(cands[(cands >= PRIORS.rise_m[0]) & (cands <= PRIORS.rise_m[1])],
                               4))
    best, best_key = None, None
    for r in cands.tolist():
        for _ in range(2):
            n = np.round(u / r)
            on = (n >= 1) & (np.abs(u / r - n) <= RISE_TOL)
            if not on.any():
                break
            r = float(u[on] @ n[on] / (n[on] @ n[on]))
        n = np.round(u / r)
        on = (n >= 1) & (np.abs(u / r - n) <= RISE_TOL)
        if not on.any() or not PRIORS.rise_m[0] <= r <= PRIORS.rise_m[1]:
            continue
        slots = set(n[on].astype(int).tolist())
        if not any(k - 1 in slots or k == 1 for k in slots):
            continue  # no two surfaces one rise apart (e.g. floor and a table): no stairs
        key = (len(slots) - 0.5 * (max(slots) - len(slots)), r)
        if best_key is None or key > best_key:
            best, best_key = r, key
    return best


def step_numbers(level_h: np.ndarray) -> tuple[np.ndarray, float | None]:
    """(numbers (K,) int, rise m or None) of levels in step order, level_h (K,) m: level k is
    1 + round(u_k / r), u_k its height above the first level and r = `rise_on_grid` of
    those heights, so a missed tread or a mid landing uses up a number, as the truth labels
    do; 0 (not a step) when u_k / r is further than RISE_FRAC_TOL from a whole number or
    under half a rise (a box top or a clutter patch between two treads). No rise on the
    grid: numbered one apart."""
    level_h = np.asarray(level_h, dtype=np.float64)
    if level_h.size == 0:
        return np.zeros(0, dtype=np.int64), None
    u = np.abs(level_h - level_h[0])
    rise = rise_on_grid(u[1:]) if u.size > 1 else None
    if rise is None:
        return np.arange(1, u.size + 1), None
    q = u / rise
    n = np.rint(q)
    on = (np.abs(q - n) <= RISE_FRAC_TOL) & (n >= 1)
    on[0] = True
    return np.where(on, 1 + n, 0).astype(np.int64), rise
