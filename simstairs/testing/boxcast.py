"""An independent source of stair clouds: box staircases and a numpy ray caster.

Nothing here comes from the generator (`simstairs.procgen`), the MuJoCo scene or the depth
camera model (`simstairs.sensor`): the staircase is a handful of axis-aligned boxes, the
camera a pinhole whose rays are cut against them with the slab test, and the noise a plain
range-dependent Gaussian. Clouds made here check that the modeling and the segmenters hold
on geometry, sampling and noise the simulator never produced (`benchmarks/independent.py`).

World frame: x runs up the flight (riser 1 at x = 0), y across it (centred), z up; the
floor's top is z = 0. Tread k (k = 1 .. num_steps - 1) has its top at z = k rise and spans
x in [(k - 1) going - nosing, k going]; the top landing (riser num_steps leads to it) has
its top at num_steps rise and runs landing_depth_m from x = (num_steps - 1) going - nosing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["BoxStair", "BoxCamera", "BoxView", "BoxCloud", "random_box_stair", "random_box_view",
           "box_cloud", "CAMERAS"]

TREAD, RISER, FLOOR, LANDING, WALL = 1, 2, 3, 4, 5


@dataclass(frozen=True)
class BoxStair:
    """A straight flight of boxes (see the module docstring). Lengths in metres.

    num_steps: risers (>= 2); the last leads to the top landing. open_risers: no riser
    boxes (the space under each tread is empty). walls: a wall on each side, its inner face
    wall_gap_m beside the treads, 1 m above the landing.
    """

    rise_m: float
    going_m: float
    num_steps: int
    width_m: float
    nosing_m: float = 0.02
    tread_thick_m: float = 0.04
    open_risers: bool = False
    walls: bool = False
    wall_gap_m: float = 0.02
    landing_depth_m: float = 1.2

    def boxes(self) -> list[tuple[np.ndarray, np.ndarray, int, int]]:
        """(lo (3,), hi (3,), kind, step k) per box; k = 0 for the floor and walls."""
        r, g, n, w = self.rise_m, self.going_m, self.num_steps, self.width_m
        out = [(np.array([-20.0, -20.0, -0.5]), np.array([20.0, 20.0, 0.0]), FLOOR, 0)]
        for k in range(1, n):
            x0 = (k - 1) * g - self.nosing_m
            out.append((np.array([x0, -w / 2, k * r - self.tread_thick_m]),
                        np.array([k * g, w / 2, k * r]), TREAD, k))
        top = np.array([(n - 1) * g - self.nosing_m, -w / 2, n * r - self.tread_thick_m])
        out.append((top, top + [self.landing_depth_m, w, self.tread_thick_m], LANDING, n))
        # the landing's support, down to the floor (a wall under it, seen from below)
        out.append((np.array([(n - 1) * g, -w / 2, 0.0]),
                    np.array([(n - 1) * g + self.landing_depth_m, w / 2, n * r - self.tread_thick_m]),
                    RISER, n))
        if not self.open_risers:
            for k in range(1, n):
                # riser k under tread k's nosing, from the tread below up to tread k
                out.append((np.array([(k - 1) * g, -w / 2, (k - 1) * r]),
                            np.array([(k - 1) * g + 0.02, w / 2, k * r - self.tread_thick_m]),
                            RISER, k))
        if self.walls:
            x_hi = (n - 1) * g + self.landing_depth_m
            for side in (-1.0, 1.0):
                y_in = side * (w / 2 + self.wall_gap_m)
                y_out = y_in + side * 0.1
                out.append((np.array([-0.5, min(y_in, y_out), 0.0]),
                            np.array([x_hi, max(y_in, y_out), n * r + 1.0]), WALL, 0))
        return out

    def tread_heights_m(self) -> np.ndarray:
        """(num_steps,) top heights of tread 1 .. num_steps - 1 and the landing, m."""
        return self.rise_m * np.arange(1, self.num_steps + 1)


@dataclass(frozen=True)
class BoxCamera:
    """A pinhole: width x height pixels, horizontal field of view hfov_deg (square pixels),
    range [min_range_m, max_range_m]; depth noise sigma = sigma0_m + sigma2 z^2 (z in m)
    along the ray, and a share dropout of the pixels lost at random."""

    name: str
    width: int
    height: int
    hfov_deg: float
    min_range_m: float = 0.2
    max_range_m: float = 6.0
    sigma0_m: float = 0.001
    sigma2: float = 0.002
    dropout: float = 0.05


#: cameras unlike the D455 preset in resolution, field of view and noise
CAMERAS = (
    BoxCamera("pinhole_320x240_60", 320, 240, 60.0, sigma2=0.003),
    BoxCamera("pinhole_424x240_70", 424, 240, 70.0, sigma2=0.002),
    BoxCamera("pinhole_640x360_90", 640, 360, 90.0, sigma0_m=0.002, sigma2=0.004, dropout=0.1),
)


@dataclass(frozen=True)
class BoxView:
    """Camera pose in the world frame: position (3,) m; yaw_deg of its horizontal view
    direction from +x (about +z), pitch_deg down from the horizon, roll_deg about the view.
    approach: "ascending" (in front of riser 1) or "descending" (on the top landing)."""

    position: np.ndarray
    yaw_deg: float
    pitch_deg: float
    roll_deg: float
    approach: str

    def R_world_cam(self) -> np.ndarray:
        """(3, 3) columns: the optical frame's x (right), y (down), z (forward) in world."""
        yaw, pitch, roll = (math.radians(v) for v in (self.yaw_deg, self.pitch_deg, self.roll_deg))
        fwd = np.array([math.cos(yaw) * math.cos(pitch), math.sin(yaw) * math.cos(pitch),
                        -math.sin(pitch)])
        right = np.array([math.sin(yaw), -math.cos(yaw), 0.0])
        down = np.cross(fwd, right)
        c, s = math.cos(roll), math.sin(roll)
        right, down = c * right + s * down, -s * right + c * down
        return np.stack([right, down, fwd], axis=1)


@dataclass(frozen=True, eq=False)
class BoxCloud:
    """A cast cloud. points: (N, 3) float64 m, camera optical frame; labels: (N,) int16,
    0 non-step, k >= 1 step order from the robot (step 1: the first tread it would step
    on); up: (3,) exact gravity up in the optical frame; cam_height_m: above the surface
    the robot stands on; stair, camera, view: what made it."""

    points: np.ndarray
    labels: np.ndarray
    up: np.ndarray
    cam_height_m: float
    stair: BoxStair
    camera: BoxCamera
    view: BoxView


def random_box_stair(rng: np.random.Generator) -> BoxStair:
    """A flight drawn over building-code ranges (rise 0.12-0.21 m, going 0.22-0.38 m)."""
    return BoxStair(rise_m=float(rng.uniform(0.12, 0.21)), going_m=float(rng.uniform(0.22, 0.38)),
                    num_steps=int(rng.integers(3, 9)), width_m=float(rng.uniform(0.8, 2.0)),
                    nosing_m=float(rng.uniform(0.0, 0.04)),
                    tread_thick_m=float(rng.uniform(0.02, 0.06)),
                    open_risers=bool(rng.random() < 0.3), walls=bool(rng.random() < 0.5),
                    landing_depth_m=float(rng.uniform(0.9, 2.0)))


def random_box_view(stair: BoxStair, rng: np.random.Generator) -> BoxView:
    """A robot camera aimed at a random tread of the flight (yaw and pitch jittered by up
    to +-15 / +-10 deg, roll +-4 deg): ascending (0.3-3 m before riser 1, 0.3-1.5 m high,
    up to 40 deg off the flight's axis) or, one in three, descending (on the top landing
    0.2-1.0 m from its edge, 0.3-1.5 m above it)."""
    height = float(rng.uniform(0.3, 1.5))
    roll = float(rng.uniform(-4.0, 4.0))
    k = int(rng.integers(1, stair.num_steps))
    target = np.array([(k - 0.5) * stair.going_m, float(rng.uniform(-0.3, 0.3)) * stair.width_m,
                       k * stair.rise_m])
    off = math.radians(float(rng.uniform(-40, 40)))
    if rng.random() < 1 / 3:
        edge = (stair.num_steps - 1) * stair.going_m - stair.nosing_m
        x = edge + float(rng.uniform(0.2, 1.0))
        pos = np.array([x, float(rng.uniform(-0.3, 0.3)) * stair.width_m,
                        stair.num_steps * stair.rise_m + height])
        approach = "descending"
    else:
        dist = float(rng.uniform(0.3, 3.0))
        pos = np.array([-dist * math.cos(off), -dist * math.sin(off), height])
        approach = "ascending"
    d = target - pos
    yaw = math.degrees(math.atan2(d[1], d[0])) + float(rng.uniform(-15, 15))
    pitch = math.degrees(math.atan2(-d[2], math.hypot(d[0], d[1]))) + float(rng.uniform(-10, 10))
    return BoxView(pos, yaw, float(np.clip(pitch, 5.0, 75.0)), roll, approach)


def _cast(boxes, origin: np.ndarray, dirs: np.ndarray):
    """Nearest hit of rays origin + t dirs (M, 3) on the boxes: (t (M,), box index (M,),
    face axis (M,)); t = inf and index -1 for a miss."""
    m = dirs.shape[0]
    best_t = np.full(m, np.inf)
    best_b = np.full(m, -1)
    best_ax = np.zeros(m, dtype=np.int64)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / dirs
    for b, (lo, hi, _, _) in enumerate(boxes):
        with np.errstate(invalid="ignore"):
            t1, t2 = (lo - origin) * inv, (hi - origin) * inv
        tmin_ax = np.fmin(t1, t2)
        tmin = np.nanmax(tmin_ax, axis=1)
        tmax = np.nanmin(np.fmax(t1, t2), axis=1)
        hit = (tmax >= tmin) & (tmin > 1e-6) & (tmin < best_t)
        best_t[hit] = tmin[hit]
        best_b[hit] = b
        best_ax[hit] = np.nanargmax(tmin_ax[hit], axis=1)
    return best_t, best_b, best_ax


def box_cloud(stair: BoxStair, camera: BoxCamera, view: BoxView, rng: np.random.Generator,
              max_points: int = 12000, noise: bool = True) -> BoxCloud:
    """Cast `camera` at `view` on `stair`; the hits inside the range, less the dropout,
    randomly thinned to at most `max_points`, with Gaussian range noise (noise=False:
    exact). Labels: a tread's top face is its step (ascending: tread k is step k;
    descending: step 1 is the tread below the landing, num_steps - 1); all else 0."""
    R = view.R_world_cam()
    f = camera.width / 2 / math.tan(math.radians(camera.hfov_deg) / 2)
    u, v = np.meshgrid(np.arange(camera.width) + 0.5, np.arange(camera.height) + 0.5)
    rays_cam = np.stack([(u.ravel() - camera.width / 2) / f, (v.ravel() - camera.height / 2) / f,
                         np.ones(u.size)], axis=1)
    boxes = stair.boxes()
    t, b, ax = _cast(boxes, view.position, rays_cam @ R.T)
    z = t  # rays_cam have z = 1: t is the depth
    keep = (b >= 0) & (z >= camera.min_range_m) & (z <= camera.max_range_m)
    keep &= rng.random(keep.size) >= camera.dropout
    idx = np.flatnonzero(keep)
    if idx.size > max_points:
        idx = np.sort(rng.choice(idx, max_points, replace=False))
    z = z[idx]
    if noise:
        z = z + rng.standard_normal(z.size) * (camera.sigma0_m + camera.sigma2 * z ** 2)
    pts = rays_cam[idx] * z[:, None]
    kind = np.array([bx[2] for bx in boxes])[b[idx]]
    step = np.array([bx[3] for bx in boxes])[b[idx]]
    # a horizontal face hit by a ray going down: a top (going up, through an open riser,
    # it is a tread's underside)
    top = (ax[idx] == 2) & ((rays_cam[idx] @ R.T)[:, 2] < 0)
    labels = np.zeros(idx.size, dtype=np.int16)
    on_tread = (kind == TREAD) & top
    if view.approach == "ascending":
        labels[on_tread] = step[on_tread]
        stand_z = 0.0
    else:
        labels[on_tread] = stair.num_steps - step[on_tread]
        stand_z = stair.num_steps * stair.rise_m
    up = R.T @ np.array([0.0, 0.0, 1.0])
    return BoxCloud(points=pts, labels=labels, up=up, cam_height_m=float(view.position[2] - stand_z),
                    stair=stair, camera=camera, view=view)
