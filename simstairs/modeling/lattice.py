"""Global staircase fit: step height and depth as the spacing of a lattice (design §6.7).

A straight flight is a lattice. In the corrected frame (`correction`: -y is up, +z runs
from step 1 towards step 2) tread k lies at the height

    t_k = t_0 + n_k h                                         (1)

and its nosing edge at the position

    s_k = a_N + n_k d                                         (2)

along the ascent axis, with integers n_k. A riser seen between the levels n_j - 1 and n_j
lies at

    r_j = a_R + n_j d                                         (3)

(its own offset: a riser stands a nosing behind the nosing above it), and a tread's back
edge (a closed riser's foot, an open tread's back) at

    b_k = a_B + n_k d                                         (4) Gaps in the n_k are
missed treads or a mid landing; the paper's Eq. 5/6 divide by the index difference
N(n, p) and are exact on such a lattice once the integers are right. The integers are
what the labels cannot be trusted with: a missed tread makes two consecutive labels one
step apart that are two apart, a merged pair one tread, a floor strip an extra one.

The fit (`fit_lattice`):

1. Candidate rises: every |t_i - t_j| / m, m = 1 .. MAX_MULTIPLE, within the rise prior
   (`StairPriors.rise_m`).
2. For a candidate h: t_0 from the weighted circular mean of the phases 2 pi t_k / h,
   n_k = round((t_k - t_0) / h), e_k = t_k - t_0 - n_k h, and the score

       S(h) = sum_k w_k max(0, 1 - (e_k / tau_h)^2) - GAP_COST * G(h),  tau_h = TOL_FRAC h,

   with w_k = min(1, inliers_k / FULL_SUPPORT) (a sparse far tread is as good a lattice
   point as a near one; a few dozen stray points split off a group count less) and G(h)
   the lattice positions left empty between the lowest and the highest inlier. Every divisor
   h / m fits every tread as well; it leaves (m - 1) empty positions per step and loses.
3. Candidates in decreasing score: the first for which two of its treads' nosings lie a
   going of the prior apart per integer decides; without nosings, the best.
   This breaks the one ambiguity heights alone leave (two treads two rises apart read as
   one rise of 2h when 2h is a plausible rise; 2d rarely is a plausible going).
4. Least squares with those integers. h: slope of (1) over the height inliers. d: from
   the pair slope (risers first, else nosings) that puts the most observations on its line,
   the common slope of (2) and (3), one offset per series, over the depth observations within
   tau_d = TOL_FRAC d of the line (re-selected twice; a partly seen tread's edge, a
   landing's far edge, leave); a d outside the going prior is no answer (d_m None). Standard errors sigma / sqrt(sum (n - n_mean)^2), sigma from
   the residuals, None without a residual degree of freedom.

A tread off the height lattice (|e_k| > tau_h) is rejected, as is the lighter of two treads
on one lattice position; a nosing off the depth line is left out of d only (the tread's
height still counts).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from simstairs.geometry import PRIORS, StairPriors
from simstairs.geometry.quantile import median

__all__ = ["LatticeFit", "fit_lattice", "MAX_MULTIPLE", "TOL_FRAC", "GAP_COST"]

MAX_MULTIPLE = 4   # the most rises one height difference is read as (three missed treads)
TOL_FRAC = 0.2     # lattice tolerance, fraction of the spacing (half-way would be 0.5)
GAP_COST = 0.5     # score of an empty lattice position, in treads
FULL_SUPPORT = 100  # inliers at which a tread counts fully in the score (fewer: that share)


@dataclass(frozen=True, eq=False)
class LatticeFit:
    """Result of `fit_lattice`.

    h_m, d_m: rise and going (m, > 0), or None (d: no usable nosing or riser).
    h_se_m, d_se_m: their standard errors (m), None without a residual degree of freedom.
    n: (K,) int, lattice integer of each input tread (0 for the lowest kept tread), -1 where
      rejected. height_inlier, depth_inlier: (K,) bool, the treads (1) and the nosings (2)
      used. riser_n: (R,) int lattice integer of each riser cue, riser_inlier: (R,) bool.
      back_inlier: (K,) bool, the back edges (4) used.
    rejected: ((tread position, reason), ...). cue: what decided d ("nosing+riser",
      "nosing", "riser", "none").
    """

    h_m: float | None
    d_m: float | None
    h_se_m: float | None
    d_se_m: float | None
    n: np.ndarray
    height_inlier: np.ndarray
    depth_inlier: np.ndarray
    riser_n: np.ndarray
    riser_inlier: np.ndarray
    back_inlier: np.ndarray
    rejected: tuple[tuple[int, str], ...]
    cue: str

    def to_json_dict(self) -> dict:
        f = lambda v: None if v is None else float(v)  # noqa: E731
        return {"h_m": f(self.h_m), "d_m": f(self.d_m), "h_se_m": f(self.h_se_m),
                "d_se_m": f(self.d_se_m), "n": [int(v) for v in self.n],
                "depth_inlier": [bool(v) for v in self.depth_inlier],
                "back_inlier": [bool(v) for v in self.back_inlier],
                "risers": int(self.riser_inlier.sum()), "cue": self.cue,
                "rejected": [{"tread": int(k), "why": w} for k, w in self.rejected]}


def _assign(t: np.ndarray, w: np.ndarray, h: np.ndarray):
    """For candidates h (C,): integers (C, K), residuals (C, K) of heights t (K,)."""
    phase = 2 * np.pi * t[None, :] / h[:, None]
    c = (w * np.cos(phase)).sum(axis=1)
    s = (w * np.sin(phase)).sum(axis=1)
    t0 = np.arctan2(s, c) / (2 * np.pi) * h
    n = np.rint((t[None, :] - t0[:, None]) / h[:, None])
    return n, t[None, :] - t0[:, None] - n * h[:, None]


def _unique(inl: np.ndarray, n: np.ndarray, w: np.ndarray) -> np.ndarray:
    """inl (K,) bool less the lighter (weights w) of treads sharing a lattice integer n."""
    keep = inl.copy()
    for v in np.unique(n[inl]):
        same = np.flatnonzero(inl & (n == v))
        if same.size > 1:
            keep[same] = False
            keep[same[np.argmax(w[same])]] = True
    return keep


def _pair_slope(n: np.ndarray, s: np.ndarray, lo: float, hi: float) -> float | None:
    """The slope of s (m) over integers n, from a pair of observations, that puts the most
    observations within TOL_FRAC of it on its line (ties: the smaller median residual),
    among the pair slopes whose magnitude lies in [lo, hi]; None without one."""
    i, j = np.triu_indices(n.size, 1)
    dn = n[j] - n[i]
    ok = dn != 0
    slopes = (s[j] - s[i])[ok] / dn[ok]
    slopes = slopes[(np.abs(slopes) >= lo) & (np.abs(slopes) <= hi)]
    best, key = None, None
    for b in slopes:
        res = np.abs(s - b * n - median(s - b * n))
        k = (int((res <= TOL_FRAC * abs(b)).sum()), -float(median(res)))
        if key is None or k > key:
            best, key = float(b), k
    return best


def _series_residuals(n, y, series, slope, use):
    """Residuals of y against slope n + each series' offset (median over `use`)."""
    res = np.empty_like(y)
    for kk in np.unique(series):
        sel = series == kk
        ref = sel & use if (sel & use).any() else sel
        res[sel] = y[sel] - slope * n[sel] - median((y - slope * n)[ref])
    return res


def _enough(n, series, use) -> bool:
    """Does `use` pin a slope: two observations of one series on different integers?"""
    return any(np.unique(n[use & (series == kk)]).size >= 2 for kk in np.unique(series))


def _depth_ransac(n, y, series, lo, hi) -> np.ndarray | None:
    """(M,) bool: the observations on the line whose slope, from a pair of one series, lies
    in [lo, hi] and puts the most observations of all series within TOL_FRAC of it (ties:
    the smaller median residual of those); None without such a pair. Each series' offset
    is the seed pair's mean for its own series, the median of the others'."""
    i, j = np.triu_indices(y.size, 1)
    ok = (series[i] == series[j]) & (n[i] != n[j])
    i, j = i[ok], j[ok]
    if i.size == 0:
        return None
    slope = (y[j] - y[i]) / (n[j] - n[i])
    sel = (np.abs(slope) >= lo) & (np.abs(slope) <= hi)
    i, j, slope = i[sel], j[sel], slope[sel]
    if slope.size == 0:
        return None
    r = y[None, :] - slope[:, None] * n[None, :]  # (C, M) before the offsets
    off = np.empty_like(r)
    for kk in np.unique(series):
        cols = series == kk
        off[:, cols] = np.median(r[:, cols], axis=1)[:, None]
    own = series[i]
    seed_off = 0.5 * (r[np.arange(i.size), i] + r[np.arange(i.size), j])
    off = np.where(series[None, :] == own[:, None], seed_off[:, None], off)
    res = np.abs(r - off)
    on = res <= TOL_FRAC * np.abs(slope)[:, None]
    count = on.sum(axis=1)
    med = np.array([median(res[c, on[c]]) for c in range(slope.size)])
    best = int(np.lexsort((med, -count))[0])
    if not _enough(n, series, on[best]):
        return None
    return on[best]


def _line(n: np.ndarray, y: np.ndarray, series: np.ndarray):
    """Least squares y = a_series + slope n; returns (slope, se or None, residuals)."""
    ids = np.unique(series)
    A = np.column_stack([n] + [(series == k).astype(np.float64) for k in ids])
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    res = y - A @ coef
    dof = y.size - A.shape[1]
    se = None
    if dof > 0:
        # the slope's variance: sigma^2 (A^T A)^-1 [0, 0]
        cov = np.linalg.pinv(A.T @ A)
        se = float(np.sqrt(res @ res / dof * cov[0, 0]))
    return float(coef[0]), se, res


def fit_lattice(heights, nosings=None, *, backs=None, risers=None, weights=None,
                priors: StairPriors = PRIORS, check_going: bool = True) -> LatticeFit:
    """Fit the lattice (1)-(3) of the module docstring.

    heights: (K,) m, tread heights along the stair's up axis, signed so that they grow in
      step order (ascending: -y corrected; descending: +y).
    nosings: (K,) m, nosing-edge positions along the corrected forward axis (+z, step 1
      towards step 2), NaN where unknown; None: no depth cue from the treads.
    backs: (K,) m, the treads' back edges (the side away from the lower steps) along +z,
      NaN where unknown: a series of its own (a closed riser's foot, an open tread's back).
    risers: (R, 2) rows (height of the riser's middle, position along +z), m, signed as
      heights and nosings; their integer is the upper level they lead to.
    weights: (K,) > 0 inlier counts: a tread's vote is min(1, weight / FULL_SUPPORT), and of
      two treads on one lattice position the heavier stays; None: every vote 1.
    check_going: step 3 of the module docstring; False takes the best-scoring rise (a
      turning or curved flight's nosings lie on no one axis, so no going checks it).
    Returns a LatticeFit; h_m None when fewer than two treads fit a rise in the prior.
    """
    t = np.asarray(heights, dtype=np.float64).reshape(-1)
    k = t.size
    s = (np.full(k, np.nan) if nosings is None
         else np.asarray(nosings, dtype=np.float64).reshape(-1))
    w = np.ones(k) if weights is None else np.asarray(weights, dtype=np.float64).reshape(-1)
    bk = (np.full(k, np.nan) if backs is None
          else np.asarray(backs, dtype=np.float64).reshape(-1))
    r = (np.empty((0, 2)) if risers is None
         else np.asarray(risers, dtype=np.float64).reshape(-1, 2))
    if s.shape != (k,) or w.shape != (k,) or bk.shape != (k,):
        raise ValueError(f"nosings, backs and weights must have one entry per height ({k}); "
                         f"got shapes {s.shape}, {bk.shape} and {w.shape}")
    none = LatticeFit(None, None, None, None, np.full(k, -1), np.zeros(k, bool),
                      np.zeros(k, bool), np.full(len(r), -1), np.zeros(len(r), bool),
                      np.zeros(k, bool), tuple((i, "fewer than two treads on a lattice") for i in range(k)),
                      "none")
    if k < 2 or not np.isfinite(t).all():
        return none
    lo, hi = priors.rise_m
    i, j = np.triu_indices(k, 1)
    diff = np.abs(t[j] - t[i])
    cand = (diff[:, None] / np.arange(1, MAX_MULTIPLE + 1)[None, :]).ravel()
    cand = np.unique(np.round(cand[(cand >= lo) & (cand <= hi)], 4))
    if cand.size == 0:
        return none
    vote = np.ones(k) if weights is None else np.minimum(1.0, w / FULL_SUPPORT)
    n_all, e_all = _assign(t, vote, cand)
    tau = TOL_FRAC * cand[:, None]
    inl = np.abs(e_all) <= tau
    fit_score = (np.where(inl, 1.0 - (e_all / tau) ** 2, 0.0) * vote).sum(axis=1)
    gaps = np.zeros(cand.size)
    for c in range(cand.size):
        nn = np.unique(n_all[c, inl[c]])
        gaps[c] = (nn[-1] - nn[0] + 1 - nn.size) if nn.size else 0
    score = fit_score - GAP_COST * gaps
    order = np.argsort(-score, kind="stable")
    glo, ghi = priors.going_m
    has_s = np.isfinite(s)
    chosen = None
    for c in (order if check_going else ()):
        if inl[c].sum() < 2:
            break
        # the nosings check it (a back edge moves with what is seen of a tread)
        m = _unique(inl[c], n_all[c], w) & has_s
        if m.sum() < 2:
            chosen = c if chosen is None else chosen
            continue  # no depth to check it by; a later candidate may have one
        if _pair_slope(n_all[c, m], s[m], glo, ghi) is not None:
            chosen = c
            break
    if chosen is None:
        chosen = order[0] if inl[order[0]].sum() >= 2 else None
    if chosen is None:
        return none
    n = n_all[chosen].astype(np.int64)
    h_in = inl[chosen].copy()
    rejected = [(q, f"height {t[q]:.3f} m is off the lattice of rise {cand[chosen]:.3f} m")
                for q in np.flatnonzero(~h_in)]
    uniq = _unique(h_in, n, w)  # one tread per lattice position: the heavier stays
    for q in np.flatnonzero(h_in & ~uniq):
        keep = np.flatnonzero(uniq & (n == n[q]))[0]
        rejected.append((int(q), f"same lattice step as tread {int(keep)}"))
    h_in = uniq
    if h_in.sum() < 2:
        return none
    n = n - n[h_in].min()
    h, h_se, _ = _line(n[h_in].astype(np.float64), t[h_in], np.zeros(int(h_in.sum())))

    # depth: one line of slope d through every series (nosings, risers, back edges), each
    # with its own offset
    r_n = np.full(len(r), -1, dtype=np.int64)
    if len(r):
        t0 = float(median(t[h_in] - n[h_in] * h))
        r_n = np.ceil((r[:, 0] - t0) / h).astype(np.int64)  # the level each riser leads to
    s_in, b_in = h_in & has_s, h_in & np.isfinite(bk)
    obs_n = np.concatenate([n[s_in], r_n, n[b_in]]).astype(np.float64)
    obs_y = np.concatenate([s[s_in], r[:, 1], bk[b_in]])
    obs_k = np.repeat([0, 1, 2], [int(s_in.sum()), len(r), int(b_in.sum())])
    use = _depth_ransac(obs_n, obs_y, obs_k, glo, ghi)
    d = d_se = None
    if use is not None:
        for _ in range(3):
            d0, d_se, _ = _line(obs_n[use], obs_y[use], obs_k[use])
            res = _series_residuals(obs_n, obs_y, obs_k, d0, use)
            new = np.abs(res) <= TOL_FRAC * abs(d0)
            if (new == use).all() or not _enough(obs_n, obs_k, new):
                break
            use = new
        if glo <= abs(d0) <= ghi:
            d = d0
    if d is None:
        use = np.zeros(obs_y.size, dtype=bool)
    n_s = int(s_in.sum())
    depth_in = np.zeros(k, dtype=bool)
    depth_in[np.flatnonzero(s_in)] = use[:n_s]
    riser_in = use[n_s:n_s + len(r)]
    back_in = np.zeros(k, dtype=bool)
    back_in[np.flatnonzero(b_in)] = use[n_s + len(r):]
    cue = "+".join(name for name, on in (("nosing", depth_in.any()), ("riser", riser_in.any()),
                                         ("back", back_in.any())) if on) or "none"
    n_out = np.where(h_in, n, -1)
    return LatticeFit(h_m=abs(h), d_m=None if d is None else abs(d), h_se_m=h_se,
                      d_se_m=d_se if d is not None else None, n=n_out, height_inlier=h_in,
                      depth_inlier=depth_in, riser_n=r_n, riser_inlier=riser_in,
                      back_inlier=back_in,
                      rejected=tuple(sorted(rejected)), cue=cue)
