"""Analytic layout of a staircase: where each step's riser and top surface are, in the stair frame.

Geometry (boxes) and ground truth (planes, rectangles, centres) are both computed from this
layout, which is pure arithmetic on the spec, so the truth is exact by construction and is
never read back from a mesh.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .spec import StairSpec

Z = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class StepLayout:
    """Rise k and the surface on top of it, in the stair frame (metres).

    `origin`: (3,) the foot of riser k's face, centred across the width, at height z_below;
    `u`: (3,) unit horizontal ascent direction of this step; `v` = z x u (to the left);
    the top surface spans s in [s0, s1] along u and y_offset +- width/2 along v at height
    z_top (at its centre; a slope tilts it about v). Only a U-turn's half landing has a
    y_offset (it spans both flights); its riser spans the flight below, +- the stair's
    width / 2 about the origin, like every riser.
    """

    k: int
    is_landing: bool
    origin: np.ndarray
    u: np.ndarray
    v: np.ndarray
    z_below: float
    z_top: float
    s0: float
    s1: float
    width: float
    slope_rad: float
    going_m: float  # nosing-to-nosing distance to the next step (landing: its depth)
    flight: int
    y_offset: float = 0.0

    @property
    def rise_m(self) -> float:
        return self.z_top - self.z_below

    def top_frame(self) -> np.ndarray:
        """(3, 3) columns a (along, tilted), b (= v), c (surface normal) of the top surface."""
        c, s = np.cos(self.slope_rad), np.sin(self.slope_rad)
        a = c * self.u + s * Z
        n = -s * self.u + c * Z
        return np.stack([a, self.v, n], axis=1)

    def top_center(self) -> np.ndarray:
        """(3,) centre of the top-surface rectangle (the slope pivots about it)."""
        sc = 0.5 * (self.s0 + self.s1)
        return self.origin + sc * self.u + self.y_offset * self.v + (self.z_top - self.z_below) * Z

    def top_corners(self) -> np.ndarray:
        """(4, 3) corners: front-right, front-left, back-left, back-right (front = nosing edge)."""
        R = self.top_frame()
        half_len = 0.5 * (self.s1 - self.s0)
        hw = 0.5 * self.width
        local = np.array([[-half_len, -hw], [-half_len, hw], [half_len, hw], [half_len, -hw]])
        return self.top_center() + local[:, :1] * R[:, 0] + local[:, 1:] * R[:, 1]


def _left(u: np.ndarray) -> np.ndarray:
    return np.cross(Z, u)


X = np.array([1.0, 0.0, 0.0])


def _fanned(pivot: np.ndarray, u0: np.ndarray, v0: np.ndarray, side: float, r: float,
            theta: float, a: float) -> tuple[np.ndarray, np.ndarray, float]:
    """A tread fanned about `pivot` (a spiral's axis, a winder corner's inner point):
    (its direction u (3,), its centre (3,) on the walkline of radius r, its length 2 r tan(a / 2)
    along u), theta rad from the start direction u0 towards `side` of it (v0 = left of u0)."""
    u = math.cos(theta) * u0 + side * math.sin(theta) * v0
    u[2] = 0.0  # horizontal (no -0.0 from the sum)
    centre = pivot + r * (math.sin(theta) * u0 - side * math.cos(theta) * v0)
    return u, centre, 2.0 * r * math.tan(0.5 * a)


def _spiral_layout(spec: StairSpec) -> list[StepLayout]:
    """A spiral: each tread a rectangle centred on the walkline (radius r = inner radius +
    width / 2 about the column's axis), its long side radial, its short side 2 r tan(a / 2)
    along the walkline's tangent (a the step's turn, its going / r), so consecutive treads
    meet on the walkline, overlap in plan nearer the axis and part beyond it. Tread 1's
    front edge is centred on the origin facing +x; the axis stands at y = +r (turn left,
    counter-clockwise seen from above) or -r (right). The going is the walkline's arc r a."""
    side = 1.0 if spec.turn == "left" else -1.0
    r = spec.walkline_radius_m
    axis = np.array([0.0, side * r, 0.0])
    steps: list[StepLayout] = []
    z, phi = 0.0, 0.0
    for k in range(1, spec.num_steps + 1):
        rise = spec.rises_m[k - 1]
        landing = k == spec.num_steps
        a = spec.spiral_turns_rad()[k - 1]
        # the tread's centre angle phi + a / 2
        u, centre, length = _fanned(axis, X, _left(X), side, r, phi + 0.5 * a, a)
        depth = spec.top_landing_depth_m if landing else length
        origin = centre - 0.5 * length * u
        origin[2] = z
        steps.append(StepLayout(
            k=k, is_landing=landing, origin=origin, u=u, v=_left(u), z_below=z,
            z_top=z + rise, s0=-spec.nosing_m, s1=depth, width=spec.width_m,
            slope_rad=0.0 if landing else spec.tread_slopes_rad[k - 1],
            going_m=depth if landing else spec.goings_m[k - 1], flight=0))
        z += rise
        phi += a
    return steps


def _winder_layout(spec: StairSpec) -> list[StepLayout]:
    """An L-turn whose corner is `winder_count` winders: flight 1 along +x up to the rise
    before mid_landing_after, then K rectangles fanned about the corner's inner point by
    90 / K deg each, centred on the walkline half the width from that point (as a spiral's
    about its axis, going (width / 2) x 90 / K deg), then flight 2 at 90 deg to the turn's
    side, and the top landing."""
    side = 1.0 if spec.turn == "left" else -1.0
    r = spec.walkline_radius_m
    a = 0.5 * math.pi / spec.winder_count
    u0 = np.array([1.0, 0.0, 0.0])
    v0 = _left(u0)
    steps: list[StepLayout] = []
    origin, u, z = np.zeros(3), u0.copy(), 0.0
    pivot = None
    for k in range(1, spec.num_steps + 1):
        rise = spec.rises_m[k - 1]
        landing = k == spec.num_steps
        slope = 0.0 if landing else spec.tread_slopes_rad[k - 1]
        if spec.is_winder(k):
            if pivot is None:  # the corner's inner point, beside the first winder's nosing
                pivot = origin + side * r * v0
            j = k - spec.mid_landing_after
            tu, centre, length = _fanned(pivot, u0, v0, side, r, (j + 0.5) * a, a)
            o = centre - 0.5 * length * tu
            o[2] = z
            steps.append(StepLayout(
                k=k, is_landing=False, origin=o, u=tu, v=_left(tu), z_below=z, z_top=z + rise,
                s0=-spec.nosing_m, s1=length, width=spec.width_m, slope_rad=slope,
                going_m=r * a, flight=1))
            z += rise
            if j == spec.winder_count - 1:  # flight 2 leaves the corner at 90 deg
                u = side * v0
                origin = pivot + r * u0
                origin[2] = z
            continue
        depth = spec.top_landing_depth_m if landing else spec.goings_m[k - 1]
        steps.append(StepLayout(
            k=k, is_landing=landing, origin=origin.copy(), u=u.copy(), v=_left(u), z_below=z,
            z_top=z + rise, s0=-spec.nosing_m, s1=depth, width=spec.width_m, slope_rad=slope,
            going_m=depth, flight=0 if pivot is None else 2))
        z += rise
        origin = origin + depth * u
        origin[2] = z
    return steps


def stair_layout(spec: StairSpec) -> list[StepLayout]:
    """Per-rise layout of `spec` in the stair frame; one `StepLayout` per rise k = 1..num_steps."""
    if spec.kind == "spiral":
        return _spiral_layout(spec)
    if spec.kind == "winder":
        return _winder_layout(spec)
    steps: list[StepLayout] = []
    origin = np.zeros(3)
    u = np.array([1.0, 0.0, 0.0])
    z = 0.0
    flight = 0
    for k in range(1, spec.num_steps + 1):
        rise = spec.rises_m[k - 1]
        v = _left(u)
        landing = spec.is_landing(k)
        if k == spec.num_steps:
            depth = spec.top_landing_depth_m
        elif landing and spec.kind == "l_turn":
            depth = spec.width_m
        elif landing:
            depth = spec.mid_landing_depth_m
        else:
            depth = spec.goings_m[k - 1]
        slope = 0.0 if landing else spec.tread_slopes_rad[k - 1]
        half_landing = landing and spec.kind == "u_turn" and k < spec.num_steps
        side = 1.0 if spec.turn == "left" else -1.0
        shift = spec.width_m + spec.flight_gap_m  # centre line to centre line of the flights
        steps.append(StepLayout(
            k=k, is_landing=landing, origin=origin.copy(), u=u.copy(), v=v, z_below=z,
            z_top=z + rise, s0=-spec.nosing_m, s1=depth,
            width=spec.width_m + (shift if half_landing else 0.0), slope_rad=slope,
            going_m=depth, flight=flight, y_offset=0.5 * side * shift if half_landing else 0.0))
        z += rise
        if half_landing:
            # the next flight leaves the half landing beside the one below, going back
            origin = origin + side * shift * v
            origin[2] = z
            u = -u
            flight += 1
        elif landing and spec.kind == "l_turn" and k < spec.num_steps:
            # the next flight leaves the square landing from its side, turning 90 deg
            centre = origin + 0.5 * spec.width_m * u
            u = v if spec.turn == "left" else -v
            origin = centre + 0.5 * spec.width_m * u
            origin[2] = z
            flight += 1
        else:
            origin = origin + depth * u
            origin[2] = z
            if landing:
                flight += 1
    return steps
