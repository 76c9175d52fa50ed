"""Robot-like camera viewpoints on a staircase (docs/design.md §5).

Approaches: `ascending` (standing on the floor in front of the first riser), `descending`
(standing on the top landing, looking down the last flight) and `on_stair` (standing on a
tread, looking up or down the flight). Angles: yaw relative to the flight axis (looking at
the stair), pitch down from horizontal, roll about the optical axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from simstairs.procgen.truth import StairTruth
from simstairs.validation import check_pair, check_weights


@dataclass
class ViewpointConfig:
    """Ranges the camera pose is sampled from (structured-config schema)."""

    #: relative weights of ascending / descending / on_stair, and on_landing (standing on a
    #: mid landing, e.g. a U-turn's half landing, looking up the next flight or down the one
    #: below; not drawn by default)
    approach_weights: dict[str, float] = field(
        default_factory=lambda: {"ascending": 0.6, "descending": 0.25, "on_stair": 0.15})
    #: camera height above the surface the robot stands on (quadruped to humanoid)
    height_m: list[float] = field(default_factory=lambda: [0.25, 1.6])
    pitch_deg: list[float] = field(default_factory=lambda: [10.0, 60.0])
    roll_deg: list[float] = field(default_factory=lambda: [-8.0, 8.0])
    yaw_deg: list[float] = field(default_factory=lambda: [-45.0, 45.0])
    #: horizontal distance to the first step's nosing edge (ascending) / the landing edge
    #: (descending; capped by the landing's depth)
    distance_m: list[float] = field(default_factory=lambda: [0.5, 3.5])
    #: lateral offset from the flight's centre line, as a fraction of the width
    lateral_frac: list[float] = field(default_factory=lambda: [-0.4, 0.4])
    #: aim the pitch at one of the first `aim_steps` treads ahead (then add +-aim_jitter_deg,
    #: clipped to pitch_deg); false: pitch uniform in pitch_deg
    aim: bool = True
    aim_steps: int = 4
    aim_jitter_deg: float = 10.0
    #: a view with fewer pixels of treads ahead than this is resampled, at most max_tries times
    min_tread_pixels: int = 4000
    max_tries: int = 50


APPROACHES = ("ascending", "descending", "on_stair", "on_landing")


@dataclass(frozen=True)
class Viewpoint:
    """A sampled camera pose. T_world_cam: (4, 4) optical-frame pose (x right, y down, z fwd).

    approach: ascending | descending (an on_stair view is one of these with stand_k > 0
    or < num_steps); stand_k: rise index of the surface the robot stands on (0 = floor).
    """

    T_world_cam: np.ndarray
    approach: str
    stand_k: int
    on_stair: bool
    height_m: float
    pitch_rad: float
    roll_rad: float
    yaw_rad: float
    distance_m: float

    def to_dict(self) -> dict:
        return {"T_world_cam": self.T_world_cam.tolist(), "approach": self.approach,
                "stand_k": self.stand_k, "on_stair": self.on_stair, "height_m": self.height_m,
                "pitch_deg": math.degrees(self.pitch_rad), "roll_deg": math.degrees(self.roll_rad),
                "yaw_deg": math.degrees(self.yaw_rad), "distance_m": self.distance_m}


def camera_pose(position: np.ndarray, heading_rad: float, pitch_rad: float,
                roll_rad: float = 0.0) -> np.ndarray:
    """(4, 4) T_world_cam of an optical-frame camera at `position` (world, z up), looking
    along heading (radians from +x), pitched down by `pitch_rad`, rolled about its axis."""
    cp, sp = math.cos(pitch_rad), math.sin(pitch_rad)
    f = np.array([cp * math.cos(heading_rad), cp * math.sin(heading_rad), -sp])
    x = np.cross(f, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(f, x)
    cr, sr = math.cos(roll_rad), math.sin(roll_rad)
    x, y = cr * x + sr * y, -sr * x + cr * y
    T = np.eye(4)
    T[:3, :3] = np.stack([x, y, f], axis=1)
    T[:3, 3] = position
    return T


def look_at(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(4, 4) T_world_cam at `eye` looking at `target`, no roll (z-up world)."""
    d = np.asarray(target, float) - np.asarray(eye, float)
    heading = math.atan2(d[1], d[0])
    pitch = math.atan2(-d[2], math.hypot(d[0], d[1]))
    return camera_pose(np.asarray(eye, float), heading, pitch)


def _u(rng: np.random.Generator, name: str, r) -> float:
    lo, hi = check_pair(r, f"ViewpointConfig.{name}")
    return float(rng.uniform(lo, hi))


def sample_viewpoint(truth: StairTruth, cfg: ViewpointConfig, rng: np.random.Generator) -> Viewpoint:
    """One camera pose for the staircase `truth` (world frame)."""
    if truth.frame != "world":
        raise ValueError(f"sample_viewpoint needs the world-frame truth, got frame {truth.frame!r}")
    weights = check_weights(cfg.approach_weights, "ViewpointConfig.approach_weights", APPROACHES,
                            "approach")
    if not weights:
        raise ValueError(f"ViewpointConfig.approach_weights must name an approach, got {weights!r}")
    keys = list(weights)
    w = np.array([float(weights[k]) for k in keys])
    kind = keys[int(rng.choice(len(keys), p=w / w.sum()))]
    S = truth.num_steps
    treads = np.flatnonzero(~truth.is_landing)
    if kind == "on_stair" and len(treads) < 2:
        kind = "ascending"
    mids = np.flatnonzero(truth.is_landing[:-1])  # the mid landings (not the top one)
    if kind == "on_landing" and not len(mids):
        kind = "ascending"
    height = _u(rng, "height_m", cfg.height_m)
    pitch = math.radians(_u(rng, "pitch_deg", cfg.pitch_deg))
    roll = math.radians(_u(rng, "roll_deg", cfg.roll_deg))
    yaw = math.radians(_u(rng, "yaw_deg", cfg.yaw_deg))
    lateral = _u(rng, "lateral_frac", cfg.lateral_frac) * truth.width_m
    up = np.array([0.0, 0.0, 1.0])
    if kind == "ascending":
        row, direction, stand_k, on_stair = 0, 1.0, 0, False
        dist = _u(rng, "distance_m", cfg.distance_m)
    elif kind == "descending":
        row, direction, stand_k, on_stair = S - 1, -1.0, S, False
        depth = float(truth.going_m[S - 1])
        dist = min(_u(rng, "distance_m", cfg.distance_m), max(0.2, depth - 0.1))
    elif kind == "on_landing":
        direction = 1.0 if rng.random() < 0.5 else -1.0
        row = int(rng.choice(mids))
        stand_k, on_stair, dist = row + 1, True, 0.0
    else:
        direction = 1.0 if rng.random() < 0.5 else -1.0
        # stand on a tread with at least one tread ahead in the looking direction
        rows = treads[:-1] if direction > 0 else treads[1:]
        row = int(rng.choice(rows))
        stand_k, on_stair, dist = row + 1, True, 0.0
    u = truth.ascent_dir[row]
    v = np.cross(up, u)
    front = truth.tread_corners[row, :2].mean(axis=0)  # nosing edge midpoint of that surface
    if kind == "ascending":
        # the floor in front of the first nosing
        base = front - dist * u
        base[2] = truth.tread_center[0, 2] - truth.rise_m[0]
        look_dir = u
    elif kind == "descending":
        base = front + dist * u
        look_dir = -u
    elif kind == "on_landing":
        base = truth.tread_center[row].copy()
        # up the next flight (which may turn) or back down the one that arrives
        look_dir = truth.ascent_dir[row + 1] if direction > 0 else -u
    else:
        base = truth.tread_center[row].copy()
        look_dir = u * direction
    position = base + lateral * v + height * up
    heading = math.atan2(look_dir[1], look_dir[0]) + yaw
    if cfg.aim:
        ahead = (np.arange(S) >= stand_k) if direction > 0 else (np.arange(S) < stand_k - 1)
        cand = np.flatnonzero(ahead & ~truth.is_landing)
        if direction < 0:
            cand = cand[::-1]
        if len(cand):
            target = truth.tread_center[int(rng.choice(cand[:max(1, cfg.aim_steps)]))]
            d = target - position
            aimed = math.atan2(-d[2], max(1e-6, math.hypot(d[0], d[1])))
            jitter = math.radians(_u(rng, "aim_jitter_deg", [-cfg.aim_jitter_deg, cfg.aim_jitter_deg]))
            lo, hi = (math.radians(x) for x in cfg.pitch_deg)
            pitch = min(hi, max(lo, aimed + jitter))
    T = camera_pose(position, heading, pitch, roll)
    approach = "ascending" if direction > 0 else "descending"
    return Viewpoint(T, approach, stand_k, on_stair, height, pitch, roll, yaw, dist)


def mounted(vp: Viewpoint, pitch_offset_rad: float = 0.0, roll_offset_rad: float = 0.0
            ) -> Viewpoint:
    """`vp` with the camera pitched down by `pitch_offset_rad` more and rolled by
    `roll_offset_rad` about its optical axis (a mounting that differs from the nominal);
    `vp` itself when both are 0."""
    if pitch_offset_rad == 0.0 and roll_offset_rad == 0.0:
        return vp
    cp, sp = math.cos(pitch_offset_rad), math.sin(pitch_offset_rad)
    cr, sr = math.cos(roll_offset_rad), math.sin(roll_offset_rad)
    # optical frame (x right, y down, z forward): pitching down turns z towards +y
    R_pitch = np.array([[1.0, 0.0, 0.0], [0.0, cp, sp], [0.0, -sp, cp]])
    R_roll = np.array([[cr, -sr, 0.0], [sr, cr, 0.0], [0.0, 0.0, 1.0]])
    T = vp.T_world_cam.copy()
    T[:3, :3] = T[:3, :3] @ R_pitch @ R_roll
    return replace(vp, T_world_cam=T, pitch_rad=vp.pitch_rad + pitch_offset_rad,
                   roll_rad=vp.roll_rad + roll_offset_rad)
