"""order_by_height: step numbers from heights, on analytic stairs with known labels."""

import numpy as np
import pytest

from simstairs.geometry import PRIORS
from simstairs.geometry.footprint import surface_depth
from simstairs.ordering import height_levels, order_by_height, stand_height
from simstairs.testing.synthetic import analytic_stair_cloud


@pytest.mark.parametrize("approach", ["ascending", "descending"])
@pytest.mark.parametrize("yaw_deg", [0.0, 30.0])
def test_recovers_truth_order(approach, yaw_deg):
    c = analytic_stair_cloud(approach=approach, yaw_deg=yaw_deg, noise_m=0.005,
                             rng=np.random.default_rng(1))
    mask = c.labels > 0
    got = order_by_height(c.points, mask, c.up)
    assert np.array_equal(got[mask], c.labels[mask])
    assert not got[~mask].any()


def test_missing_tread_uses_up_its_number():
    c = analytic_stair_cloud(num_steps=6, noise_m=0.003, rng=np.random.default_rng(2))
    keep = c.labels != 3  # tread 3 unseen (occluded): 4..6 keep their numbers
    got = order_by_height(c.points[keep], c.labels[keep] > 0, c.up)
    lab = c.labels[keep]
    assert np.array_equal(got[lab > 0], lab[lab > 0])


def test_noisy_far_treads_stay_apart():
    # 2 cm height noise, 12 cm rise: the height distributions of neighbours touch
    rng = np.random.default_rng(3)
    c = analytic_stair_cloud(rise_m=0.12, num_steps=6, noise_m=0.02, cam_distance_m=2.5,
                             grid=False, rng=rng)
    mask = c.labels > 0
    got = order_by_height(c.points, mask, c.up)
    assert set(np.unique(got[mask])) <= set(range(0, 7))
    agree = np.mean(got[mask] == c.labels[mask])
    assert agree > 0.9, agree


def test_sparse_points_are_not_merged_into_a_level():
    h = np.concatenate([np.full(200, 0.0), np.full(200, 0.17), np.full(10, 0.34),
                        np.full(5, 0.51)])
    levels = height_levels(h, min_points=30)
    assert [lv.size for lv in levels] == [200, 200]
    assert height_levels(np.zeros(0)) == []


def test_few_points_and_bad_input():
    pts = np.random.default_rng(0).normal(size=(50, 3))
    mask = np.zeros(50, bool)
    mask[:10] = True
    assert not order_by_height(pts, mask).any()
    with pytest.raises(ValueError, match="points must have shape"):
        order_by_height(pts[:, :2], mask)
    with pytest.raises(ValueError, match="tread_mask must have shape"):
        order_by_height(pts, mask[:5])
    with pytest.raises(ValueError, match="up must be"):
        order_by_height(pts, mask, up=[0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="up must be"):
        order_by_height(pts, mask, up=[np.nan, 1.0, 0.0])


def _world(c, pts=None):
    T = c.T_world_cam
    return (c.points if pts is None else pts) @ T[:3, :3].T + T[:3, 3]


def _to_cam(c, pw):
    T = c.T_world_cam
    return (pw - T[:3, 3]) @ T[:3, :3]


def _floor_patch(c, x_lo, x_hi):
    """Mask of the analytic cloud's floor points (label 0, height 0, x < 0) with x in
    [lo, hi] (world x along the ascent; the stair starts at x = 0, riser 1 stands there)."""
    pw = _world(c)
    return ((c.labels == 0) & (np.abs(pw[:, 2]) < 0.02) & (pw[:, 0] < -0.02)
            & (pw[:, 0] >= x_lo) & (pw[:, 0] <= x_hi))


def test_floor_called_tread_is_not_a_step():
    c = analytic_stair_cloud(noise_m=0.003, rng=np.random.default_rng(4))
    treads = c.labels > 0
    # the whole floor (0.8 m deep) called tread: deeper than a tread, a floor or landing
    mask = treads | _floor_patch(c, -10, 10)
    got = order_by_height(c.points, mask, c.up)
    assert np.array_equal(got[treads], c.labels[treads]) and not got[~treads].any()
    # without the depth check the surface check (lowest level, 0.8 m > 0.6 m) drops it
    alone = order_by_height(c.points, mask, c.up, max_tread_depth_m=0)
    assert np.array_equal(alone[treads], c.labels[treads]) and not alone[~treads].any()
    # without both checks the floor has nothing under it (no riser, no lower ground): with
    # nothing known of the ground, not a step either
    off = order_by_height(c.points, mask, c.up, max_tread_depth_m=0, max_surface_depth_m=0)
    assert np.array_equal(off[treads], c.labels[treads]) and not off[~treads].any()
    # ... unless something lies below it (here a ledge 0.3 m down behind the robot)
    pw = np.c_[np.random.default_rng(5).uniform(-3.0, -2.5, (60, 1)),
               np.random.default_rng(6).uniform(-0.5, 0.5, (60, 1)), np.full((60, 1), -0.3)]
    pts = np.concatenate([c.points, _to_cam(c, pw)])
    off = order_by_height(pts, np.r_[mask, np.zeros(60, bool)], c.up, max_tread_depth_m=0,
                          max_surface_depth_m=0)
    assert off[:len(c.points)][treads].min() == 2
    # a tread-sized floor patch at the stand surface's height: step 0, not step 1
    mask = treads | _floor_patch(c, -0.45, -0.15)
    got = order_by_height(c.points, mask, c.up)
    assert np.array_equal(got[treads], c.labels[treads]) and not got[~treads].any()
    # the stand check alone: the surface check (the patch's floor is 0.8 m deep) off, and
    # the ledge in view (else the patch, with nothing under it, is no step either)
    assert order_by_height(pts, np.r_[mask, np.zeros(60, bool)], c.up, stand_tol_m=0,
                           max_surface_depth_m=0)[:len(c.points)][treads].min() == 2


def _stair_with_top(x_hi: float, half_width: float, height: float, n: int, seed: int):
    """The 5-step analytic stair (walls, going 0.3 m, tread 5 over x in [1.2, 1.5]) plus a
    flat top (label 0) over x in [1.5, x_hi], |y| <= half_width at `height`, n points.
    Returns the cloud, points, labels, its near strip (x < 1.8: 0.3 m, called tread),
    the tread mask and the unit up."""
    c = analytic_stair_cloud(num_steps=5, noise_m=0.003, walls=True,
                             rng=np.random.default_rng(8))
    rng = np.random.default_rng(seed)
    top = np.stack([rng.uniform(1.5, x_hi, n), rng.uniform(-half_width, half_width, n),
                    np.full(n, height)], axis=1)
    pts = np.concatenate([c.points, _to_cam(c, top)])
    lab = np.concatenate([c.labels, np.zeros(n, np.int64)])
    strip = np.r_[np.zeros(len(c.points), bool), top[:, 0] < 1.8]
    return c, pts, lab, strip, lab > 0, c.up / np.linalg.norm(c.up)


def test_top_floor_strip_called_tread_is_not_a_step():
    # the floor beyond the top step (1.5 m deep, 3 m wide, at tread 5's height, label 0)
    # with only its 0.3 m near strip called tread: as shallow as a tread, but its surface
    # (with tread 5, the same height) is 1.8 m deep
    c, pts, lab, strip, treads, up = _stair_with_top(3.0, 1.5, 5 * 0.17, 3000, 9)
    # tread 4 (walls on both sides, up to 0.9 m above the stair): its surface is at most its
    # going (0.3 m; 5-95 % extent, the cells its risers share are left out), the wall
    # strips at its height do not join it
    assert 0.15 < surface_depth(pts, np.flatnonzero(lab == 4), up) <= 0.3
    assert surface_depth(pts, np.flatnonzero(strip), up) > 1.3
    got = order_by_height(pts, treads | strip, up)
    # the floor strip is dropped; tread 5 merges with it (same height) and goes too
    assert np.array_equal(got[lab <= 4], np.where(lab[lab <= 4] > 0, lab[lab <= 4], 0))
    assert not got[strip].any()
    off = order_by_height(pts, treads | strip, up, max_surface_depth_m=0)
    assert off[strip].min() == 5  # without the check the strip is "step 5"
    # walls, no floor beyond: nothing dropped
    assert np.array_equal(order_by_height(c.points, c.labels > 0, c.up), c.labels)


def test_step_one_at_stand_height_is_kept_when_mostly_called_tread():
    # the robot right at an open-riser stair, the floor under it out of view: the points
    # nearest its foot that the net did not call tread are tread 1's misses (15 %), so
    # stand_height finds tread 1's height. Tread 1 is still a step: 85 % of the points at its
    # height are called tread (a floor the robot stands on is mostly not)
    c = analytic_stair_cloud(noise_m=0.003, floor=False, risers=False, cam_distance_m=0.3,
                             rng=np.random.default_rng(10))
    miss = (c.labels == 1) & (np.random.default_rng(11).random(len(c.labels)) < 0.15)
    mask = (c.labels > 0) & ~miss
    up = c.up / np.linalg.norm(c.up)
    tread1_h = float(np.median(c.points[c.labels == 1] @ up))
    assert abs(stand_height(c.points[~mask], up) - tread1_h) < 0.01
    got = order_by_height(c.points, mask, c.up)
    assert np.array_equal(got[mask], c.labels[mask])
    # without the share check tread 1 is taken for the stand surface and dropped
    assert not order_by_height(c.points, mask, c.up, stand_max_share=1.01)[c.labels == 1].any()


def test_stand_height_needs_level_ground():
    c = analytic_stair_cloud(noise_m=0.002, rng=np.random.default_rng(5))
    up = c.up / np.linalg.norm(c.up)
    floor_h = float(np.median(c.points[_floor_patch(c, -10, 10)] @ up))
    assert abs(stand_height(c.points, up) - floor_h) < 0.01
    risers_only = c.points[(c.labels == 0) & ~_floor_patch(c, -10, 10)]
    assert stand_height(risers_only, up) is None


def _stand_height_full_tree(points, up, frac=0.05, k=10, max_tilt_deg=20.0, min_points=30):
    """stand_height as written before its KD-tree was restricted to the points near the
    foot: the reference the restricted search must equal."""
    from scipy.spatial import cKDTree

    h = points @ up
    d = np.linalg.norm(points - np.outer(h, up), axis=1)
    m = max(min_points, int(frac * len(points)))
    near = np.argpartition(d, m - 1)[:m]
    _, nb = cKDTree(points).query(points[near], k=k)
    x = points[nb] - points[nb].mean(axis=1, keepdims=True)
    _, vecs = np.linalg.eigh(np.einsum("nki,nkj->nij", x, x))
    level = np.abs(vecs[:, :, 0] @ up) >= np.cos(np.radians(max_tilt_deg))
    return None if level.sum() < min_points else float(np.median(h[near][level]))


def test_stand_height_restricted_search_equals_the_full_one():
    rng = np.random.default_rng(21)
    c = analytic_stair_cloud(noise_m=0.004, rng=rng)
    up = c.up / np.linalg.norm(c.up)
    for pts in (c.points, c.points[c.labels == 0]):
        assert stand_height(pts, up) == _stand_height_full_tree(pts, up)
    # sparse ground (a 0.5 m grid, heights +-2 cm) that rises beyond 1.6 m from the foot:
    # the outer near points' neighbours lie beyond the 0.25 m margin, so the whole cloud's
    # tree is used (the rise tilts their local planes), with the same answer
    g = np.arange(-5.0, 5.01, 0.5)
    x, y = (a.ravel() for a in np.meshgrid(g, g))
    r = np.hypot(x, y)
    z = rng.uniform(-0.02, 0.02, x.size) + 0.8 * np.clip(r - 1.6, 0.0, None)
    bowl = np.c_[x, y, z]
    got = stand_height(bowl, np.array([0.0, 0.0, 1.0]), frac=0.1)
    assert got is not None and got == _stand_height_full_tree(bowl, np.array([0.0, 0.0, 1.0]),
                                                              frac=0.1)


def test_top_landing_strip_called_tread_is_not_a_step():
    """A top landing 1 m deep (the generator's are 0.8-2 m), one rise above tread 5, with its
    0.3 m near strip called tread: its surface reads 0.8-0.9 m (5-95 % extent), deeper than
    any tread (goings <= 0.40 m + nosing) but not than the 1 m the check used before, which
    took the strip as step 6."""
    _, pts, lab, strip, treads, up = _stair_with_top(2.5, 0.5, 6 * 0.17, 2000, 10)
    assert 0.7 < surface_depth(pts, np.flatnonzero(strip), up) < 1.0
    got = order_by_height(pts, treads | strip, up)
    assert np.array_equal(got[treads], lab[treads]) and not got[strip].any()
    before = order_by_height(pts, treads | strip, up, max_surface_depth_m=1.0)
    assert np.array_equal(before[treads], lab[treads]) and (before[strip] == 6).all()


def test_known_camera_height_finds_the_stand_surface():
    """The floor near the robot's feet out of view, a tread-sized floor patch in front of
    the stair called tread: no level ground is left to estimate the stand height from. The
    patch has nothing under it, so it is not a step; with a ledge below it in view (behind
    the robot) that does not tell, and the patch becomes "step 1"; with the camera's height
    above the floor known (leg kinematics, 1 cm off) it is the stand surface, step 0, and
    the treads keep their numbers. A wrong height (a tread's) drops that tread instead."""
    c = analytic_stair_cloud(noise_m=0.003, rng=np.random.default_rng(4))  # camera 1.2 m up
    patch = _floor_patch(c, -0.45, -0.15)
    keep = (c.labels > 0) | patch | ((c.labels == 0) & ~_floor_patch(c, -10, 10))
    pts, lab, patch = c.points[keep], c.labels[keep], patch[keep]
    treads = lab > 0
    mask = treads | patch
    assert stand_height(pts[~mask], c.up / np.linalg.norm(c.up)) is None
    blind = order_by_height(pts, mask, c.up)
    assert np.array_equal(blind[treads], lab[treads]) and not blind[patch].any()
    ledge = _to_cam(c, np.c_[np.linspace(-3.0, -2.5, 60), np.linspace(-0.5, 0.5, 60),
                             np.full(60, -0.3)])
    pts, lab = np.concatenate([pts, ledge]), np.r_[lab, np.zeros(60, np.int64)]
    patch, treads = np.r_[patch, np.zeros(60, bool)], lab > 0
    mask = treads | patch
    blind = order_by_height(pts, mask, c.up)
    assert blind[patch].min() == 1 and blind[treads].min() == 2
    got = order_by_height(pts, mask, c.up, cam_height_m=1.21)
    assert np.array_equal(got[treads], lab[treads]) and not got[patch].any()
    wrong = order_by_height(pts, mask, c.up, cam_height_m=1.2 - 0.17)
    assert not wrong[lab == 1].any()
    with pytest.raises(ValueError, match="cam_height_m"):
        order_by_height(pts, mask, c.up, cam_height_m=float("nan"))
    # the floor near the foot in view: the estimate (the floor's height) confirms a known
    # height 5 cm off (as an IMU up a degree off makes a floor 3 m away) and is used; with
    # the estimate ignored (tolerance 1 mm) the patch, 5 cm from -cam_height_m, is "step 1"
    treads_full = c.labels > 0
    mask = treads_full | _floor_patch(c, -0.45, -0.15)
    got = order_by_height(c.points, mask, c.up, cam_height_m=1.25)
    assert np.array_equal(got[treads_full], c.labels[treads_full]) and not got[~treads_full].any()
    off = order_by_height(c.points, mask, c.up, cam_height_m=1.25, cam_height_tol_m=0.001,
                          max_surface_depth_m=0)  # (the surface check would drop the patch)
    assert off[~treads_full].max() == 1
    with pytest.raises(ValueError, match="cam_height_tol_m"):
        order_by_height(c.points, mask, c.up, cam_height_m=1.2, cam_height_tol_m=-0.1)


def test_two_gaps_one_doubled():
    # treads 1, 3, 4 seen (2 hidden, or a landing): gaps 2r and r; a median would give
    # 1.5 r and number them 1, 2, 3
    c = analytic_stair_cloud(num_steps=4, noise_m=0.003, rng=np.random.default_rng(6))
    keep = c.labels != 2
    lab = c.labels[keep]
    got = order_by_height(c.points[keep], lab > 0, c.up)
    assert np.array_equal(got[lab > 0], lab[lab > 0])


def test_oracle_height_segmenter():
    from simstairs.segmenters import SegmenterError, get_segmenter

    c = analytic_stair_cloud(approach="descending", noise_m=0.004, rng=np.random.default_rng(7))
    seg = get_segmenter("oracle_height")
    got = seg(c.points, up=c.up, labels=c.labels)
    assert np.array_equal(got, order_by_height(c.points, c.labels > 0, c.up))
    assert np.array_equal(got, c.labels)  # an ideal staircase: the truth order
    with pytest.raises(SegmenterError, match="needs ground-truth labels"):
        seg(c.points, up=c.up)


@pytest.mark.parametrize("approach, yaw_deg", [("ascending", 0.0), ("ascending", 35.0),
                                               ("descending", 20.0)])
def test_robot_standing_on_a_tread(approach, yaw_deg):
    # the robot on tread 3 (camera above its centre, 0.5 m up), looking along the stair:
    # its own tread and the ones behind it (below when ascending, above when descending)
    # are the truth's step 0; the next tread ahead is step 1
    sgn = 1.0 if approach == "ascending" else -1.0
    c = analytic_stair_cloud(approach=approach, num_steps=6, floor=False, noise_m=0.003,
                             cam_distance_m=-2.5 * 0.30, cam_height_m=sgn * 3 * 0.17 + 0.5,
                             yaw_deg=yaw_deg, rng=np.random.default_rng(12))
    ahead = c.labels >= 4
    mask = c.labels > 0
    got = order_by_height(c.points, mask, c.up)
    assert np.array_equal(got[ahead], c.labels[ahead] - 3)
    assert not got[~ahead].any()
    # the own-tread check off: the own tread 3 is taken for a step
    off = order_by_height(c.points, mask, c.up, own_margin_m=None)
    assert off[c.labels == 3].min() >= 1


def test_level_far_beyond_the_flight_is_dropped():
    # a flat top (a box, a table: 0.3 m deep, level, called tread) one rise above tread 5
    # but 2 m further on: no stair runs 2 m per step
    c = analytic_stair_cloud(num_steps=5, noise_m=0.003, rng=np.random.default_rng(13))
    rng = np.random.default_rng(14)
    top = np.stack([rng.uniform(3.4, 3.7, 1400), rng.uniform(-0.5, 0.5, 1400),
                    np.full(1400, 6 * 0.17)], axis=1)
    pts = np.concatenate([c.points, _to_cam(c, top)])
    lab = np.concatenate([c.labels, np.zeros(1400, np.int64)])
    box = np.r_[np.zeros(len(c.points), bool), np.ones(1400, bool)]
    got = order_by_height(pts, (lab > 0) | box, c.up)
    assert np.array_equal(got, lab)
    assert order_by_height(pts, (lab > 0) | box, c.up, max_run_m=0)[box].min() == 6


def test_tread_beyond_a_mid_landing_is_kept():
    # treads 1-3, a 1.6 m mid landing (rise 4, not called tread), tread 5 beyond it: tread 3
    # to tread 5 is 1.9 m over two numbers, a plausible run
    c = analytic_stair_cloud(num_steps=5, noise_m=0.003, rng=np.random.default_rng(15))
    pw = _world(c)
    keep = c.labels != 4
    pw, lab = pw[keep], c.labels[keep]
    pw[lab == 5, 0] += 1.3
    got = order_by_height(_to_cam(c, pw), lab > 0, c.up)
    assert np.array_equal(got, lab)


@pytest.mark.parametrize("approach", ["ascending", "descending"])
def test_robot_on_a_tread_not_called_tread(approach):
    # as above, but the robot's own tread 3 is not called tread (the net's step 0): no level
    # holds the camera's foot; stand_height (its points near the foot) splits the flight
    sgn = 1.0 if approach == "ascending" else -1.0
    c = analytic_stair_cloud(approach=approach, num_steps=6, floor=False, noise_m=0.003,
                             cam_distance_m=-2.5 * 0.30, cam_height_m=sgn * 3 * 0.17 + 0.5,
                             rng=np.random.default_rng(16))
    mask = (c.labels > 0) & (c.labels != 3)
    up = c.up / np.linalg.norm(c.up)
    own_h = float(np.median(c.points[c.labels == 3] @ up))
    assert abs(stand_height(c.points[~mask], up) - own_h) < 0.01
    ahead = c.labels >= 4
    got = order_by_height(c.points, mask, c.up)
    assert np.array_equal(got[ahead], c.labels[ahead] - 3) and not got[~ahead].any()
    off = order_by_height(c.points, mask, c.up, stand_split=False)
    assert off[(c.labels == 2) | (c.labels == 1)].max() >= 1  # the treads behind get numbers


@pytest.mark.parametrize("approach", ["ascending", "descending"])
@pytest.mark.parametrize("yaw_deg", [90.0, 105.0])
def test_view_across_the_stair(approach, yaw_deg):
    # the camera 0.5 m before the flight and 1.5 m to its side, looking across it: along
    # the optical axis the treads hardly recede (that read ascending ones as descending);
    # along the going axis they recede from the camera
    c = analytic_stair_cloud(approach=approach, num_steps=5, noise_m=0.003,
                             cam_distance_m=0.5, lateral_m=-1.5, yaw_deg=yaw_deg, floor=False,
                             rng=np.random.default_rng(17))
    mask = c.labels > 0
    got = order_by_height(c.points, mask, c.up)
    assert np.array_equal(got[mask], c.labels[mask]) and not got[~mask].any()


@pytest.mark.parametrize("yaw_deg", [60.0, 90.0])
def test_camera_beside_the_flight_stands_on_no_tread(yaw_deg):
    # the camera 1 m beside the flight's edge, level with tread 3 along it: the foot is
    # within tread 3's extent along the going axis but not across the stair, so no level is
    # the robot's own and all five treads keep their numbers
    c = analytic_stair_cloud(num_steps=5, noise_m=0.003, cam_distance_m=-0.75, lateral_m=-1.5,
                             yaw_deg=yaw_deg, floor=False, rng=np.random.default_rng(18))
    mask = c.labels > 0
    assert np.array_equal(order_by_height(c.points, mask, c.up)[mask], c.labels[mask])
    # without the lateral condition tread 3 is taken for the robot's own
    wide = order_by_height(c.points, mask, c.up, own_lateral_m=10.0)
    assert not wide[c.labels == 3].any()


def test_tread_level_made_deep_by_clutter_is_taken_back():
    # Clutter called tread beside the flight at treads 3's and 6's heights (2 x 1 m, 1.5 m
    # to the side): their levels are too deep for a tread and were dropped whole. The
    # tread is the horizontal component where the flight puts it (tread 3 in a gap of two
    # rises, tread 6 one rise beyond the last kept level); the clutter stays 0.
    rise = 0.17
    c = analytic_stair_cloud(num_steps=6, rise_m=rise, noise_m=0.003, rng=np.random.default_rng(5))
    rng = np.random.default_rng(6)
    clutter = []
    for k in (3, 6):
        clutter.append(np.c_[rng.uniform(-0.5, 1.5, 400), rng.uniform(2.0, 3.0, 400),
                             np.full(400, k * rise) + rng.normal(0, 0.003, 400)])
    pts = np.concatenate([c.points, _to_cam(c, np.concatenate(clutter))])
    truth = np.r_[c.labels, np.zeros(800, dtype=c.labels.dtype)]
    mask = truth > 0
    mask[-800:] = True
    off = order_by_height(pts, mask, c.up, level_cell_m=0)
    assert not off[truth == 3].any() and not off[truth == 6].any()
    got = order_by_height(pts, mask, c.up)
    assert np.array_equal(got[truth > 0], truth[truth > 0])
    assert not got[-800:].any()
    # far from where the flight puts a tread, a component is not taken
    shifted = pts.copy()
    w = _world(c, shifted[truth == 3]) + [0.0, 0.6, 0.0]
    shifted[truth == 3] = _to_cam(c, w)
    assert not order_by_height(shifted, mask, c.up, flight_tol=0.5)[truth == 3].any()
    with pytest.raises(ValueError, match="flight_tol must be >= 0"):
        order_by_height(pts, mask, c.up, flight_tol=-1.0)
    with pytest.raises(ValueError, match="level_cell_m must be >= 0"):
        order_by_height(pts, mask, c.up, level_cell_m=float("nan"))


@pytest.mark.parametrize("approach", ["ascending", "descending"])
def test_known_camera_height_keeps_only_levels_ahead(approach):
    # A level on the wrong side of the known stand surface called tread: a rail top 0.7 m
    # above the landing of a descent, a pit floor patch 0.3 m below the floor of an ascent
    # (both tread-sized, beside the flight). It is no step the robot approaches.
    c = analytic_stair_cloud(approach=approach, noise_m=0.003, rng=np.random.default_rng(7))
    rng = np.random.default_rng(8)
    z = 0.7 if approach == "descending" else -0.3
    junk = np.c_[rng.uniform(-0.6, -0.1, 300), rng.uniform(0.8, 1.0, 300), np.full(300, z)]
    pts = np.concatenate([c.points, _to_cam(c, junk)])
    truth = np.r_[c.labels, np.zeros(300, dtype=c.labels.dtype)]
    mask = truth > 0
    mask[-300:] = True
    got = order_by_height(pts, mask, c.up, cam_height_m=1.2)
    assert np.array_equal(got[truth > 0], truth[truth > 0]) and not got[-300:].any()
    off = order_by_height(pts, mask, c.up, cam_height_m=1.2, ahead_only=False)
    assert off[-300:].any()


def test_minor_extent_ignores_a_few_far_points():
    from simstairs.geometry.footprint import minor_extent_2d as _minor_extent_2d

    rng = np.random.default_rng(9)
    tread = np.c_[rng.uniform(0, 0.3, 500), rng.uniform(-1.0, 1.0, 500)]  # 0.3 m deep
    stray = np.c_[rng.uniform(6, 8, 10), rng.uniform(5, 7, 10)]           # 2 % far away
    assert 0.25 < _minor_extent_2d(tread) < 0.3
    assert 0.25 < _minor_extent_2d(np.concatenate([tread, stray])) < 0.35


def test_level_off_the_step_grid_is_left_out():
    # A patch of clutter at half a rise above tread 1, called tread, 1 m beside the flight
    # and level with tread 4 along it: the level gaps read r/2, r/2, r, r, r. Numbered by
    # consecutive gaps, the patch took a number and pushed every tread above it one on
    # (and the half-rise numbering put it 1.35 m from tread 1 per number, beyond
    # max_run_m, so tread 1 was dropped as a far end). On the grid of whole rises from
    # tread 1 it sits half-way: not a step, and the treads keep their own numbers.
    c = analytic_stair_cloud(noise_m=0.002, rng=np.random.default_rng(31))
    up = c.up / np.linalg.norm(c.up)
    t1, t4 = c.points[c.labels == 1], c.points[c.labels == 4]
    lateral = c.R_true[0]
    patch = t1[:300] + 0.085 * up + 1.0 * lateral + (t4.mean(0) - t1.mean(0)) @ c.R_true[2] \
        * c.R_true[2]
    pts = np.concatenate([c.points, patch])
    mask = np.concatenate([c.labels > 0, np.ones(300, bool)])
    truth = np.concatenate([c.labels, np.zeros(300, np.int16)])
    np.testing.assert_array_equal(order_by_height(pts, mask, c.up), truth)
    # a true tread beside a missed one (gaps r, r, 2r, r) keeps its number
    keep = c.labels != 4
    np.testing.assert_array_equal(order_by_height(c.points[keep], c.labels[keep] > 0, c.up),
                                  c.labels[keep])


def test_rise_on_grid_and_step_numbers():
    from simstairs.ordering import rise_on_grid, step_numbers

    # a far flight whose levels noise split: near gaps the rise (0.13), far ones ~0.09.
    # Fractions of the rise under StairPriors.rise_m are no candidates; the rise that takes
    # the most grid slots with the fewest empty ones leaves no level without a number
    gaps = np.array([0.143, 0.131, 0.127, 0.13, 0.151, 0.093, 0.104, 0.082, 0.088, 0.095,
                     0.097, 0.098, 0.07])
    numbers, rise = step_numbers(np.concatenate([[0.0], np.cumsum(gaps)]))
    assert PRIORS.rise_m[0] <= rise <= 0.13
    assert (numbers >= 1).sum() >= 10 and (np.diff(numbers[numbers > 0]) >= 1).all()
    # a regular flight with one missed tread: the rise, and the skipped number
    numbers, rise = step_numbers(np.array([0.0, 0.17, 0.51, 0.68]))
    np.testing.assert_array_equal(numbers, [1, 2, 4, 5])
    assert rise == pytest.approx(0.17)
    # a descent's levels in step order (falling): the same numbers
    np.testing.assert_array_equal(step_numbers(-np.array([0.0, 0.17, 0.51, 0.68]))[0],
                                  [1, 2, 4, 5])
    # a clutter level half-way up a rise: half the rise takes one more slot but leaves two
    # empty, so the rise is not halved, and the level is no step (with one tread fewer, a
    # half rise with a missed tread explains the levels as well: heights cannot tell)
    assert rise_on_grid(np.array([0.17, 0.255, 0.34, 0.51])) == pytest.approx(0.17)
    np.testing.assert_array_equal(step_numbers(np.array([0.0, 0.17, 0.255, 0.34, 0.51]))[0],
                                  [1, 2, 0, 3, 4])
    # a floor and a table (one level 0.7 m up): no two surfaces one rise apart, no stairs
    assert rise_on_grid(np.array([0.7])) is None
    assert rise_on_grid(np.array([])) is None
    assert step_numbers(np.array([]))[0].size == 0
    # all gaps under the least rise (not a stair): no rise, levels numbered one apart
    numbers, rise = step_numbers(np.array([0.0, 0.02, 0.04, 0.06]))
    assert rise is None
    np.testing.assert_array_equal(numbers, [1, 2, 3, 4])


def test_first_tread_with_its_riser_below_is_kept_without_ground():
    # no floor in view and nothing known of the ground: tread 1 stays a step, its riser
    # lies below it (a floor strip has nothing below it: test_floor_called_tread_is_not_a_step)
    c = analytic_stair_cloud(noise_m=0.003, floor=False, rng=np.random.default_rng(12))
    treads = c.labels > 0
    assert stand_height(c.points[~treads], c.up / np.linalg.norm(c.up)) is None
    assert np.array_equal(order_by_height(c.points, treads, c.up), c.labels)
