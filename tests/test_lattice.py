"""The global staircase fit (simstairs.modeling.lattice) on exact and perturbed lattices."""

from __future__ import annotations

import numpy as np
import pytest

from simstairs.modeling import fit_lattice

H, D = 0.17, 0.29


def _flight(n, noise=0.0, seed=0):
    rng = np.random.default_rng(seed)
    n = np.asarray(n)
    return (n * H + rng.normal(0, noise, n.size), 0.1 + n * D + rng.normal(0, noise, n.size))


def test_exact_flight_and_standard_errors():
    t, s = _flight(range(6), noise=0.004)
    f = fit_lattice(t, s)
    assert f.n.tolist() == list(range(6)) and f.cue == "nosing" and not f.rejected
    assert abs(f.h_m - H) < 3 * f.h_se_m + 1e-3 and abs(f.d_m - D) < 3 * f.d_se_m + 2e-3
    assert 0 < f.h_se_m < 0.003 and 0 < f.d_se_m < 0.005


def test_a_missed_tread_is_a_gap_not_a_step():
    t, s = _flight([0, 1, 3, 4])
    f = fit_lattice(t, s)
    assert f.n.tolist() == [0, 1, 3, 4]
    assert abs(f.h_m - H) < 1e-9 and abs(f.d_m - D) < 1e-9


def test_two_treads_two_rises_apart_the_going_prior_decides():
    # 2h = 0.34 m is no rise (StairPriors.rise_m) and 2d no going: one missed tread
    t, s = _flight([0, 2])
    f = fit_lattice(t, s)
    assert f.n.tolist() == [0, 2] and abs(f.h_m - H) < 1e-9 and abs(f.d_m - D) < 1e-9
    # a low, shallow stair: 2h and 2d are both plausible, the fewer gaps win (the limit)
    g = fit_lattice(np.array([0.0, 0.24]), np.array([0.0, 0.44]))
    assert g.n.tolist() == [0, 1] and abs(g.h_m - 0.24) < 1e-9


def test_off_lattice_and_duplicate_treads_are_rejected_with_a_reason():
    t, s = _flight(range(5))
    t = np.r_[t, 0.5 * H + 0.03, 2 * H + 0.002]  # a table top; a second piece of tread 2
    s = np.r_[s, 0.4, s[2] + 0.01]
    f = fit_lattice(t, s, weights=np.r_[np.full(5, 500), 200, 50])
    why = dict(f.rejected)
    assert "off the lattice" in why[5] and "same lattice step as tread 2" in why[6]
    assert f.n[:5].tolist() == list(range(5)) and f.n[5] == -1 and f.n[6] == -1
    assert abs(f.h_m - H) < 1e-6 and abs(f.d_m - D) < 0.003


def test_a_partly_seen_tread_leaves_only_the_depth():
    t, s = _flight(range(4))
    s[2] += 0.15  # its nosing is gone: the cut is half a going further
    f = fit_lattice(t, s)
    assert f.height_inlier.all() and f.depth_inlier.tolist() == [True, True, False, True]
    assert abs(f.d_m - D) < 1e-9


def test_risers_and_back_edges_are_series_of_their_own():
    t, s = _flight(range(3))
    s[1] = np.nan  # one nosing not seen
    risers = np.c_[(np.arange(3) - 0.5) * H, 0.1 - 0.02 + np.arange(3) * D]
    backs = 0.1 + np.arange(3) * D + D + 0.02
    f = fit_lattice(t, s, backs=backs, risers=risers)
    assert f.cue == "nosing+riser+back" and f.riser_inlier.all() and f.back_inlier.all()
    assert abs(f.d_m - D) < 1e-9


def test_no_answer_and_bad_input():
    assert fit_lattice([0.1], [0.2]).h_m is None
    assert fit_lattice([0.0, 0.05], [0.0, 0.3]).h_m is None  # 5 cm: under any rise (the prior)
    f = fit_lattice([0.0, H], None)
    assert abs(f.h_m - H) < 1e-9 and f.d_m is None and f.cue == "none"
    with pytest.raises(ValueError, match="one entry per height"):
        fit_lattice([0.0, H, 2 * H], [0.0, D])


def test_without_the_going_check_the_best_rise_stands():
    # two treads a rise apart whose nosings lie 0.9 m apart along the axis (a turning flight:
    # no going of the prior): the check halves the rise to find a going; without it, no
    from simstairs.modeling.lattice import fit_lattice

    t, s = np.array([0.0, 0.18]), np.array([0.0, 0.9])
    assert fit_lattice(t, s).h_m == pytest.approx(0.09)
    assert fit_lattice(t, s, check_going=False).h_m == pytest.approx(0.18)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_riser_read_at_its_foot_not_at_the_slab_front_above(sign):
    # corrected frame (x across, -y up, z along the flight); levels 0 and 1 a rise of
    # 0.17 m apart (in step order: up for an ascent, down for a descent); the riser between
    # them at z = 1.0 over its whole height, and the front face of a 7 cm thick tread above,
    # a 3 cm nosing ahead of it, with more points: the cue is the riser's
    from simstairs.modeling.model import _riser_cues

    rng = np.random.default_rng(0)
    h, t0 = 0.17, 0.4
    low = min(sign * t0, sign * (t0 + h))  # the lower level's height
    riser = np.c_[rng.uniform(-0.5, 0.5, 300), -(low + rng.uniform(0.0, h, 300)),
                  np.full(300, 1.0)]
    front = np.c_[rng.uniform(-0.5, 0.5, 600), -(low + rng.uniform(h - 0.07, h, 600)),
                  np.full(600, 0.97)]
    got = _riser_cues(np.concatenate([riser, front]), sign, t0, h, 1, (-0.5, 0.5), 30)
    assert got.shape == (1, 2) and abs(got[0, 1] - 1.0) < 0.005
    assert got[0, 0] == pytest.approx(t0 + 0.5 * h)


def test_a_gap_one_riser_face_spans_is_one_rise():
    # Two winder treads seen from the foot (kinds case: winder, scene 0, view 1): their
    # centres lie 0.87 m apart along the riser's normal (a winder's outer going), so the
    # going check read the 0.196 m rise as two of 0.098 with an empty position between.
    # The riser between them is one vertical face spanning the whole height difference: one
    # rise, whatever the going (which then lies outside StairPriors.going_m: no depth).
    from simstairs.eval.truth import frame_truth
    from simstairs.modeling import model_stairs
    from simstairs.procgen.spec import StairRanges, sample_spec
    from simstairs.procgen.truth import stair_truth
    from simstairs.sensor.config import sensor_preset
    from simstairs.sensor.pipeline import render_cloud
    from simstairs.sensor.viewpoint import ViewpointConfig, sample_viewpoint

    spec = sample_spec(StairRanges(kind_weights={"winder": 1.0}, num_steps=[5, 10]),
                       np.random.default_rng([0, 7, 0, 0]))
    rng = np.random.default_rng([0, 8, 0, 0, 1])
    vp = sample_viewpoint(stair_truth(spec), ViewpointConfig(
        approach_weights={"ascending": 1.0}, height_m=[0.8, 1.4], distance_m=[0.8, 2.0]), rng)
    cloud, renderer = render_cloud(spec, vp, sensor_preset("clean"), 10000, rng)
    renderer.close()
    treads = [k for k in np.unique(cloud.label) if k > 0 and (cloud.label == k).sum() >= 30]
    assert len(treads) == 2
    truth = frame_truth(cloud, 30)
    assert truth.step_height_m > 0.18
    m = model_stairs(cloud.points, cloud.label)
    assert m.step_height_m == pytest.approx(truth.step_height_m, abs=3e-3)
    assert list(m.fit.n[m.fit.height_inlier]) == [0, 1]


def test_a_face_outside_the_gap_does_not_join_two_rises():
    # Treads 1 and 3 labelled, tread 2 missed (core modeling, no completion): a gap of two
    # rises. A vertical face in front of tread 1 spanning both rises (a box front, a wall
    # across the view) is no riser between them: the gap stays two rises. Without the
    # bound along the flight it read as one rise of 0.24 m (a val frame's clutter did so).
    from simstairs.modeling import ModelingConfig, model_stairs
    from simstairs.testing.synthetic import analytic_stair_cloud

    cfg = ModelingConfig(refine=[])
    c = analytic_stair_cloud(rise_m=0.12, going_m=0.32, num_steps=4, noise_m=0.001,
                             rng=np.random.default_rng(3))
    up = c.up / np.linalg.norm(c.up)
    lab = np.where(np.isin(c.labels, [1, 3]), c.labels, 0)
    rng = np.random.default_rng(0)
    across, height = rng.uniform(-0.3, 0.3, 600), rng.uniform(0.01, 0.23, 600)
    face = (c.points[c.labels == 1].mean(axis=0) - 0.45 * c.R_true[2]
            + across[:, None] * c.R_true[0] + height[:, None] * up)
    m = model_stairs(np.concatenate([c.points, face]),
                     np.concatenate([lab, np.zeros(600, lab.dtype)]), up=c.up, cfg=cfg)
    assert m.step_height_m == pytest.approx(0.12, abs=2e-3)
    assert list(m.fit.n[m.fit.height_inlier]) == [0, 2]


def test_tread_edges_are_read_where_the_flight_runs():
    # Failure-mode suite, seed 0, d455 camera, clean sensor, view 3, 5 % label flips: points
    # flipped to a tread's label beside the flight (floor, walls) set that tread's nosing and
    # back edge, and the going came out 0.177 m for 0.394. Read across the other treads'
    # joint width only, the edges are the stair's own.
    from simstairs.eval.failures import CORRUPTIONS, FailureConfig, _draw_clouds, _tilted
    from simstairs.eval.metrics import frame_errors
    from simstairs.eval.truth import frame_truth
    from simstairs.modeling import model_stairs

    cfg = FailureConfig(seed=0, views_per_camera=4)
    ci = [c.name for c in cfg.cameras].index("d455")
    si = list(cfg.sensors).index("clean")
    renderer = None
    for vi, cloud, vp, renderer in _draw_clouds(cfg, "clean", cfg.cameras[ci],
                                                np.random.default_rng([0, ci, si]), renderer):
        if vi == 3:
            break
    renderer.close()
    krng = np.random.default_rng([0, ci, si, vi, len("flips_5pct")])
    lab = CORRUPTIONS["flips_5pct"](cloud.label.astype(np.int64), cloud, krng)
    m = model_stairs(cloud.points, lab, rng=np.random.default_rng(0),
                     up=_tilted(cloud.up_cam, 1.0, krng), camera_frame=True,
                     cam_height_m=float(vp.height_m))
    fe = frame_errors(m, frame_truth(cloud, 30))
    assert fe["depth_error_m"] < 0.01 and fe["height_error_m"] < 0.01
