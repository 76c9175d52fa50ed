"""Stair geometry: oriented boxes, each tagged with semantic class, step index and material.

Semantic classes (docs/design.md §3): 0 other (walls, rails, clutter), 1 floor/landing,
2 tread, 3 riser, 4 side (stringer / tread edge faces). A box's top face (its local +z face) carries
`cls_top`, its other five faces `cls_sides`: a tread slab's top is class 2 and its nosing
and side faces are class 4.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .layout import Z, StepLayout, stair_layout
from .spec import StairSpec

OTHER, FLOOR, TREAD, RISER, SIDE = 0, 1, 2, 3, 4
CLASS_NAMES = ("other", "floor", "tread", "riser", "side")


@dataclass(frozen=True)
class Box:
    """An oriented box in the world frame.

    center: (3,) metres; R: (3, 3) rotation, columns = box axes in world; half: (3,) half
    extents along those axes, metres.
    """

    name: str
    cls_top: int
    cls_sides: int
    step: int
    material: str
    center: np.ndarray
    R: np.ndarray
    half: np.ndarray

    @property
    def cls(self) -> int:
        """The class a box is known by (its top face's)."""
        return self.cls_top

    def face_classes(self) -> np.ndarray:
        """(6,) class per face, order +x, -x, +y, -y, +z, -z (box axes)."""
        return np.array([self.cls_sides] * 4 + [self.cls_top, self.cls_sides], dtype=np.uint8)


@dataclass(frozen=True)
class StairGeometry:
    """All boxes of a scene in the world frame, plus the stair's pose.

    T_world_stair: (4, 4) pose of the stair frame (first riser foot at origin, +x ascent).
    """

    spec: StairSpec
    boxes: tuple[Box, ...]
    T_world_stair: np.ndarray


def stair_pose(spec: StairSpec) -> np.ndarray:
    """(4, 4) T_world_stair from the spec's yaw and offset."""
    c, s = math.cos(spec.yaw_rad), math.sin(spec.yaw_rad)
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    T[:2, 3] = spec.offset_xy_m
    return T


def _axes(u: np.ndarray) -> np.ndarray:
    u = u / np.linalg.norm(u)
    return np.stack([u, np.cross(Z, u), Z], axis=1)


def _pitched(u: np.ndarray, angle: float) -> np.ndarray:
    """Axes with the along-axis u tilted up by `angle` about the lateral axis."""
    c, s = math.cos(angle), math.sin(angle)
    return np.stack([c * u + s * Z, np.cross(Z, u), -s * u + c * Z], axis=1)


class _Builder:
    def __init__(self) -> None:
        self.boxes: list[Box] = []

    def add(self, kind: str, cls_top: int, cls_sides: int, step: int, material: str,
            center, R, half) -> None:
        name = f"{kind}_s{step:02d}_{len(self.boxes):03d}"
        self.boxes.append(Box(name, cls_top, cls_sides, step, material, np.asarray(center, float),
                              np.asarray(R, float), np.asarray(half, float)))

    def span(self, kind, cls_top, cls_sides, step, material, st: StepLayout, s_lo, s_hi,
             z_lo, z_hi, y_lo, y_hi, R=None) -> None:
        """Axis-aligned box in a step's (s along u, y along v, z) coordinates."""
        c = (st.origin + 0.5 * (s_lo + s_hi) * st.u + 0.5 * (y_lo + y_hi) * st.v)
        c[2] = 0.5 * (z_lo + z_hi)
        half = [0.5 * (s_hi - s_lo), 0.5 * (y_hi - y_lo), 0.5 * (z_hi - z_lo)]
        self.add(kind, cls_top, cls_sides, step, material, c, _axes(st.u) if R is None else R, half)


def build_geometry(spec: StairSpec) -> StairGeometry:
    """Boxes of the staircase, its floor, walls, stringers, handrails and clutter (world frame)."""
    layout = stair_layout(spec)
    b = _Builder()
    T = spec.tread_thickness_m
    tr = spec.riser_thickness_m
    hw = 0.5 * spec.width_m
    for st in layout:
        k = st.k
        if st.is_landing:
            slab = max(T, 0.10)
            y0, y1 = st.y_offset - 0.5 * st.width, st.y_offset + 0.5 * st.width
            b.span("landing", FLOOR, OTHER, 0, spec.landing_material, st, st.s0, st.s1,
                   st.z_top - slab, st.z_top, y0, y1)
            if st.z_top - slab > 1e-3 and spec.kind != "spiral":
                # support under the slab, set back behind the riser (a spiral's landing is
                # held by the column: a support would stand over the treads below it)
                b.span("support", OTHER, OTHER, 0, spec.landing_material, st, tr + 0.02, st.s1,
                       0.0, st.z_top - slab, y0, y1)
        else:
            # tread slab: extends under the next riser board so no gap shows
            s_hi = st.s1 + (0.0 if spec.open_risers else tr)
            R = st.top_frame()
            pivot = st.top_center()
            w = spec.nosing_wear_m
            if w > 0.0:
                _worn_nosing(b, spec, k, R, pivot - 0.5 * (st.s1 - st.s0) * R[:, 0], w, T, hw)
            s_lo = st.s0 + w  # a worn tread's slab starts behind its rounded front edge
            along = 0.5 * (s_hi + s_lo) - 0.5 * (st.s0 + st.s1)
            center = pivot + along * R[:, 0] - 0.5 * T * R[:, 2]
            b.add("tread", TREAD, SIDE, k, spec.tread_material, center, R,
                  [0.5 * (s_hi - s_lo), hw, 0.5 * T])
        if not spec.open_risers:
            # riser board: face at s = 0, from inside the slab below to inside the slab above
            below = 0.0 if k == 1 else T * 0.5
            slab_above = max(T, 0.10) if st.is_landing else T
            b.span("riser", RISER, RISER, k, spec.riser_material, st, 0.0, tr,
                   st.z_below - below - (0.01 if k == 1 else 0.0), st.z_top - 0.5 * slab_above,
                   -hw, hw)
    _floor(b, spec, layout)
    if spec.kind == "spiral":
        # the column inside the treads' inner ends (a square post its corners just inside)
        side = 1.0 if spec.turn == "left" else -1.0
        half = 0.7 * spec.spiral_inner_radius_m
        height = spec.total_rise_m + spec.wall_height_m
        b.add("column", OTHER, OTHER, 0, spec.wall_material,
              [0.0, side * spec.walkline_radius_m, 0.5 * height], np.eye(3), [half, half, 0.5 * height])
    else:
        _walls_stringers_rails(b, spec, layout)
    for i, c in enumerate(spec.clutter):
        yaw = c.yaw_rad
        R = np.array([[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]])
        b.add("clutter", OTHER, OTHER, 0, c.material, [c.x_m, c.y_m, 0.5 * c.size_z_m], R,
              [0.5 * c.size_x_m, 0.5 * c.size_y_m, 0.5 * c.size_z_m])
    T_ws = stair_pose(spec)
    Rw, tw = T_ws[:3, :3], T_ws[:3, 3]
    boxes = tuple(Box(x.name, x.cls_top, x.cls_sides, x.step, x.material, Rw @ x.center + tw,
                      Rw @ x.R, x.half) for x in b.boxes)
    return StairGeometry(spec=spec, boxes=boxes, T_world_stair=T_ws)


WEAR_SEGMENTS = 3  # boxes that step down a worn nosing's quarter round


def _worn_nosing(b: _Builder, spec: StairSpec, k: int, R: np.ndarray, front: np.ndarray,
                 w: float, T: float, hw: float) -> None:
    """The rounded front `w` (m) of tread k's top as WEAR_SEGMENTS boxes in the tread's
    frame R (columns: along, across, up; `front`: the top's front edge, centred across):
    the quarter circle of radius w about (w, -w) from that edge, each box's top on it at
    its middle, its bottom the slab's (thickness T); boxes, so MJCF, meshes and per-face
    labels treat them as they treat the slab."""
    for i in range(WEAR_SEGMENTS):
        a0, a1 = w * i / WEAR_SEGMENTS, w * (i + 1) / WEAR_SEGMENTS
        mid = 0.5 * (a0 + a1)
        top = -w + math.sqrt(max(w * w - (w - mid) ** 2, 0.0))
        centre = front + mid * R[:, 0] + 0.5 * (top - T) * R[:, 2]
        b.add("nosing", TREAD, SIDE, k, spec.tread_material, centre, R,
              [0.5 * (a1 - a0), hw, 0.5 * (top + T)])


def _floor(b: _Builder, spec: StairSpec, layout: list[StepLayout]) -> None:
    pts = np.concatenate([st.top_corners()[:, :2] for st in layout], axis=0)
    lo, hi = pts.min(0) - 0.5 * spec.floor_extent_m, pts.max(0) + 0.5 * spec.floor_extent_m
    lo = np.minimum(lo, -0.5 * spec.floor_extent_m)
    c = np.array([0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), -0.05])
    b.add("floor", FLOOR, OTHER, 0, spec.floor_material, c, np.eye(3),
          [0.5 * (hi[0] - lo[0]), 0.5 * (hi[1] - lo[1]), 0.05])


def _flights(layout: list[StepLayout]) -> list[list[StepLayout]]:
    out: dict[int, list[StepLayout]] = {}
    for st in layout:
        out.setdefault(st.flight, []).append(st)
    return list(out.values())


def _walls_stringers_rails(b: _Builder, spec: StairSpec, layout: list[StepLayout]) -> None:
    hw = 0.5 * spec.width_m
    sw = spec.stringer_width_m if spec.stringers else 0.0
    wall_t = 0.10
    sides = {"none": (), "left": (1,), "right": (-1,), "both": (1, -1)}
    # a U-turn's flights face each other across the gap: walls and rails on the outer sides
    inner = (1 if spec.turn == "left" else -1) if spec.kind == "u_turn" else 0
    for fl in _flights(layout):
        first, last = fl[0], fl[-1]
        u = first.u
        # span of the flight along its own axis, measured from the first riser face
        s_start = first.s0
        s_end = float(np.dot(last.origin - first.origin, u)) + last.s1
        z_top = max(st.z_top for st in fl)
        for side in (x for x in sides[spec.side_walls] if x != inner):
            y = side * (hw + sw + 0.5 * wall_t)
            b.span("wall", OTHER, OTHER, 0, spec.wall_material, first, s_start, s_end, 0.0,
                   z_top + spec.wall_height_m, y - 0.5 * wall_t, y + 0.5 * wall_t)
        treads = [st for st in fl if not st.is_landing]
        if not treads:
            continue
        # nosing line of this flight: from the first nosing (below) to the last nosing (top)
        p0 = first.origin + first.s0 * u
        p0[2] = first.z_below
        top = treads[-1]
        p1 = top.origin + top.s1 * u
        p1[2] = top.z_top
        run = float(np.dot(p1 - p0, u))
        alpha = math.atan2(p1[2] - p0[2], run)
        R = _pitched(u, alpha)
        length = math.hypot(run, p1[2] - p0[2])
        mid = 0.5 * (p0 + p1)
        if spec.stringers:
            d = spec.stringer_depth_m
            for side in (1, -1):
                # top edge 3 cm above the nosing line, so the stringer shows beside the treads
                c = mid + side * (hw + 0.5 * sw) * first.v + (0.03 - 0.5 * d) * R[:, 2]
                b.add("stringer", SIDE, SIDE, 0, spec.stringer_material, c, R,
                      [0.5 * length + 0.1, 0.5 * sw, 0.5 * d])
        for side in (x for x in sides[spec.handrail] if x != inner):
            y = side * (hw - 0.05)
            h = spec.handrail_height_m
            c = mid + y * first.v + h * Z
            b.add("rail", OTHER, OTHER, 0, spec.rail_material, c, R, [0.5 * length, 0.02, 0.02])
            for st in (treads[0], treads[-1]):
                base = st.top_center() + (y - 0.0) * st.v
                b.add("post", OTHER, OTHER, 0, spec.rail_material,
                      base + 0.5 * h * Z, _axes(u), [0.02, 0.02, 0.5 * h])
