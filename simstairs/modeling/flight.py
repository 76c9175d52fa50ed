"""The shape of the flight the treads form: straight, turning or curved.

The global fit (`lattice`) and the paper's Eq. 5 measure the going along one ascent axis,
which only a straight flight has. From the treads' footprints in the horizontal plane of
the corrected frame:

* each tread with an elongated footprint (major / minor extent >= ELONGATION_MIN) has a
  direction, its footprint's major axis (across the stair), as an angle theta_k modulo
  180 deg, unwrapped from tread to tread in step order;
* **curved** (a spiral, a helical flight): three or more treads with a direction, a steady
  turn per step (the least-squares slope of theta over the step indices) of at least
  CURVE_MIN_DEG, every tread within CURVE_FIT_DEG of that line, and the centres going
  round the axis (the least-squares meeting point of the treads' lines, each through its
  centre along its direction) at the same rate: their angles phi about it turn by dphi / dn
  within max(CURVE_FIT_DEG, a quarter) of the treads' turn, and every tread pointing at the
  axis within RADIAL_TOL_DEG (a narrow view's image border cuts straight treads ever more
  obliquely with range: a steady turn of their footprints, but not about their own
  centres). This test comes first: a spiral seen over more than half a turn has treads
  behind the ones below them too;
* **curved** from two treads: exactly two, consecutive (no landing between them), whose
  nosing lines (`edge_deg`) turn by at least CURVE_MIN_DEG: a winder's or a spiral's
  (footprints of two partly seen treads turn as much on a straight flight; their nosings
  do not). The axis starts where the chord c between their centres subtends the nosings'
  turn a, (c / 2) / tan(a / 2) off its middle, on either side;
* **turning** (an L- or U-turn seen across its landing): two treads more than
  TURN_MIN_DEG apart in direction without a steady turn, or a tread that lies behind the
  tread below it along the ascent axis by more than BACK_FRAC of a going (the second flight
  of a U-turn runs back beside the first; `straight_runs` splits such a flight into its
  straight pieces, which the model fits one by one);
* **straight** otherwise (also with fewer than two directions: nothing says otherwise).

The walkline of a curved flight. A spiral's treads are one tread turned about the axis by
alpha a step, so tread k's footprint turned back by -(n_k - n_0) alpha about the axis lies
on tread n_0's: the axis and alpha are refined (from the start above) to the least area
of the convex hull of all the footprints turned back (Nelder-Mead over the axis point and
alpha; the hull of turned footprints is the hull of their turned hull corners). Treads
seen in part (their inner ends hidden under the treads above, their outer ends cut by the
image) each add what they show to that one footprint. The walkline is the circle halfway
between its inner and outer ends (the 0.5th and 99.5th percentiles of its points' radii:
`walkline_radius_m`), the generator's definition, and the going along it is
R |alpha| (`walkline_going_m`, `turn_deg_per_step` = alpha).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["FlightShape", "flight_shape", "straight_runs", "TURN_MIN_DEG", "CURVE_MIN_DEG",
           "CURVE_FIT_DEG"]

TURN_MIN_DEG = 30.0    # treads this far apart in direction are not one straight flight
CURVE_MIN_DEG = 10.0   # a steady turn per step of at least this: a curved flight
CURVE_FIT_DEG = 6.0    # ... with every tread's direction within this of the steady turn
ELONGATION_MIN = 1.3   # a less elongated footprint has no direction
BACK_FRAC = 0.5        # a tread this many goings behind the one below: the flight turned back
RADIAL_TOL_DEG = 15.0  # a spiral's treads point at its axis: their directions this close


@dataclass(frozen=True)
class FlightShape:
    """Result of `flight_shape`.

    kind: "straight", "turning" or "curved". turn_deg_per_step: the steady turn per step
    (deg, signed: positive counter-clockwise seen from above), None unless curved.
    walkline_radius_m, walkline_going_m: the walkline halfway between the treads' inner and
    outer ends (its radius about the flight's axis) and the going along it per step, m;
    None unless curved (or not measured).
    turns_back: turning because a tread lies behind the one below it (a U-turn's second
    flight in view). flight_goings_m: then the going of each straight piece of the flight
    fitted on its own (`straight_runs`; None for a piece without one), in step order; None
    otherwise.
    why: the evidence, in words.
    """

    kind: str
    turn_deg_per_step: float | None = None
    walkline_radius_m: float | None = None
    walkline_going_m: float | None = None
    why: str = ""
    turns_back: bool = False
    flight_goings_m: tuple[float | None, ...] | None = None

    def to_json_dict(self) -> dict:
        f = lambda v: None if v is None else float(v)  # noqa: E731
        return {"kind": self.kind, "turn_deg_per_step": f(self.turn_deg_per_step),
                "walkline_radius_m": f(self.walkline_radius_m),
                "walkline_going_m": f(self.walkline_going_m), "why": self.why,
                "turns_back": self.turns_back,
                "flight_goings_m": (None if self.flight_goings_m is None
                                    else [f(v) for v in self.flight_goings_m])}


def straight_runs(forward_m: np.ndarray, indices: np.ndarray) -> list[tuple[np.ndarray, bool]]:
    """Pieces of straight flight among the treads: forward_m (K,) their centres along the
    ascent axis, m; indices (K,) their step indices. A piece is a run of treads with
    consecutive indices that all move forward, or all back, along the axis: it ends at a
    gap of the indices (a landing, a missed tread) and where the treads turn back (a
    U-turn's second flight). Returns (positions into the inputs in step order, True when
    the piece runs back) for the pieces of two or more treads."""
    order = np.argsort(indices, kind="stable")
    n = np.asarray(indices)[order]
    z = np.asarray(forward_m, dtype=np.float64)[order]
    out, start = [], 0
    for j in range(1, len(order) + 1):
        end = (j == len(order) or n[j] - n[j - 1] != 1
               or (j - start >= 2 and (z[j] - z[j - 1]) * (z[j - 1] - z[j - 2]) < 0))
        if end:
            if j - start >= 2:
                out.append((order[start:j], bool(z[j - 1] < z[start])))
            start = j
    return out


def _direction_deg(xz: np.ndarray) -> float | None:
    """Angle (deg, [0, 180)) of the major axis of a footprint (M, 2), None when it is not
    elongated (or has fewer than 3 points)."""
    if xz.shape[0] < 3:
        return None
    q = xz - xz.mean(axis=0)
    vals, vecs = np.linalg.eigh(q.T @ q)
    if vals[0] <= 0 or vals[1] < ELONGATION_MIN ** 2 * vals[0]:
        return None
    a = vecs[:, 1]
    return math.degrees(math.atan2(a[1], a[0])) % 180.0


def _meeting_point(points: np.ndarray, dirs_deg: np.ndarray) -> np.ndarray | None:
    """(2,) least-squares meeting point of the lines through points (K, 2) along directions
    dirs_deg (K,); None when they are (nearly) parallel."""
    t = np.radians(dirs_deg)
    d = np.stack([np.cos(t), np.sin(t)], axis=1)
    P = np.eye(2)[None] - d[:, :, None] * d[:, None, :]  # projections across each line
    A, b = P.sum(axis=0), np.einsum("kij,kj->i", P, points)
    if np.linalg.cond(A) > 1e6:
        return None
    return np.linalg.solve(A, b)


def _radial(dirs_deg: np.ndarray, centres: np.ndarray, axis: np.ndarray) -> float:
    """Largest angle (deg) between a tread's direction (mod 180) and the line from the
    axis point `axis` (2,) to the tread's centre (rows of centres (K, 2))."""
    v = centres - axis
    radial = np.degrees(np.arctan2(v[:, 1], v[:, 0])) % 180.0
    dev = np.abs((dirs_deg - radial + 90.0) % 180.0 - 90.0)
    return float(dev.max())


def _stacked(feet: list[np.ndarray], n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The footprints (K of (M_k, 2)) as one (M, 2) array and each point's steps from the
    first tread, n_k - n_0 (M,)."""
    return (np.concatenate(feet),
            np.concatenate([np.full(len(xz), k - n[0]) for k, xz in zip(n, feet)]))


def _turned_back(pts: np.ndarray, steps: np.ndarray, axis: np.ndarray, turn_rad: float
                 ) -> np.ndarray:
    """(M, 2) points `pts` about `axis`, each turned back by its steps' turn,
    steps * turn_rad: one tread's footprint if axis and turn are a spiral's."""
    a = -turn_rad * steps
    c, s = np.cos(a), np.sin(a)
    q = pts - axis
    return np.stack([c * q[:, 0] - s * q[:, 1], s * q[:, 0] + c * q[:, 1]], axis=1)


def _aligned(feet: list[np.ndarray], n: np.ndarray, axis: np.ndarray, turn_rad: float
             ) -> tuple[np.ndarray, float, float]:
    """The axis (2,) and turn per step (rad) under which the footprints turned back
    (`_turned_back`) cover the least area (their convex hull's, m^2, returned third), from a
    start: a spiral's treads are one tread turned about the axis step by step, so every
    tread seen in part adds to the same footprint, and a wrong axis or turn fans them out."""
    from scipy.optimize import minimize
    from scipy.spatial import ConvexHull, QhullError

    def corners(xz: np.ndarray) -> np.ndarray:
        try:   # the hull of turned footprints is the hull of their turned hull corners
            return xz[ConvexHull(xz).vertices]
        except (QhullError, ValueError):
            return xz
    pts, steps = _stacked([corners(xz) for xz in feet], n)

    def area(p: np.ndarray) -> float:
        try:
            return ConvexHull(_turned_back(pts, steps, p[:2], p[2])).volume
        except (QhullError, ValueError):
            return math.inf

    start = np.array([axis[0], axis[1], turn_rad])
    res = minimize(area, start, method="Nelder-Mead",
                   options={"xatol": 1e-3, "fatol": 1e-7, "maxiter": 100})
    a0 = area(start)
    if not np.isfinite(res.fun) or res.fun > a0:
        return np.asarray(axis, dtype=np.float64), turn_rad, a0
    return res.x[:2], float(res.x[2]), float(res.fun)


def flight_shape(tread_xz: list[np.ndarray], centres_xz: np.ndarray, indices: np.ndarray,
                 going_m: float | None, whole: np.ndarray | None = None,
                 edge_deg: np.ndarray | None = None, walkline: bool = True) -> FlightShape:
    """Classify the flight (module docstring).

    tread_xz: per tread, (M_k, 2) horizontal coordinates of its points (the corrected
    frame's x and z), m; centres_xz: (K, 2) the treads' centres, same axes; indices: (K,)
    their step indices (increasing along the flight); going_m: the straight fit's going
    (for the turn-back test), or None; whole: (K,) bool, the treads whose footprint is
    their own (False: cut by the image border, so shaped by it): only those have a
    direction (default: all); edge_deg: (K,) the direction (deg, mod 180, same axes) of
    each tread's nosing line, NaN where none was seen (default: none); walkline: False
    leaves a curved flight's walkline unmeasured (its radius, going and refined turn None;
    the kind alone is asked for).
    """
    order = np.argsort(indices, kind="stable")
    n = np.asarray(indices, dtype=np.float64)[order]
    cen = np.asarray(centres_xz, dtype=np.float64)[order]
    whole = np.ones(len(order), dtype=bool) if whole is None else np.asarray(whole, dtype=bool)
    dirs = [_direction_deg(np.asarray(tread_xz[i])) if whole[i] else None for i in order]
    have = [i for i, d in enumerate(dirs) if d is not None]
    edges = (np.full(len(order), np.nan) if edge_deg is None
             else np.asarray(edge_deg, dtype=np.float64)[order])
    if len(n) == 2 and n[1] - n[0] == 1 and np.isfinite(edges).all():
        turn = float((edges[1] - edges[0] + 90.0) % 180.0 - 90.0)
        if abs(turn) >= CURVE_MIN_DEG:
            # two consecutive treads whose nosings turn: no landing between them, so a
            # winder's or a spiral's (too few treads to check a steady turn). The axis
            # starts where the chord between their centres subtends the turn, on either
            # side of it (the better aligned one is kept)
            v = cen[1] - cen[0]
            chord = float(np.linalg.norm(v))
            if chord > 0:
                left = np.array([-v[1], v[0]]) / chord
                off = 0.5 * chord / math.tan(math.radians(abs(turn)) / 2.0)
                mid = 0.5 * (cen[0] + cen[1])
                return _walkline(tread_xz, order, n, [mid + off * left, mid - off * left],
                                 math.radians(turn), f"two consecutive treads whose nosings "
                                 f"turn by {abs(turn):.0f} deg", walkline)
    curved = _curved(tread_xz, order, n, cen, dirs, have, walkline)
    if curved is not None:   # first: a spiral seen over more than half a turn goes back too
        return curved
    if going_m and len(n) >= 2:
        ds = np.diff(cen[:, 1]) / np.diff(n)
        if (ds < -BACK_FRAC * going_m).any() and (ds > BACK_FRAC * going_m).any():
            return FlightShape("turning", turns_back=True,
                               why="a tread lies behind the one below it: the flight turns "
                                   "back (a U-turn)")
    if len(have) < 2:
        return FlightShape("straight", why="fewer than two treads with a direction")
    raw = np.array([dirs[i] for i in have])
    theta = np.concatenate([[0.0], np.cumsum((np.diff(raw) + 90.0) % 180.0 - 90.0)])
    spread = float(theta.max() - theta.min())
    if spread >= TURN_MIN_DEG:
        return FlightShape("turning", why=f"treads {spread:.0f} deg apart in direction")
    return FlightShape("straight", why=f"treads within {spread:.0f} deg in direction")


def _curved(tread_xz, order, n, cen, dirs, have, walkline: bool) -> FlightShape | None:
    """The curved shape of 3+ treads with a direction (module docstring), or None."""
    if len(have) < 3 or np.ptp(n[have]) == 0:
        return None
    raw = np.array([dirs[i] for i in have])
    # unwrapped step by step (a spiral turns by more than 90 deg over its flight)
    theta = np.concatenate([[0.0], np.cumsum((np.diff(raw) + 90.0) % 180.0 - 90.0)])
    slope, icpt = np.polyfit(n[have], theta, 1)
    resid = float(np.max(np.abs(theta - (icpt + slope * n[have]))))
    if abs(slope) < CURVE_MIN_DEG or resid > CURVE_FIT_DEG:
        return None
    # the axis: where the treads' lines (through their centres, along their directions)
    # meet: a partly seen radial tread keeps both
    axis = _meeting_point(cen[have], raw)
    if axis is None:
        return None
    # the centres go round the axis as the treads turn (a straight flight's noisy directions
    # meet far off, and its centres hardly turn about that point)
    phi = np.unwrap(np.arctan2(cen[:, 1] - axis[1], cen[:, 0] - axis[0]))
    dphi = float(np.polyfit(n, phi, 1)[0])
    if abs(math.degrees(dphi) - slope) > max(CURVE_FIT_DEG, 0.25 * abs(slope)) or _radial(
            raw, cen[have], axis) > RADIAL_TOL_DEG:
        return None
    return _walkline(tread_xz, order, n, [axis], math.radians(slope),
                     f"a steady turn of {slope:.1f} deg per step (within {resid:.1f} deg)",
                     walkline)


def _walkline(tread_xz, order, n, axes: list[np.ndarray], turn_rad: float, why: str,
              measure: bool = True) -> FlightShape:
    """The curved shape from start axes and a start turn per step: the best aligned
    (`_aligned`), and the walkline halfway between the treads' inner and outer ends (not
    measured unless `measure`)."""
    if not measure:
        return FlightShape("curved", why=why)
    feet = [np.asarray(tread_xz[i], dtype=np.float64) for i in order]
    axis, turn, _ = min((_aligned(feet, n, a, turn_rad) for a in axes), key=lambda t: t[2])
    r = np.linalg.norm(_turned_back(*_stacked(feet, n), axis, turn), axis=1)
    radius = 0.5 * float(np.percentile(r, 0.5) + np.percentile(r, 99.5))
    return FlightShape("curved", turn_deg_per_step=math.degrees(turn), walkline_radius_m=radius,
                       walkline_going_m=radius * abs(turn), why=why)
