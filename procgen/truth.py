"""Exact ground truth of a staircase (DESIGN §4), computed analytically from the spec's layout.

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

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            out[f.name] = v.tolist() if isinstance(v, np.ndarray) else v
        return out

    @staticmethod
    def from_dict(d: dict[str, Any]) -> StairTruth:
        kw = {}
        for f in fields(StairTruth):
            v = d[f.name]
            kw[f.name] = np.asarray(v) if isinstance(v, list) else v
        return StairTruth(**kw)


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
        T_frame_stair=np.eye(4))
    return stair.transformed(stair_pose(spec), "world")
