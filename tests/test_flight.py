"""The flight's shape (straight, turning, curved) and the walkline going of a spiral."""

import numpy as np
import pytest

from simstairs.modeling import model_stairs
from simstairs.modeling.flight import flight_shape, straight_runs
from simstairs.testing.synthetic import analytic_stair_cloud, spiral_treads, spiral_walkline

UP = np.array([0.0, 0.0, 1.0])


@pytest.mark.parametrize("turn_deg,handedness", [(22.5, 1), (30.0, -1), (15.0, 1)])
def test_spiral_is_curved_with_its_walkline_going(turn_deg, handedness):
    pts, lab = spiral_treads(turn_deg=turn_deg, handedness=handedness, noise_m=0.002,
                             rng=np.random.default_rng(3))
    m = model_stairs(pts, lab, up=UP, camera_frame=False, rng=np.random.default_rng(0))
    radius, going = spiral_walkline(0.3, 1.1, turn_deg)
    assert m.flight.kind == "curved"
    assert abs(m.flight.turn_deg_per_step) == pytest.approx(turn_deg, abs=1.5)
    assert m.step_height_m == pytest.approx(0.18, abs=0.003)
    # the going along the walkline halfway between the treads' ends (within 10 mm)
    assert m.step_depth_m == pytest.approx(going, abs=0.010)
    assert m.flight.walkline_radius_m == pytest.approx(radius, abs=0.02)
    assert m.to_json_dict()["flight"]["kind"] == "curved"


def test_spiral_treads_seen_in_part_add_to_one_tread():
    # each tread shows a different radial band (inner, middle, outer part, then whole ones
    # cut at the far end): their centres lie off the walkline, but turned back about the
    # axis by their step's turn they cover one tread, inner to outer end
    turn = 22.5
    pts, lab = spiral_treads(turn_deg=turn, noise_m=0.002, points_per_tread=2000,
                             rng=np.random.default_rng(7))
    r = np.hypot(pts[:, 0], pts[:, 1])
    bands = {1: (0.3, 0.6), 2: (0.5, 0.85), 3: (0.75, 1.1), 4: (0.3, 0.9), 5: (0.4, 1.1),
             6: (0.3, 0.8)}
    keep = np.array([bands[k][0] <= x <= bands[k][1] for k, x in zip(lab, r)])
    m = model_stairs(pts[keep], lab[keep], up=UP, camera_frame=False,
                     rng=np.random.default_rng(0))
    radius, going = spiral_walkline(0.3, 1.1, turn)
    assert m.flight.kind == "curved"
    assert m.flight.walkline_radius_m == pytest.approx(radius, abs=0.02)
    assert m.step_depth_m == pytest.approx(going, abs=0.010)


@pytest.mark.parametrize("turn_deg", [18.0, 30.0])
def test_two_consecutive_spiral_treads_give_the_walkline_going(turn_deg):
    # two treads in view: too few for a steady turn, but consecutive ones that turn have
    # no landing between them (a spiral's or a winder's); the axis starts where the chord
    # between their centres subtends the nosings' turn
    pts, lab = spiral_treads(num_treads=2, turn_deg=turn_deg, noise_m=0.002,
                             points_per_tread=4000, rng=np.random.default_rng(5))
    m = model_stairs(pts, lab, up=UP, camera_frame=False, rng=np.random.default_rng(0))
    radius, going = spiral_walkline(0.3, 1.1, turn_deg)
    assert m.flight.kind == "curved" and "nosings turn" in m.flight.why
    assert abs(m.flight.turn_deg_per_step) == pytest.approx(turn_deg, abs=3.0)
    assert m.step_depth_m == pytest.approx(going, abs=0.010)
    assert m.flight.walkline_radius_m == pytest.approx(radius, abs=0.02)


def test_two_treads_across_a_landing_are_not_curved():
    # an L-turn seen as its last tread before the landing and the first after it: the
    # landing uses up a number, so they are no consecutive pair
    rng = np.random.default_rng(6)
    r, g, w = 0.17, 0.3, 1.0
    a = _rect(rng, 600, (0.0, g), (-w / 2, w / 2), r)
    b = _rect(rng, 600, (g + w, 2 * g + w), (w / 2, w / 2 + g), 3 * r)
    b = np.c_[g + w + (b[:, 1] - w / 2), b[:, 0] - (g + w) + w / 2 + 0.0, b[:, 2]]
    m = model_stairs(np.r_[a, b], np.repeat([1, 3], 600), up=UP, camera_frame=False,
                     rng=np.random.default_rng(0))
    assert m.flight.kind != "curved"


def test_straight_flight_is_straight_and_unchanged():
    c = analytic_stair_cloud(noise_m=0.002, yaw_deg=20, rng=np.random.default_rng(1))
    m = model_stairs(c.points, c.labels, rng=np.random.default_rng(0))
    assert m.flight.kind == "straight"
    assert m.step_depth_m == pytest.approx(0.30, abs=0.005)


def _rect(rng, n, x, y, z):
    return np.c_[rng.uniform(*x, n), rng.uniform(*y, n), np.full(n, z)]


def test_l_and_u_turns_are_turning():
    rng = np.random.default_rng(4)
    r, g, w = 0.17, 0.3, 1.0
    # L-turn: treads 1-3 along +x, a landing, treads 4-6 along +y beside it
    first = [_rect(rng, 600, ((k - 1) * g, k * g), (-w / 2, w / 2), k * r) for k in (1, 2, 3)]
    second = [_rect(rng, 600, (3 * g, 3 * g + w), (w / 2 + (j - 1) * g, w / 2 + j * g),
                    (4 + j) * r) for j in (1, 2, 3)]
    pts = np.concatenate(first + second)
    lab = np.repeat(np.arange(1, 7), 600)
    m = model_stairs(pts, lab, up=UP, camera_frame=False, rng=np.random.default_rng(0))
    assert m.flight.kind == "turning" and "direction" in m.flight.why
    assert not m.flight.turns_back and m.flight.flight_goings_m is None
    # U-turn: treads 1-3 along +x, a half landing, treads 4-6 back along -x beside them
    back = [_rect(rng, 600, ((3 - j) * g, (4 - j) * g), (w / 2 + 0.1, 1.5 * w + 0.1),
                  (4 + j) * r) for j in (1, 2, 3)]
    pts = np.concatenate(first + back)
    m = model_stairs(pts, lab, up=UP, camera_frame=False, rng=np.random.default_rng(0))
    assert m.flight.kind == "turning" and "back" in m.flight.why and m.flight.turns_back
    # each straight flight fitted on its own, the second in the frame turned half round
    goings = m.flight.flight_goings_m
    assert len(goings) == 2 and all(v == pytest.approx(g, abs=0.005) for v in goings)
    assert m.to_json_dict()["flight"]["flight_goings_m"] == pytest.approx(list(goings))
    assert m.step_depth_m == pytest.approx(g, abs=0.005)


def test_straight_runs_split_at_gaps_and_where_the_flight_turns_back():
    # forward positions of treads 1, 2, (landing 3), 4, 5, 6: the second piece runs back
    runs = straight_runs(np.array([0.0, 0.3, 1.0, 0.7, 0.4]), np.array([1, 2, 4, 5, 6]))
    assert [r.tolist() for r, _ in runs] == [[0, 1], [2, 3, 4]]
    assert [back for _, back in runs] == [False, True]
    # no gap: the piece ends where the treads turn back; the input order does not matter
    runs = straight_runs(np.array([0.3, 0.0, 0.3, 0.6, 0.0]), np.array([4, 1, 2, 3, 5]))
    assert [r.tolist() for r, _ in runs] == [[1, 2, 3], [0, 4]]
    assert [back for _, back in runs] == [False, True]
    # a single tread between two gaps is no piece
    assert [r.tolist() for r, _ in straight_runs(np.array([0.0, 0.3, 0.9]),
                                                 np.array([1, 2, 5]))] == [[0, 1]]


def test_treads_cut_by_the_border_have_no_direction():
    # three radial treads 12 deg apart on a 2 m circle: curved; the same footprints marked
    # cut by the image border (a narrow view cuts straight treads ever more obliquely, about
    # the camera's foot) say nothing
    rng = np.random.default_rng(5)
    xz, cen = [], []
    for k in range(3):
        a = np.radians(12.0 * k)
        t = np.c_[rng.uniform(-0.5, 0.5, 300), rng.uniform(-0.1, 0.1, 300)]
        rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        c = 2.0 * np.array([np.cos(a), np.sin(a)])
        xz.append(t @ rot.T + c)
        cen.append(c)
    cen, idx = np.array(cen), np.arange(1, 4)
    curved = flight_shape(xz, cen, idx, 0.3)
    assert curved.kind == "curved" and curved.walkline_radius_m == pytest.approx(2.0, abs=0.1)
    assert curved.walkline_going_m == pytest.approx(2.0 * np.radians(12.0), rel=0.05)
    cut = flight_shape(xz, cen, idx, 0.3, np.zeros(3, bool))
    assert cut.kind == "straight" and "direction" in cut.why
