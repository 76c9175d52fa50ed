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
  centres). The going is then measured along the walkline through the tread centres:
  R |dphi / dn|, R their median distance from the axis (`walkline_radius_m`,
  `walkline_going_m`; of treads seen in part the centres, and so this walkline, lie
  outside the treads' centre line);
* **curved** from two treads: exactly two, consecutive (no landing between them), whose
  nosing lines (`edge_deg`) turn by at least CURVE_MIN_DEG: a winder's or a spiral's
  (footprints of two partly seen treads turn as much on a straight flight; their nosings
  do not). The going is the arc through their centres, c (a / 2) / sin(a / 2), c the
  chord between them and a the nosings' turn;
* **turning** (an L- or U-turn seen across its landing): two treads more than
  TURN_MIN_DEG apart in direction without a steady turn, or a tread that lies behind the
  tread below it along the ascent axis by more than BACK_FRAC of a going (the second flight
  of a U-turn runs back beside the first);
* **straight** otherwise (also with fewer than two directions: nothing says otherwise).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["FlightShape", "flight_shape", "TURN_MIN_DEG", "CURVE_MIN_DEG", "CURVE_FIT_DEG"]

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
    walkline_radius_m, walkline_going_m: the walkline through the tread centres (its radius
    about the flight's axis) and the going along it per step, m; None unless curved.
    why: the evidence, in words.
    """

    kind: str
    turn_deg_per_step: float | None = None
    walkline_radius_m: float | None = None
    walkline_going_m: float | None = None
    why: str = ""

    def to_json_dict(self) -> dict:
        f = lambda v: None if v is None else float(v)  # noqa: E731
        return {"kind": self.kind, "turn_deg_per_step": f(self.turn_deg_per_step),
                "walkline_radius_m": f(self.walkline_radius_m),
                "walkline_going_m": f(self.walkline_going_m), "why": self.why}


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


def flight_shape(tread_xz: list[np.ndarray], centres_xz: np.ndarray, indices: np.ndarray,
                 going_m: float | None, whole: np.ndarray | None = None,
                 edge_deg: np.ndarray | None = None) -> FlightShape:
    """Classify the flight (module docstring).

    tread_xz: per tread, (M_k, 2) horizontal coordinates of its points (the corrected
    frame's x and z), m; centres_xz: (K, 2) the treads' centres, same axes; indices: (K,)
    their step indices (increasing along the flight); going_m: the straight fit's going
    (for the turn-back test), or None; whole: (K,) bool, the treads whose footprint is
    their own (False: cut by the image border, so shaped by it): only those have a
    direction (default: all); edge_deg: (K,) the direction (deg, mod 180, same axes) of
    each tread's nosing line, NaN where none was seen (default: none).
    """
    order = np.argsort(indices, kind="stable")
    n = np.asarray(indices, dtype=np.float64)[order]
    cen = np.asarray(centres_xz, dtype=np.float64)[order]
    whole = np.ones(len(order), dtype=bool) if whole is None else np.asarray(whole, dtype=bool)
    dirs = [_direction_deg(np.asarray(tread_xz[i])) if whole[i] else None for i in order]
    have = [i for i, d in enumerate(dirs) if d is not None]
    if going_m and len(n) >= 2:
        ds = np.diff(cen[:, 1]) / np.diff(n)
        if (ds < -BACK_FRAC * going_m).any() and (ds > BACK_FRAC * going_m).any():
            return FlightShape("turning", why="a tread lies behind the one below it: the "
                                              "flight turns back (a U-turn)")
    edges = (np.full(len(order), np.nan) if edge_deg is None
             else np.asarray(edge_deg, dtype=np.float64)[order])
    if len(n) == 2 and n[1] - n[0] == 1 and np.isfinite(edges).all():
        turn = float((edges[1] - edges[0] + 90.0) % 180.0 - 90.0)
        if abs(turn) >= CURVE_MIN_DEG:
            # two consecutive treads whose nosings turn: no landing between them, so a
            # winder's or a spiral's (too few treads to check a steady turn). The arc
            # through their centres turning by a: the chord c between them over
            # sin(a / 2) / (a / 2), radius c / (2 sin(a / 2))
            half = math.radians(abs(turn)) / 2.0
            chord = float(np.linalg.norm(cen[1] - cen[0]))
            return FlightShape(
                "curved", turn_deg_per_step=turn, walkline_radius_m=chord / (2 * math.sin(half)),
                walkline_going_m=chord * half / math.sin(half),
                why=f"two consecutive treads whose nosings turn by {abs(turn):.0f} deg")
    if len(have) < 2:
        return FlightShape("straight", why="fewer than two treads with a direction")
    raw = np.array([dirs[i] for i in have])
    # unwrapped step by step (a spiral turns by more than 90 deg over its flight)
    theta = np.concatenate([[0.0], np.cumsum((np.diff(raw) + 90.0) % 180.0 - 90.0)])
    nn = n[have]
    spread = float(theta.max() - theta.min())
    if len(have) >= 3 and np.ptp(nn) > 0:
        slope, icpt = np.polyfit(nn, theta, 1)
        resid = float(np.max(np.abs(theta - (icpt + slope * nn))))
        if abs(slope) >= CURVE_MIN_DEG and resid <= CURVE_FIT_DEG:
            # the axis: where the treads' lines (through their centres, along their
            # directions) meet: a partly seen radial tread keeps both
            axis = _meeting_point(cen[have], raw)
            if axis is not None:
                phi = np.unwrap(np.arctan2(cen[:, 1] - axis[1], cen[:, 0] - axis[0]))
                dphi = float(np.polyfit(n, phi, 1)[0])
            # the centres go round the axis as the treads turn (a straight flight's noisy
            # directions meet far off, and its centres hardly turn about that point)
            if axis is not None and abs(math.degrees(dphi) - slope) <= max(
                    CURVE_FIT_DEG, 0.25 * abs(slope)) and _radial(
                        raw, cen[have], axis) <= RADIAL_TOL_DEG:
                radius = float(np.median(np.linalg.norm(cen - axis, axis=1)))
                return FlightShape(
                    "curved", turn_deg_per_step=float(slope), walkline_radius_m=radius,
                    walkline_going_m=radius * abs(dphi),
                    why=f"a steady turn of {slope:.1f} deg per step (within {resid:.1f} deg)")
    if spread >= TURN_MIN_DEG:
        return FlightShape("turning", why=f"treads {spread:.0f} deg apart in direction")
    return FlightShape("straight", why=f"treads within {spread:.0f} deg in direction")
