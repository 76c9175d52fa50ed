"""Exact ground truth of a staircase (docs/design.md §4), computed analytically from the
spec's layout.

All arrays are per step with a leading axis S = num_steps (rise k at row k-1); landings are
rows with `is_landing` True. Planes are `n . x = offset` with unit normal n: treads' normals
point up, risers' normals point against the ascent (towards a robot approaching from below).
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from .geometry import stair_pose
from .layout import stair_layout
from .spec import StairSpec


@dataclass(frozen=True)
class StairTruth:
    """Ground truth of one staircase in the frame named by `frame` ("world" or "camera").

    step_index: (S,) int, 1..S from the floor up; is_landing: (S,) bool;
    tread_normal: (S, 3) unit; tread_offset: (S,) metres; tread_corners: (S, 4, 3) metres
    (front-right, front-left, back-left, back-right; front = nosing edge);
    tread_center: (S, 3) centre of the full top-surface rectangle;
    has_riser: (S,) bool; riser_normal: (S, 3) (zeros where no riser); riser_offset: (S,);
    rise_m: (S,) h_k; going_m: (S,) d_k (landings: their depth);
    ascent_dir: (S, 3) unit horizontal ascent direction of each step;
    up: (3,) unit up vector; T_frame_stair: (4, 4) pose of the stair frame in this frame.
    walkline_radius_m: spiral: the radius of the walkline (the treads' centre line) about
    the column's axis, along which going_m is measured (its arc per step); winder: the
    winders' walkline about the corner's inner point (half the width); NaN for straight
    flights, whose going is along the ascent direction.
    """

    frame: str
    kind: str
    num_steps: int
    width_m: float
    nosing_m: float
    has_risers: bool
    step_index: np.ndarray
    is_landing: np.ndarray
    tread_normal: np.ndarray
    tread_offset: np.ndarray
    tread_corners: np.ndarray
    tread_center: np.ndarray
    has_riser: np.ndarray
    riser_normal: np.ndarray
    riser_offset: np.ndarray
    rise_m: np.ndarray
    going_m: np.ndarray
    ascent_dir: np.ndarray
    up: np.ndarray
    T_frame_stair: np.ndarray
    walkline_radius_m: float = float("nan")

    @property
    def num_treads(self) -> int:
        return int((~self.is_landing).sum())

    def transformed(self, T_new_old: np.ndarray, frame: str) -> StairTruth:
        """The same truth expressed in another frame: x_new = T_new_old @ x_old."""
        T = np.asarray(T_new_old, dtype=float)
        R, t = T[:3, :3], T[:3, 3]

        def plane(n, d):
            n2 = n @ R.T
            return n2, d + n2 @ t

        tn, to = plane(self.tread_normal, self.tread_offset)
        rn, ro = plane(self.riser_normal, self.riser_offset)
        ro = np.where(self.has_riser, ro, 0.0)
        return replace(
            self, frame=frame, tread_normal=tn, tread_offset=to,
            tread_corners=self.tread_corners @ R.T + t, tread_center=self.tread_center @ R.T + t,
            riser_normal=rn, riser_offset=ro, ascent_dir=self.ascent_dir @ R.T, up=R @ self.up,
            T_frame_stair=T @ self.T_frame_stair)

    def for_approach(self, approach: str, stand_k: int) -> StairTruth:
        """The steps ahead of a robot standing on the surface of rise `stand_k` (0 = floor,
        num_steps = top landing), renumbered so step 1 is the first it would step onto.

        ascending: step j is rise stand_k + j; h_j = its rise, d_j = its going.
        descending: step j is rise stand_k - j; h_j is the drop onto it from the surface above
        (rise stand_k - j + 1) and d_j the distance from its nosing to the next lower nosing
        (NaN where the next lower surface is the floor). The riser of step j is the one between
        it and the surface above it, facing away from a descending robot (its normal keeps
        pointing against the ascent).
        """
        S = self.num_steps
        if not 0 <= stand_k <= S:
            raise ValueError(f"stand_k must be in [0, {S}], got {stand_k}")
        if approach == "ascending":
            rows = np.arange(stand_k, S)  # 0-based rows of rises stand_k+1..S
            rise, going = self.rise_m[rows], self.going_m[rows]
            riser_rows = rows
        elif approach == "descending":
            rows = np.arange(stand_k - 2, -1, -1)  # rises stand_k-1 .. 1
            rise = self.rise_m[rows + 1]
            going = np.where(rows >= 1, self.going_m[np.maximum(rows - 1, 0)], np.nan)
            riser_rows = rows + 1
        else:
            raise ValueError(f"approach must be 'ascending' or 'descending', got {approach!r}")
        sel = lambda a: a[rows]  # noqa: E731
        return replace(
            self, num_steps=len(rows), step_index=np.arange(1, len(rows) + 1),
            is_landing=sel(self.is_landing), tread_normal=sel(self.tread_normal),
            tread_offset=sel(self.tread_offset), tread_corners=sel(self.tread_corners),
            tread_center=sel(self.tread_center), has_riser=self.has_riser[riser_rows],
            riser_normal=self.riser_normal[riser_rows], riser_offset=self.riser_offset[riser_rows],
            rise_m=np.asarray(rise, float), going_m=np.asarray(going, float),
            ascent_dir=sel(self.ascent_dir))

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict (NaN -> None)."""
        out: dict[str, Any] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, np.ndarray):
                v = np.where(np.isnan(v), None, v).tolist() if v.dtype.kind == "f" else v.tolist()
            elif isinstance(v, float) and np.isnan(v):
                v = None
            out[f.name] = v
        return out

    @staticmethod
    def from_dict(d: dict[str, Any]) -> StairTruth:
        kw = {}
        for f in fields(StairTruth):
            if f.name not in d:  # a field added since (its default)
                continue
            v = d[f.name]
            if v is None:  # a scalar NaN, written as null (`to_dict`)
                v = float("nan")
            if isinstance(v, list):
                v = np.asarray(v)
                if v.dtype == object:
                    v = np.where(v == None, np.nan, v).astype(float)  # noqa: E711
            kw[f.name] = v
        return StairTruth(**kw)


def approach_step_maps(num_steps: int, approach: str, stand_k: int) -> tuple[np.ndarray, np.ndarray]:
    """Lookup tables rise index k (0..S) -> approach step j (0 = not ahead), for tread surfaces
    and for risers, matching `StairTruth.for_approach`."""
    k = np.arange(num_steps + 1)
    if approach == "ascending":
        tread = np.where(k > stand_k, k - stand_k, 0)
        riser = tread.copy()
    elif approach == "descending":
        tread = np.where((k >= 1) & (k < stand_k), stand_k - k, 0)
        # riser k lifts onto surface k: it is the drop onto step j = stand_k - k + 1
        riser = np.where((k >= 2) & (k <= stand_k), stand_k - k + 1, 0)
    else:
        raise ValueError(f"approach must be 'ascending' or 'descending', got {approach!r}")
    return tread.astype(np.int16), riser.astype(np.int16)


def stair_truth(spec: StairSpec) -> StairTruth:
    """Ground truth of `spec` in the world frame (the spec's yaw and offset applied)."""
    layout = stair_layout(spec)
    S = len(layout)
    normal = np.zeros((S, 3))
    corners = np.zeros((S, 4, 3))
    center = np.zeros((S, 3))
    rnormal = np.zeros((S, 3))
    roffset = np.zeros(S)
    for i, st in enumerate(layout):
        normal[i] = st.top_frame()[:, 2]
        corners[i] = st.top_corners()
        center[i] = st.top_center()
        if not spec.open_risers:
            rnormal[i] = -st.u
            roffset[i] = float(-st.u @ st.origin)
    stair = StairTruth(
        frame="stair", kind=spec.kind, num_steps=spec.num_steps, width_m=spec.width_m,
        nosing_m=spec.nosing_m, has_risers=not spec.open_risers,
        step_index=np.arange(1, S + 1), is_landing=np.array([st.is_landing for st in layout]),
        tread_normal=normal, tread_offset=np.einsum("ij,ij->i", normal, center),
        tread_corners=corners, tread_center=center,
        has_riser=np.full(S, not spec.open_risers), riser_normal=rnormal, riser_offset=roffset,
        rise_m=np.array([st.rise_m for st in layout]),
        going_m=np.array([st.going_m for st in layout]),
        ascent_dir=np.array([st.u for st in layout]), up=np.array([0.0, 0.0, 1.0]),
        T_frame_stair=np.eye(4),
        walkline_radius_m=(spec.walkline_radius_m if spec.kind in ("spiral", "winder")
                           else float("nan")))
    return stair.transformed(stair_pose(spec), "world")
