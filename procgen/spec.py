"""Staircase specification: every parameter of one staircase, and its sampling.

A `StairSpec` fully determines the geometry and the ground truth; `sample_spec` draws one
from `StairRanges` with an explicit `numpy.random.Generator` (never global random state).

Step numbering (used by geometry and truth): rises are numbered k = 1..num_steps from the
floor upwards. Rise k lifts the walking surface from z_{k-1} to z_k (z_0 = 0, the floor).
The surface on top of rise k is tread k, except where a landing sits there: the last rise
always ends at the top landing, and for the landing kinds rise `mid_landing_after` ends at
the mid landing. So a stair of n rises and no mid landing has n - 1 treads.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

KINDS = ("straight", "straight_landing", "l_turn", "u_turn", "spiral", "winder")
SIDES = ("none", "left", "right", "both")
TREAD_STYLES = ("slab", "metal_sheet")
MATERIALS = ("concrete", "wood", "carpet", "tile", "painted", "metal", "stone", "plaster")


SPIRAL_MAX_TURN_DEG = 45.0  # a spiral's treads are rectangles about their centre line


class SpecError(ValueError):
    """An impossible or malformed staircase specification (names the field and the value)."""


@dataclass(frozen=True)
class ClutterBox:
    """A box on the floor, in the stair frame (metres, radians)."""

    x_m: float
    y_m: float
    size_x_m: float
    size_y_m: float
    size_z_m: float
    yaw_rad: float
    material: str = "painted"


@dataclass(frozen=True)
class StairSpec:
    """One staircase. Lengths in metres, angles in radians; stair frame: first riser foot at the
    origin, ascending along +x, width centred on y = 0, z up.

    Per-step arrays have one entry per rise (length `num_steps`): `rises_m[k-1]` is rise k,
    `goings_m[k-1]` the going of tread k (nosing edge of tread k to nosing edge of the next
    step; unused where rise k ends at a landing), `tread_slopes_rad[k-1]` the tilt of tread k
    about the lateral axis (positive: the back of the tread is higher).
    """

    kind: str
    num_steps: int
    rise_m: float
    going_m: float
    width_m: float
    nosing_m: float
    tread_thickness_m: float
    rises_m: tuple[float, ...]
    goings_m: tuple[float, ...]
    tread_slopes_rad: tuple[float, ...]
    open_risers: bool = False
    tread_style: str = "slab"
    #: radius (m) of the worn, rounded front edge of every tread's top (0: a square
    #: nosing); the truth keeps the unworn edge (the going is nosing to nosing of the
    #: unworn treads)
    nosing_wear_m: float = 0.0
    riser_thickness_m: float = 0.02
    top_landing_depth_m: float = 1.2
    mid_landing_after: int = 0
    mid_landing_depth_m: float = 0.0
    turn: str = "left"
    #: u_turn: the lateral gap (m) between the two flights (0: they share a wall line)
    flight_gap_m: float = 0.0
    #: spiral: radius (m) of the treads' inner ends about the column's axis; the treads run
    #: out to it + width_m, and the going is measured along the walkline, the circle
    #: through the treads' centres (radius `walkline_radius_m`)
    spiral_inner_radius_m: float = 0.0
    #: winder: an L-turn whose corner is this many tapered treads (winders) instead of a
    #: landing, fanned about the corner's inner point; the first is rise mid_landing_after
    winder_count: int = 0
    side_walls: str = "none"
    wall_height_m: float = 1.0
    stringers: bool = False
    stringer_width_m: float = 0.05
    stringer_depth_m: float = 0.25
    handrail: str = "none"
    handrail_height_m: float = 0.9
    floor_extent_m: float = 8.0
    clutter: tuple[ClutterBox, ...] = ()
    tread_material: str = "wood"
    riser_material: str = "painted"
    landing_material: str = "concrete"
    floor_material: str = "concrete"
    wall_material: str = "plaster"
    stringer_material: str = "painted"
    rail_material: str = "metal"
    yaw_rad: float = 0.0
    offset_xy_m: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        validate_spec(self)

    # -- derived layout -------------------------------------------------------------------------
    def is_landing(self, k: int) -> bool:
        """True if the surface on top of rise k (1-based) is a landing, not a tread."""
        return k == self.num_steps or (self.has_mid_landing and k == self.mid_landing_after)

    @property
    def has_mid_landing(self) -> bool:
        return self.kind in ("straight_landing", "l_turn", "u_turn")

    @property
    def tread_steps(self) -> tuple[int, ...]:
        """Step indices k whose top surface is a tread."""
        return tuple(k for k in range(1, self.num_steps + 1) if not self.is_landing(k))

    @property
    def total_rise_m(self) -> float:
        return float(sum(self.rises_m))

    @property
    def walkline_radius_m(self) -> float:
        """spiral: the walkline's radius, the treads' centre line (inner radius + width / 2);
        winder: the winders' walkline about the corner's inner point (width / 2)."""
        return self.spiral_inner_radius_m + 0.5 * self.width_m

    def is_winder(self, k: int) -> bool:
        """True if rise k (1-based) ends at a winder."""
        return (self.kind == "winder"
                and self.mid_landing_after <= k < self.mid_landing_after + self.winder_count)

    def spiral_turns_rad(self) -> tuple[float, ...]:
        """spiral: the turn (rad) of each step about the axis, its going over the walkline
        radius (one entry per rise)."""
        return tuple(g / self.walkline_radius_m for g in self.goings_m)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "clutter":
                v = [vars(c).copy() for c in v]
            elif isinstance(v, tuple):
                v = list(v)
            out[f.name] = v
        return out

    @staticmethod
    def from_dict(d: dict[str, Any]) -> StairSpec:
        known = {f.name for f in fields(StairSpec)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise SpecError(f"StairSpec: unknown field(s) {unknown}")
        kw = dict(d)
        for name in ("rises_m", "goings_m", "tread_slopes_rad", "offset_xy_m"):
            if name in kw:
                kw[name] = tuple(float(x) for x in kw[name])
        if "clutter" in kw:
            kw["clutter"] = tuple(ClutterBox(**c) for c in kw["clutter"])
        return StairSpec(**kw)


def _bad(name: str, value: Any, why: str) -> SpecError:
    return SpecError(f"StairSpec.{name} {why}, got {value!r}")


def validate_spec(s: StairSpec) -> None:
    """Reject an impossible spec with an error naming the field and the value."""
    for f in fields(s):
        v = getattr(s, f.name)
        vals = v if isinstance(v, tuple) and f.name != "clutter" else (v,)
        for x in vals:
            if isinstance(x, float) and not math.isfinite(x):
                raise _bad(f.name, v, "must be finite")
    if s.kind not in KINDS:
        raise _bad("kind", s.kind, f"must be one of {KINDS}")
    if not isinstance(s.num_steps, (int, np.integer)) or s.num_steps < 1:
        raise _bad("num_steps", s.num_steps, "must be an integer >= 1")
    if s.has_mid_landing:
        if s.num_steps < 3:
            raise _bad("num_steps", s.num_steps, f"must be >= 3 for kind {s.kind!r}")
        if not 1 <= s.mid_landing_after < s.num_steps:
            raise _bad("mid_landing_after", s.mid_landing_after, f"must be in [1, {s.num_steps - 1}]")
        if s.kind in ("straight_landing", "u_turn") and s.mid_landing_depth_m <= 0:
            raise _bad("mid_landing_depth_m", s.mid_landing_depth_m, "must be > 0")
    if s.flight_gap_m < 0:
        raise _bad("flight_gap_m", s.flight_gap_m, "must be >= 0")
    if s.kind == "spiral":
        if not s.spiral_inner_radius_m > 0:
            raise _bad("spiral_inner_radius_m", s.spiral_inner_radius_m,
                       "must be > 0 for kind 'spiral' (the column's room)")
        worst = max(s.goings_m) / s.walkline_radius_m
        if worst > math.radians(SPIRAL_MAX_TURN_DEG):
            raise _bad("goings_m", s.goings_m, f"turn a spiral by up to "
                       f"{math.degrees(worst):.1f} deg a step about a walkline of radius "
                       f"{s.walkline_radius_m:.3f} m; at most {SPIRAL_MAX_TURN_DEG} deg")
        for name in ("side_walls", "handrail"):
            if getattr(s, name) != "none":
                raise _bad(name, getattr(s, name), "must be 'none' for kind 'spiral'")
        if s.stringers or s.clutter:
            raise _bad("stringers" if s.stringers else "clutter",
                       s.stringers if s.stringers else len(s.clutter),
                       "are not built for kind 'spiral' (False / none)")
    elif s.spiral_inner_radius_m != 0:
        raise _bad("spiral_inner_radius_m", s.spiral_inner_radius_m,
                   f"must be 0 unless kind is 'spiral' (kind {s.kind!r})")
    if s.kind == "winder":
        if not isinstance(s.winder_count, (int, np.integer)) or not 2 <= s.winder_count <= 6:
            raise _bad("winder_count", s.winder_count, "must be an integer in [2, 6] for kind "
                       "'winder'")
        if not 1 <= s.mid_landing_after <= s.num_steps - s.winder_count - 1:
            raise _bad("mid_landing_after", s.mid_landing_after,
                       f"(the first winder) must be in [1, {s.num_steps - s.winder_count - 1}] "
                       f"for {s.winder_count} winders and num_steps={s.num_steps}")
        for name in ("side_walls", "handrail"):
            if getattr(s, name) != "none":
                raise _bad(name, getattr(s, name), "must be 'none' for kind 'winder'")
        if s.stringers:
            raise _bad("stringers", s.stringers, "are not built for kind 'winder' (False)")
    elif s.winder_count != 0:
        raise _bad("winder_count", s.winder_count,
                   f"must be 0 unless kind is 'winder' (kind {s.kind!r})")
    for name in ("rise_m", "going_m", "width_m", "tread_thickness_m", "top_landing_depth_m",
                 "riser_thickness_m", "wall_height_m", "stringer_width_m", "stringer_depth_m",
                 "handrail_height_m"):
        if getattr(s, name) <= 0:
            raise _bad(name, getattr(s, name), "must be > 0")
    if s.nosing_m < 0:
        raise _bad("nosing_m", s.nosing_m, "must be >= 0")
    if not (0.0 <= s.nosing_wear_m < s.tread_thickness_m) or s.nosing_wear_m >= 0.5 * s.going_m:
        raise _bad("nosing_wear_m", s.nosing_wear_m,
                   f"must be >= 0 and less than the tread's thickness ({s.tread_thickness_m}) "
                   f"and half the going ({s.going_m})")
    for name in ("rises_m", "goings_m", "tread_slopes_rad"):
        if len(getattr(s, name)) != s.num_steps:
            raise _bad(name, getattr(s, name), f"must have num_steps={s.num_steps} entries")
    for k, r in enumerate(s.rises_m, 1):
        if r <= 0:
            raise _bad("rises_m", s.rises_m, f"entry {k} must be > 0")
    for k in s.tread_steps:
        if s.is_winder(k):
            continue  # a winder's going is its walkline's (width / 2 x its turn)
        g = s.goings_m[k - 1]
        if g <= 0:
            raise _bad("goings_m", s.goings_m, f"entry {k} must be > 0")
        if s.nosing_m >= g:
            raise _bad("nosing_m", s.nosing_m, f"must be < the going of tread {k} ({g})")
        if abs(s.tread_slopes_rad[k - 1]) > math.radians(10):
            raise _bad("tread_slopes_rad", s.tread_slopes_rad, f"entry {k} exceeds 10 deg")
    if s.nosing_m >= s.going_m:
        raise _bad("nosing_m", s.nosing_m, f"must be < going_m ({s.going_m})")
    if s.turn not in ("left", "right"):
        raise _bad("turn", s.turn, "must be 'left' or 'right'")
    for name in ("side_walls", "handrail"):
        if getattr(s, name) not in SIDES:
            raise _bad(name, getattr(s, name), f"must be one of {SIDES}")
    if s.tread_style not in TREAD_STYLES:
        raise _bad("tread_style", s.tread_style, f"must be one of {TREAD_STYLES}")
    for name in ("tread_material", "riser_material", "landing_material", "floor_material",
                 "wall_material", "stringer_material", "rail_material"):
        if getattr(s, name) not in MATERIALS:
            raise _bad(name, getattr(s, name), f"must be one of {MATERIALS}")
    if len(s.offset_xy_m) != 2:
        raise _bad("offset_xy_m", s.offset_xy_m, "must have 2 entries")


# ---------------------------------------------------------------------------------------------
# Sampling
# ---------------------------------------------------------------------------------------------


@dataclass
class StairRanges:
    """Ranges a `StairSpec` is sampled from (structured-config schema; defaults = `default` preset).

    `[lo, hi]` pairs are sampled uniformly; integers inclusive. Probabilities in [0, 1].
    """

    num_steps: list[int] = field(default_factory=lambda: [2, 15])
    rise_m: list[float] = field(default_factory=lambda: [0.10, 0.22])
    going_m: list[float] = field(default_factory=lambda: [0.20, 0.40])
    width_m: list[float] = field(default_factory=lambda: [0.6, 3.0])
    nosing_m: list[float] = field(default_factory=lambda: [0.0, 0.04])
    tread_thickness_m: list[float] = field(default_factory=lambda: [0.03, 0.08])
    #: per-step irregularity: rise k = rise + U(-a, a), going likewise
    rise_jitter_m: float = 0.005
    going_jitter_m: float = 0.010
    #: tread slope about the lateral axis, U(-a, a) per tread
    tread_slope_deg: float = 1.0
    #: the probability that a (slab) stair's nosings are worn round, and the wear's radius;
    #: 0 draws nothing, so the other draws of a seed stay as they were
    worn_nosing_prob: float = 0.0
    nosing_wear_m: list[float] = field(default_factory=lambda: [0.005, 0.02])
    open_riser_prob: float = 0.25
    #: among open-riser stairs, the probability that treads are thin metal sheets
    metal_sheet_prob: float = 0.4
    #: relative weights of the kinds (straight, straight_landing, l_turn, u_turn: two flights
    #: in opposite directions beside each other, joined by a half landing)
    kind_weights: dict[str, float] = field(
        default_factory=lambda: {"straight": 0.6, "straight_landing": 0.2, "l_turn": 0.2})
    top_landing_depth_m: list[float] = field(default_factory=lambda: [0.8, 2.0])
    mid_landing_depth_m: list[float] = field(default_factory=lambda: [0.8, 1.6])
    #: u_turn: the lateral gap between its two flights
    u_turn_gap_m: list[float] = field(default_factory=lambda: [0.0, 0.4])
    #: spiral: the turn per step (deg) and the radius of the treads' inner ends (m); the
    #: going is the walkline's (so the walkline's radius follows from the going and the
    #: turn, the inner radius kept in its range)
    spiral_turn_deg: list[float] = field(default_factory=lambda: [18.0, 30.0])
    spiral_inner_radius_m: list[float] = field(default_factory=lambda: [0.1, 0.5])
    #: spiral: the treads' radial length (in place of width_m: spirals are narrow)
    spiral_width_m: list[float] = field(default_factory=lambda: [0.6, 1.2])
    #: winder: the least and most winders that turn the corner (90 deg between them); the
    #: count is the one whose going on the walkline (half the width from the corner's inner
    #: point) is nearest the flight's going
    winder_count: list[int] = field(default_factory=lambda: [2, 6])
    #: weights of none/left/right/both
    side_wall_weights: dict[str, float] = field(
        default_factory=lambda: {"none": 0.3, "left": 0.2, "right": 0.2, "both": 0.3})
    stringer_prob: float = 0.5
    handrail_weights: dict[str, float] = field(
        default_factory=lambda: {"none": 0.4, "left": 0.2, "right": 0.2, "both": 0.2})
    clutter_prob: float = 0.5
    clutter_max_boxes: int = 4
    tread_materials: list[str] = field(
        default_factory=lambda: ["wood", "concrete", "carpet", "tile", "stone", "painted"])
    yaw_deg: list[float] = field(default_factory=lambda: [-180.0, 180.0])
    offset_m: list[float] = field(default_factory=lambda: [-1.0, 1.0])


def _check_range(name: str, r: Any, lo_bound: float | None = None) -> tuple[float, float]:
    if not hasattr(r, "__len__") or len(r) != 2:
        raise SpecError(f"StairRanges.{name} must be [lo, hi], got {r!r}")
    lo, hi = float(r[0]), float(r[1])
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
        raise SpecError(f"StairRanges.{name} must be finite with lo <= hi, got {list(r)!r}")
    if lo_bound is not None and lo < lo_bound:
        raise SpecError(f"StairRanges.{name} lower bound must be >= {lo_bound}, got {list(r)!r}")
    return lo, hi


def _choice(rng: np.random.Generator, name: str, weights: dict[str, float], allowed) -> str:
    keys = list(weights)
    for k in keys:
        if k not in allowed:
            raise SpecError(f"StairRanges.{name}: unknown key {k!r} (allowed {tuple(allowed)})")
    w = np.array([float(weights[k]) for k in keys])
    if (w < 0).any() or w.sum() <= 0:
        raise SpecError(f"StairRanges.{name} weights must be >= 0 and not all 0, got {weights!r}")
    return keys[int(rng.choice(len(keys), p=w / w.sum()))]


def _check_weights(name: str, weights: Any, allowed) -> None:
    if not hasattr(weights, "items"):
        raise SpecError(f"StairRanges.{name} must be a mapping of weights, got {weights!r}")
    for k, v in weights.items():
        if k not in allowed:
            raise SpecError(f"StairRanges.{name}: unknown key {k!r} (allowed {tuple(allowed)})")
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v) or v < 0:
            raise SpecError(f"StairRanges.{name}[{k!r}] must be a finite weight >= 0, got {v!r}")
    if sum(float(v) for v in weights.values()) <= 0:
        raise SpecError(f"StairRanges.{name} weights must not all be 0, got {dict(weights)!r}")


def validate_ranges(ranges: StairRanges) -> None:
    """Check every field of `ranges` up front (what `sample_spec` would only find on the
    branch that uses it): SpecError naming the field and the value."""
    for name, lb in (("num_steps", 1), ("rise_m", 0.0), ("going_m", 0.0), ("width_m", 0.0),
                     ("nosing_m", 0.0), ("tread_thickness_m", 0.0), ("top_landing_depth_m", 0.0),
                     ("mid_landing_depth_m", 0.0), ("u_turn_gap_m", 0.0),
                     ("spiral_turn_deg", 1.0), ("spiral_inner_radius_m", 0.01),
                     ("spiral_width_m", 0.0), ("winder_count", 2), ("yaw_deg", None),
                     ("offset_m", None)):
        _check_range(name, getattr(ranges, name), lb)
    _check_range("nosing_wear_m", ranges.nosing_wear_m, 0.0)
    for name in ("open_riser_prob", "metal_sheet_prob", "stringer_prob", "clutter_prob",
                 "worn_nosing_prob"):
        v = getattr(ranges, name)
        if (not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v)
                or not 0.0 <= v <= 1.0):
            raise SpecError(f"StairRanges.{name} is a probability and must be in [0, 1], "
                            f"got {v!r}")
    for name in ("rise_jitter_m", "going_jitter_m", "tread_slope_deg"):
        v = getattr(ranges, name)
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v) or v < 0:
            raise SpecError(f"StairRanges.{name} must be a finite number >= 0, got {v!r}")
    if not isinstance(ranges.clutter_max_boxes, int) or ranges.clutter_max_boxes < 1:
        raise SpecError(f"StairRanges.clutter_max_boxes must be an integer >= 1, got "
                        f"{ranges.clutter_max_boxes!r}")
    _check_weights("kind_weights", ranges.kind_weights, KINDS)
    _check_weights("side_wall_weights", ranges.side_wall_weights, SIDES)
    _check_weights("handrail_weights", ranges.handrail_weights, SIDES)
    mats = list(ranges.tread_materials)
    if not mats or any(m not in MATERIALS for m in mats):
        raise SpecError(f"StairRanges.tread_materials must be a non-empty list of {MATERIALS}, "
                        f"got {mats!r}")


def sample_spec(ranges: StairRanges, rng: np.random.Generator) -> StairSpec:
    """Draw one valid `StairSpec` from `ranges` using only `rng`."""
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    u = lambda name, lb=None: float(rng.uniform(*_check_range(name, getattr(ranges, name), lb)))  # noqa: E731
    kind = _choice(rng, "kind_weights", ranges.kind_weights, KINDS)
    n_lo, n_hi = _check_range("num_steps", ranges.num_steps, 1)
    if kind != "straight":
        n_lo = max(n_lo, 3 if kind != "winder" else 6)
        if n_hi < n_lo:
            kind, n_lo = "straight", _check_range("num_steps", ranges.num_steps, 1)[0]
    n = int(rng.integers(int(n_lo), int(n_hi) + 1))
    rise = u("rise_m", 0.0)
    going = u("going_m", 0.0)
    width = u("width_m", 0.0)
    nosing = min(u("nosing_m", 0.0), 0.5 * going)
    rises = tuple(float(x) for x in rise + rng.uniform(-1, 1, n) * ranges.rise_jitter_m)
    goings = tuple(float(x) for x in going + rng.uniform(-1, 1, n) * ranges.going_jitter_m)
    slopes = tuple(float(x) for x in rng.uniform(-1, 1, n) * math.radians(ranges.tread_slope_deg))
    open_risers = bool(rng.random() < ranges.open_riser_prob)
    style = "metal_sheet" if open_risers and rng.random() < ranges.metal_sheet_prob else "slab"
    thickness = 0.006 if style == "metal_sheet" else u("tread_thickness_m", 0.0)
    mid_after, mid_depth, turn = 0, 0.0, "left"
    if kind != "straight":
        mid_after = int(rng.integers(1, n))  # the mid landing tops rise 1..n-1
        mid_depth = (u("mid_landing_depth_m", 0.0) if kind in ("straight_landing", "u_turn")
                     else width)
        turn = "left" if rng.random() < 0.5 else "right"
    walls = _choice(rng, "side_wall_weights", ranges.side_wall_weights, SIDES)
    rail = _choice(rng, "handrail_weights", ranges.handrail_weights, SIDES)
    stringers = bool(open_risers or rng.random() < ranges.stringer_prob)  # open treads need support
    clutter: list[ClutterBox] = []
    if rng.random() < ranges.clutter_prob:
        for _ in range(int(rng.integers(1, ranges.clutter_max_boxes + 1))):
            # in front of the first riser, clear of the stair's footprint
            clutter.append(ClutterBox(
                x_m=float(rng.uniform(-4.0, -0.8)), y_m=float(rng.uniform(-2.5, 2.5)),
                size_x_m=float(rng.uniform(0.1, 0.6)), size_y_m=float(rng.uniform(0.1, 0.6)),
                size_z_m=float(rng.uniform(0.05, 0.5)), yaw_rad=float(rng.uniform(-math.pi, math.pi)),
                material=str(rng.choice(["painted", "wood", "metal"]))))
    tread_mat = "metal" if style == "metal_sheet" else str(rng.choice(ranges.tread_materials))
    yaw = math.radians(u("yaw_deg"))
    off_lo, off_hi = _check_range("offset_m", ranges.offset_m)
    offset = tuple(float(x) for x in rng.uniform(off_lo, off_hi, 2))
    # drawn last, and only for this kind: the other kinds' specs keep their draws
    gap = u("u_turn_gap_m", 0.0) if kind == "u_turn" else 0.0
    inner, winders = 0.0, 0
    if kind == "winder":
        w_lo, w_hi = _check_range("winder_count", ranges.winder_count, 2)
        best = round(0.25 * math.pi * width / going)  # (width / 2) x (90 deg / K) = going
        winders = int(min(max(best, w_lo), min(w_hi, 6), n - 3))
        mid_after = 1 + (mid_after - 1) % (n - winders - 1)  # the first winder
        mid_depth = 0.0
        walls, rail, stringers = "none", "none", False
    if kind == "spiral":
        width = u("spiral_width_m", 0.0)
        turn_rad = math.radians(min(u("spiral_turn_deg", 1.0), SPIRAL_MAX_TURN_DEG - 5.0))
        lo_r, hi_r = _check_range("spiral_inner_radius_m", ranges.spiral_inner_radius_m, 0.01)
        # the walkline radius the going and the turn ask for, its inner end kept in range,
        # and every tread's jittered going within the turn limit
        inner = min(max(going / turn_rad - 0.5 * width, lo_r), hi_r)
        inner = max(inner, max(goings) / math.radians(SPIRAL_MAX_TURN_DEG) - 0.5 * width)
        turn = "left" if rng.random() < 0.5 else "right"
        walls, rail, stringers, clutter = "none", "none", False, []
        mid_after, mid_depth = 0, 0.0
    spec = StairSpec(
        kind=kind, num_steps=n, rise_m=rise, going_m=going, width_m=width, nosing_m=nosing,
        tread_thickness_m=thickness, rises_m=rises, goings_m=goings, tread_slopes_rad=slopes,
        open_risers=open_risers, tread_style=style,
        top_landing_depth_m=u("top_landing_depth_m", 0.0), mid_landing_after=mid_after,
        mid_landing_depth_m=mid_depth, turn=turn, flight_gap_m=gap,
        spiral_inner_radius_m=inner, winder_count=winders, side_walls=walls,
        stringers=stringers,
        handrail=rail, clutter=tuple(clutter), tread_material=tread_mat,
        riser_material=str(rng.choice(["painted", "wood", "concrete"])),
        yaw_rad=yaw, offset_xy_m=offset)  # type: ignore[arg-type]
    # drawn last, and only when asked for: every other draw of a seed stays as it was
    if ranges.worn_nosing_prob > 0 and rng.random() < ranges.worn_nosing_prob \
            and style == "slab":
        wear = min(u("nosing_wear_m", 0.0), 0.5 * thickness, 0.25 * going)
        spec = dataclasses.replace(spec, nosing_wear_m=wear)
    return spec


def regular_spec(num_steps: int = 5, rise_m: float = 0.17, going_m: float = 0.30,
                 width_m: float = 1.2, **kw: Any) -> StairSpec:
    """A spec with identical steps and no slope (handy for tests, presets and regression cases)."""
    return StairSpec(num_steps=num_steps, rise_m=rise_m, going_m=going_m, width_m=width_m,
                     rises_m=(rise_m,) * num_steps, goings_m=(going_m,) * num_steps,
                     tread_slopes_rad=(0.0,) * num_steps,
                     **{"kind": "straight", "nosing_m": 0.02, "tread_thickness_m": 0.04, **kw})
