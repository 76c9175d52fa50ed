"""simstairs.procgen: geometry and truth against the spec, analytically (the spec is the
oracle)."""

from __future__ import annotations

import json
import math
import random

import mujoco
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from simstairs.procgen.geometry import FLOOR, RISER, SIDE, TREAD, build_geometry
from simstairs.procgen.mesh import export_mesh, scene_mesh
from simstairs.procgen.mjcf import compile_model, labels_from_model, write_mjcf
from simstairs.procgen.spec import SpecError, StairRanges, StairSpec, regular_spec, sample_spec
from simstairs.procgen.truth import StairTruth, stair_truth

seeds = st.integers(min_value=0, max_value=2**32 - 1)
FAST = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _in_stair_frame(geom, pts):
    T = np.linalg.inv(geom.T_world_stair)
    return pts @ T[:3, :3].T + T[:3, 3]


def _boxes(geom, kind):
    return [b for b in geom.boxes if b.name.startswith(kind + "_")]


@FAST
@given(seed=seeds)
def test_tread_heights_goings_width_and_normals_match_spec(seed):
    spec = sample_spec(StairRanges(), np.random.default_rng(seed))
    geom = build_geometry(spec)
    treads = {b.step: b for b in _boxes(geom, "tread")}
    # one tread slab per non-landing step, nothing else labelled as a tread
    assert sorted(treads) == list(spec.tread_steps)
    cum = np.cumsum(spec.rises_m)
    for k, b in treads.items():
        top = _in_stair_frame(geom, (b.center + b.half[2] * b.R[:, 2])[None])[0]
        # the slab's top-face centre is at the cumulative rise, within the slope's lever arm
        lever = abs(math.tan(spec.tread_slopes_rad[k - 1])) * b.half[0] + 1e-9
        assert abs(top[2] - cum[k - 1]) <= lever
        assert b.half[1] * 2 == pytest.approx(spec.width_m, abs=1e-12)
        # one plane per step, normal = +z tilted by exactly the spec's slope
        cos = float(b.R[:, 2] @ np.array([0, 0, 1.0]))
        assert math.acos(min(1.0, cos)) == pytest.approx(abs(spec.tread_slopes_rad[k - 1]), abs=1e-9)
    truth = stair_truth(spec)
    np.testing.assert_allclose(truth.rise_m, spec.rises_m, atol=1e-12)
    np.testing.assert_allclose(truth.tread_center[:, 2] - truth.T_frame_stair[2, 3], cum, atol=1e-9)
    for k in spec.tread_steps:
        np.testing.assert_allclose(truth.going_m[k - 1], spec.goings_m[k - 1], atol=1e-12)
        c = truth.tread_corners[k - 1]
        assert np.linalg.norm(c[1] - c[0]) == pytest.approx(spec.width_m, abs=1e-9)
        # the rectangle runs from the nosing edge to the next riser face: going + nosing long
        assert np.linalg.norm(c[3] - c[0]) == pytest.approx(spec.goings_m[k - 1] + spec.nosing_m, abs=1e-9)
        n = truth.tread_normal[k - 1]
        np.testing.assert_allclose(np.abs(c @ n - truth.tread_offset[k - 1]), 0, atol=1e-9)


@FAST
@given(seed=seeds)
def test_risers_vertical_or_absent(seed):
    spec = sample_spec(StairRanges(open_riser_prob=0.5), np.random.default_rng(seed))
    geom = build_geometry(spec)
    risers = _boxes(geom, "riser")
    truth = stair_truth(spec)
    if spec.open_risers:
        assert risers == [] and not truth.has_riser.any()
        assert not any(b.cls_top == RISER or b.cls_sides == RISER for b in geom.boxes)
        return
    assert sorted(b.step for b in risers) == list(range(1, spec.num_steps + 1))
    for b in risers:
        assert abs(b.R[2, 2]) == pytest.approx(1.0, abs=1e-12)  # box z axis is vertical
        # the riser's front face lies on the truth riser plane
        k = b.step
        front = b.center - b.half[0] * b.R[:, 0]
        n, d = truth.riser_normal[k - 1], truth.riser_offset[k - 1]
        assert abs(n[2]) < 1e-12
        assert front @ n - d == pytest.approx(0.0, abs=1e-9)


def test_straight_straight_nosing_positions():
    spec = regular_spec(num_steps=6, rise_m=0.15, going_m=0.28, nosing_m=0.03)
    truth = stair_truth(spec)
    for k in range(1, 6):
        nosing_edge_x = truth.tread_corners[k - 1, 0, 0]
        assert nosing_edge_x == pytest.approx((k - 1) * 0.28 - 0.03, abs=1e-12)
    assert truth.is_landing.tolist() == [False] * 5 + [True]
    assert truth.tread_center[-1, 2] == pytest.approx(0.9)


@pytest.mark.parametrize("kind", ["straight_landing", "l_turn"])
def test_landing_placement(kind):
    spec = regular_spec(num_steps=8, kind=kind, mid_landing_after=3, mid_landing_depth_m=1.1,
                        turn="right", top_landing_depth_m=1.5)
    truth = stair_truth(spec)
    assert truth.is_landing.tolist() == [False, False, True, False, False, False, False, True]
    mid = truth.tread_corners[2]
    assert truth.tread_center[2, 2] == pytest.approx(3 * 0.17)
    depth = 1.1 if kind == "straight_landing" else spec.width_m
    assert np.linalg.norm(mid[3] - mid[0]) == pytest.approx(depth + spec.nosing_m)
    top = truth.tread_corners[7]
    assert np.linalg.norm(top[3] - top[0]) == pytest.approx(1.5 + spec.nosing_m)
    a = truth.ascent_dir
    if kind == "l_turn":
        np.testing.assert_allclose(a[3], [0, -1, 0], atol=1e-12)  # right turn from +x
        # the second flight starts at the landing's side edge, centred on the landing
        first2 = truth.tread_corners[3]
        assert first2[:, 0].mean() == pytest.approx(2 * 0.30 + 0.5 * spec.width_m, abs=1e-9)
    else:
        np.testing.assert_allclose(a, np.tile([1.0, 0, 0], (8, 1)), atol=1e-12)
        assert truth.tread_corners[3, 0, 0] == pytest.approx(2 * 0.30 + 1.1 - spec.nosing_m)
    geom = build_geometry(spec)
    landings = _boxes(geom, "landing")
    assert len(landings) == 2 and all(b.cls_top == FLOOR for b in landings)


@FAST
@given(seed=seeds)
def test_mj_ray_down_hits_each_tread_at_truth_height(seed):
    spec = sample_spec(StairRanges(), np.random.default_rng(seed))
    geom = build_geometry(spec)
    truth = stair_truth(spec)
    model, labels = compile_model(geom)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    gid = np.zeros(1, np.int32)
    for i, k in enumerate(truth.step_index):
        c = truth.tread_center[i]
        dist = mujoco.mj_ray(model, data, c + [0, 0, 0.5], np.array([0, 0, -1.0]), None, 1, -1, gid)
        assert 0.5 - dist == pytest.approx(0.0, abs=1e-6)
        if truth.is_landing[i]:
            assert labels.cls_top[gid[0]] == FLOOR
        else:
            assert labels.cls_top[gid[0]] == TREAD and labels.step[gid[0]] == k


def test_mjcf_round_trip(tmp_path):
    spec = sample_spec(StairRanges(), np.random.default_rng(11))
    geom = build_geometry(spec)
    model, labels = compile_model(geom)
    xml = write_mjcf(geom, tmp_path)
    reloaded = mujoco.MjModel.from_xml_path(str(xml))
    assert reloaded.ngeom == model.ngeom == len(geom.boxes)
    again = labels_from_model(reloaded)
    assert again.names == labels.names
    np.testing.assert_array_equal(again.cls_top, labels.cls_top)
    np.testing.assert_array_equal(again.cls_sides, labels.cls_sides)
    np.testing.assert_array_equal(again.step, labels.step)
    np.testing.assert_array_equal(again.material, labels.material)
    table = json.loads((tmp_path / "geom_labels.json").read_text())
    assert [r["name"] for r in table] == list(labels.names)
    np.testing.assert_allclose(reloaded.geom_size, model.geom_size, atol=1e-12)
    np.testing.assert_allclose(reloaded.geom_pos, model.geom_pos, atol=1e-12)
    np.testing.assert_allclose(reloaded.geom_quat, model.geom_quat, atol=1e-12)


def test_mesh_face_labels_and_export(tmp_path):
    spec = regular_spec(num_steps=4, open_risers=False)
    geom = build_geometry(spec)
    mesh = scene_mesh(geom)
    lab = mesh.metadata["face_labels"]
    assert len(lab["cls"]) == len(mesh.faces) == 12 * len(geom.boxes)
    tread_faces = (lab["cls"] == TREAD)
    # each tread slab contributes its two top triangles, facing up
    assert tread_faces.sum() == 2 * 3
    assert np.all(mesh.face_normals[tread_faces][:, 2] > 0.999)
    np.testing.assert_array_equal(np.unique(lab["step"][tread_faces]), [1, 2, 3])
    assert (lab["cls"] == SIDE).sum() == 10 * 3
    import trimesh

    for fmt in ("ply", "obj", "glb"):
        p = export_mesh(geom, tmp_path / f"m.{fmt}")
        loaded = trimesh.load(p, force="mesh")
        assert len(loaded.faces) == len(mesh.faces)
        side = np.load(str(p) + ".labels.npz")
        np.testing.assert_array_equal(side["cls"], lab["cls"])
    with pytest.raises(ValueError, match="stl"):
        export_mesh(geom, tmp_path / "m.stl")


def _scene_bytes(seed):
    spec = sample_spec(StairRanges(), np.random.default_rng(seed))
    geom = build_geometry(spec)
    mesh = scene_mesh(geom)
    return (json.dumps(spec.to_dict()), mesh.vertices.tobytes(), mesh.faces.tobytes(),
            json.dumps(stair_truth(spec).to_dict()))


def test_same_seed_same_bytes_despite_global_random_state():
    a = _scene_bytes(123)
    np.random.seed(999)
    random.seed(5)
    np.random.random(1000)
    b = _scene_bytes(123)
    assert a == b
    assert _scene_bytes(124) != a


def test_spec_and_truth_dict_round_trip():
    spec = sample_spec(StairRanges(clutter_prob=1.0), np.random.default_rng(3))
    assert StairSpec.from_dict(json.loads(json.dumps(spec.to_dict()))) == spec
    truth = stair_truth(spec)
    back = StairTruth.from_dict(json.loads(json.dumps(truth.to_dict())))
    np.testing.assert_allclose(back.tread_corners, truth.tread_corners)


@pytest.mark.parametrize("field,value,match", [
    ("rise_m", -0.1, "rise_m"),
    ("rise_m", 0.0, "rise_m"),
    ("num_steps", 0, "num_steps"),
    ("nosing_m", 0.35, "nosing_m"),
    ("going_m", float("nan"), "going_m"),
    ("width_m", float("inf"), "width_m"),
    ("kind", "spiral", "kind"),
    ("side_walls", "top", "side_walls"),
    ("tread_material", "cheese", "tread_material"),
])
def test_bad_specs_name_field_and_value(field, value, match):
    kw = regular_spec(num_steps=4).to_dict()
    kw[field] = value
    if field == "num_steps":
        kw.update(rises_m=[], goings_m=[], tread_slopes_rad=[])
    with pytest.raises(SpecError, match=match) as e:
        StairSpec.from_dict(kw)
    assert repr(value)[:4] in str(e.value) or str(value) in str(e.value)


def test_bad_per_step_arrays():
    kw = regular_spec(num_steps=4).to_dict()
    kw["rises_m"] = [0.17, 0.17, -0.01, 0.17]
    with pytest.raises(SpecError, match="rises_m.*entry 3"):
        StairSpec.from_dict(kw)
    kw = regular_spec(num_steps=4).to_dict()
    kw["goings_m"] = [0.3, 0.3]
    with pytest.raises(SpecError, match="goings_m"):
        StairSpec.from_dict(kw)
    with pytest.raises(SpecError, match="unknown field"):
        StairSpec.from_dict({**regular_spec().to_dict(), "colour": "red"})


def test_bad_ranges():
    with pytest.raises(SpecError, match="rise_m"):
        sample_spec(StairRanges(rise_m=[0.2, 0.1]), np.random.default_rng(0))
    with pytest.raises(SpecError, match="kind_weights.*zigzag"):
        sample_spec(StairRanges(kind_weights={"zigzag": 1.0}), np.random.default_rng(0))
    with pytest.raises(TypeError, match="Generator"):
        sample_spec(StairRanges(), 42)  # type: ignore[arg-type]


def test_open_risers_and_metal_sheets_are_built():
    rng = np.random.default_rng(0)
    specs = [sample_spec(StairRanges(open_riser_prob=1.0, metal_sheet_prob=1.0), rng) for _ in range(5)]
    for spec in specs:
        geom = build_geometry(spec)
        assert not _boxes(geom, "riser")
        assert _boxes(geom, "stringer"), "open treads need stringers"
        for b in _boxes(geom, "tread"):
            assert b.material == "metal" and b.half[2] * 2 == pytest.approx(0.006)


def test_walls_rails_clutter_are_built_as_asked():
    spec = sample_spec(StairRanges(side_wall_weights={"both": 1}, handrail_weights={"left": 1},
                                   clutter_prob=1.0), np.random.default_rng(1))
    geom = build_geometry(spec)
    flights = 1 + int(spec.kind != "straight") + int(spec.kind == "straight_landing") * 0
    assert len(_boxes(geom, "wall")) >= 2 * flights
    assert _boxes(geom, "rail") and _boxes(geom, "clutter")
    # clutter stands on the floor in front of the stair, clear of its footprint
    for b in _boxes(geom, "clutter"):
        p = _in_stair_frame(geom, b.center[None])[0]
        assert p[0] < -0.5 and p[2] == pytest.approx(b.half[2])


@pytest.mark.parametrize("seed", range(8))
def test_u_turn_two_opposite_flights_beside_each_other(seed):
    ranges = StairRanges(kind_weights={"u_turn": 1.0}, num_steps=[5, 14])
    spec = sample_spec(ranges, np.random.default_rng(seed))
    assert spec.kind == "u_turn" and 0.0 <= spec.flight_gap_m <= 0.4
    truth = stair_truth(spec)
    m = spec.mid_landing_after
    assert int((~truth.is_landing).sum()) == spec.num_steps - 2
    assert truth.tread_center[-1, 2] == pytest.approx(spec.total_rise_m)  # the top landing
    assert sum(truth.rise_m) == pytest.approx(spec.total_rise_m)
    a = truth.ascent_dir
    np.testing.assert_allclose(a[:m] @ a[0], [1.0] * m, atol=1e-12)  # flight 1 and the landing
    np.testing.assert_allclose(a[m:] @ a[0], [-1.0] * (spec.num_steps - m), atol=1e-12)
    # the flights' centre lines lie width + gap apart, on the turn's side
    lat = np.cross([0.0, 0.0, 1.0], a[0])  # left of flight 1
    shift = (truth.tread_center[m] - truth.tread_center[0]) @ lat
    side = 1.0 if spec.turn == "left" else -1.0
    assert shift == pytest.approx(side * (spec.width_m + spec.flight_gap_m), abs=1e-9)
    # the half landing spans both flights
    land = truth.tread_corners[m - 1]
    assert np.ptp(land @ lat) == pytest.approx(2 * spec.width_m + spec.flight_gap_m, abs=1e-9)
    # every tread and landing face is where the truth puts it, with its label: rays down at
    # its centre and inside its corners hit it first (flight 2 never cuts into flight 1)
    geom = build_geometry(spec)
    model, labels = compile_model(geom)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    gid = np.zeros(1, np.int32)
    for i, k in enumerate(truth.step_index):  # the truth is in the world frame
        c = truth.tread_center[i]
        for p in [c] + [c + 0.6 * (q - c) for q in truth.tread_corners[i]]:
            dist = mujoco.mj_ray(model, data, p + [0, 0, 0.05], np.array([0, 0, -1.0]), None, 1,
                                 -1, gid)
            assert dist == pytest.approx(0.05, abs=0.03)  # the slope tilts corners a little
            if truth.is_landing[i]:
                assert labels.cls_top[gid[0]] == FLOOR
            else:
                assert labels.cls_top[gid[0]] == TREAD and labels.step[gid[0]] == k


@pytest.mark.parametrize("seed", range(6))
def test_spiral_treads_turn_about_the_column_on_the_walkline(seed):
    ranges = StairRanges(kind_weights={"spiral": 1.0}, num_steps=[4, 14])
    spec = sample_spec(ranges, np.random.default_rng(seed))
    assert spec.kind == "spiral" and spec.spiral_inner_radius_m >= 0.1
    assert spec.side_walls == "none" and not spec.stringers and not spec.clutter
    truth = stair_truth(spec)
    treads = ~truth.is_landing
    assert int(treads.sum()) == spec.num_steps - 1
    assert sum(truth.rise_m) == pytest.approx(spec.total_rise_m)
    assert truth.tread_center[-1, 2] == pytest.approx(spec.total_rise_m)
    r = spec.walkline_radius_m
    assert truth.walkline_radius_m == pytest.approx(r)
    side = 1.0 if spec.turn == "left" else -1.0
    T = np.linalg.inv(truth.T_frame_stair)  # world -> stair frame
    c = truth.tread_center @ T[:3, :3].T + T[:3, 3]
    a = truth.ascent_dir @ T[:3, :3].T
    axis = np.array([0.0, side * r])
    # every tread's centre (bar the nosing's offset along its tangent) on the walkline, its
    # ascent direction the walkline's tangent, its long side radial
    off = c[treads, :2] - axis + 0.5 * spec.nosing_m * a[treads, :2]
    np.testing.assert_allclose(np.linalg.norm(off, axis=1), r, atol=1e-9)
    np.testing.assert_allclose(np.einsum("ij,ij->i", off, a[treads, :2]), 0.0, atol=1e-9)
    # the tread angles sum to the flight's turn: the going along the walkline over r per step
    ang = np.unwrap(np.arctan2(a[:, 1], a[:, 0]))
    turns = spec.spiral_turns_rad()
    np.testing.assert_allclose(np.diff(ang), side * 0.5 * (np.array(turns[:-1]) + turns[1:]),
                               atol=1e-9)
    # ... so from tread 1's front edge to the landing's the flight turns by their sum
    front = lambda i: side * ang[i] - 0.5 * turns[i]  # noqa: E731
    assert front(len(turns) - 1) - front(0) == pytest.approx(sum(turns[:-1]))
    np.testing.assert_allclose(truth.going_m[treads], np.array(spec.goings_m)[treads], atol=1e-12)
    assert all(g / r <= math.radians(45.0) + 1e-12 for g in spec.goings_m)
    # rays down at each tread's centre and part-way to its outer corners hit it first
    geom = build_geometry(spec)
    model, labels = compile_model(geom)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    gid = np.zeros(1, np.int32)
    radial_out = lambda q: np.linalg.norm(q[:2] - (truth.T_frame_stair[:3, :3] @ [0, side * r, 0]  # noqa: E731
                                                    + truth.T_frame_stair[:3, 3])[:2])
    for i, k in enumerate(truth.step_index):
        if truth.is_landing[i]:
            continue
        ctr = truth.tread_center[i]
        outer = [q for q in truth.tread_corners[i] if radial_out(q) > radial_out(ctr)]
        for p in [ctr] + [ctr + 0.6 * (q - ctr) for q in outer]:
            dist = mujoco.mj_ray(model, data, p + [0, 0, 0.05], np.array([0, 0, -1.0]), None, 1,
                                 -1, gid)
            assert dist == pytest.approx(0.05, abs=0.02)
            assert labels.cls_top[gid[0]] == TREAD and labels.step[gid[0]] == k


def test_spiral_spec_errors_name_the_field():
    base = regular_spec(num_steps=6, going_m=0.3)
    import dataclasses

    with pytest.raises(SpecError, match="spiral_inner_radius_m"):
        dataclasses.replace(base, kind="spiral")
    with pytest.raises(SpecError, match="goings_m.*45"):
        dataclasses.replace(base, kind="spiral", spiral_inner_radius_m=0.05, width_m=0.2)
    with pytest.raises(SpecError, match="side_walls"):
        dataclasses.replace(base, kind="spiral", spiral_inner_radius_m=0.3, side_walls="left")
    with pytest.raises(SpecError, match="spiral_inner_radius_m.*straight"):
        dataclasses.replace(base, spiral_inner_radius_m=0.3)


@pytest.mark.parametrize("seed", range(6))
def test_winders_turn_the_corner_on_the_walkline(seed):
    ranges = StairRanges(kind_weights={"winder": 1.0}, num_steps=[6, 14])
    spec = sample_spec(ranges, np.random.default_rng(seed))
    K, m = spec.winder_count, spec.mid_landing_after
    assert spec.kind == "winder" and 2 <= K <= 6 and 1 <= m <= spec.num_steps - K - 1
    truth = stair_truth(spec)
    assert int((~truth.is_landing).sum()) == spec.num_steps - 1  # no landing at the corner
    assert sum(truth.rise_m) == pytest.approx(spec.total_rise_m)
    side = 1.0 if spec.turn == "left" else -1.0
    T = np.linalg.inv(truth.T_frame_stair)
    a = truth.ascent_dir @ T[:3, :3].T
    # flight 1 along +x, flight 2 at 90 deg to the turn's side, the winders fanned between
    np.testing.assert_allclose(a[: m - 1], np.tile([1.0, 0.0, 0.0], (m - 1, 1)), atol=1e-12)
    np.testing.assert_allclose(a[m - 1 + K:], np.tile([0.0, side, 0.0], (spec.num_steps - m + 1 - K, 1)),
                               atol=1e-12)
    ang = np.degrees(np.arctan2(a[m - 1:m - 1 + K, 1], a[m - 1:m - 1 + K, 0])) * side
    np.testing.assert_allclose(ang, (np.arange(K) + 0.5) * 90.0 / K, atol=1e-9)
    # the winders' going on the walkline, half the width from the corner's inner point
    going_w = 0.5 * spec.width_m * np.radians(90.0 / K)
    np.testing.assert_allclose(truth.going_m[m - 1:m - 1 + K], going_w, atol=1e-12)
    assert truth.walkline_radius_m == pytest.approx(0.5 * spec.width_m)
    # the count is the one whose walkline going is nearest the flight's, within the bounds
    best = round(0.25 * np.pi * spec.width_m / spec.going_m)
    assert K == min(max(best, 2), 6, spec.num_steps - 3)
    # each winder centred on the walkline about the corner's inner point (its rectangle's
    # centre shifted back by half the nosing along its direction)
    c = truth.tread_center @ T[:3, :3].T + T[:3, 3]
    pivot = np.array([sum(spec.goings_m[: m - 1]), side * 0.5 * spec.width_m])
    w_c = c[m - 1:m - 1 + K, :2] + 0.5 * spec.nosing_m * a[m - 1:m - 1 + K, :2]
    np.testing.assert_allclose(np.linalg.norm(w_c - pivot, axis=1), 0.5 * spec.width_m,
                               atol=1e-9)
    # rays down at each winder's centre and towards its outer corners hit it first
    geom = build_geometry(spec)
    model, labels = compile_model(geom)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    gid = np.zeros(1, np.int32)
    for i in range(m - 1, m - 1 + K):
        ctr = truth.tread_center[i]
        outer = [q for q in truth.tread_corners[i] if np.linalg.norm(
            (q @ T[:3, :3].T + T[:3, 3])[:2] - pivot) > 0.5 * spec.width_m]
        for p in [ctr] + [ctr + 0.6 * (q - ctr) for q in outer]:
            dist = mujoco.mj_ray(model, data, p + [0, 0, 0.05], np.array([0, 0, -1.0]), None, 1,
                                 -1, gid)
            assert dist == pytest.approx(0.05, abs=0.02)
            assert labels.cls_top[gid[0]] == TREAD and labels.step[gid[0]] == truth.step_index[i]


def test_winder_spec_errors_name_the_field():
    import dataclasses

    base = regular_spec(num_steps=8, going_m=0.3)
    with pytest.raises(SpecError, match="winder_count"):
        dataclasses.replace(base, kind="winder", winder_count=1, mid_landing_after=2)
    with pytest.raises(SpecError, match="mid_landing_after"):
        dataclasses.replace(base, kind="winder", winder_count=3, mid_landing_after=6)
    with pytest.raises(SpecError, match="winder_count.*straight"):
        dataclasses.replace(base, winder_count=3)
    ok = dataclasses.replace(base, kind="winder", winder_count=3, mid_landing_after=2)
    assert [ok.is_winder(k) for k in range(1, 9)] == [False, True, True, True] + [False] * 4


def test_worn_nosings_step_down_a_quarter_circle_inside_the_unworn_tread(tmp_path):
    import dataclasses

    from simstairs.procgen.geometry import WEAR_SEGMENTS

    w = 0.02
    spec = dataclasses.replace(regular_spec(num_steps=4), nosing_wear_m=w)
    geom = build_geometry(spec)
    truth = stair_truth(spec)
    for k in spec.tread_steps:
        slab = [b for b in _boxes(geom, "tread") if b.step == k]
        wear = sorted([b for b in _boxes(geom, "nosing") if b.step == k],
                      key=lambda b: b.center[0])
        assert len(slab) == 1 and len(wear) == WEAR_SEGMENTS
        top = truth.tread_center[k - 1][2]
        front = -spec.nosing_m + (k - 1) * spec.going_m  # the unworn nosing edge (x, stair frame)
        edges = [front]
        for b in wear + slab:
            lo = _in_stair_frame(geom, (b.center - b.half[0] * b.R[:, 0])[None])[0]
            hi = _in_stair_frame(geom, (b.center + b.half[0] * b.R[:, 0])[None])[0]
            assert lo[0] == pytest.approx(edges[-1], abs=1e-9)  # no gap, no overlap
            edges.append(hi[0])
            z_top = (b.center + b.half[2] * b.R[:, 2])[2]
            a = 0.5 * (lo[0] + hi[0]) - front  # distance behind the unworn edge
            want = top if a >= w else top - w + math.sqrt(w * w - (w - a) ** 2)
            assert z_top == pytest.approx(want, abs=1e-9) and z_top <= top + 1e-12
            # every box's bottom is the slab's
            assert (b.center - b.half[2] * b.R[:, 2])[2] == pytest.approx(
                top - spec.tread_thickness_m, abs=1e-9)
    # their tops are tread (labels), and the scene loads in MuJoCo with them
    model, labels = compile_model(geom)
    worn = [i for i, n in enumerate(labels.names) if n.startswith("nosing_")]
    assert len(worn) == WEAR_SEGMENTS * len(spec.tread_steps)
    assert (labels.cls_top[worn] == TREAD).all() and (labels.cls_sides[worn] == SIDE).all()
    reloaded = mujoco.MjModel.from_xml_path(str(write_mjcf(geom, tmp_path)))
    np.testing.assert_array_equal(labels_from_model(reloaded).cls_top, labels.cls_top)


def test_worn_nosing_draws_leave_the_other_draws_and_bad_wear_is_an_error():
    import dataclasses

    base = sample_spec(StairRanges(tread_thickness_m=[0.05, 0.08]), np.random.default_rng(3))
    worn = sample_spec(StairRanges(tread_thickness_m=[0.05, 0.08], worn_nosing_prob=1.0,
                                   nosing_wear_m=[0.01, 0.02]), np.random.default_rng(3))
    assert base.nosing_wear_m == 0.0 and 0.01 <= worn.nosing_wear_m <= 0.02
    assert dataclasses.replace(worn, nosing_wear_m=0.0) == base
    spec = regular_spec(num_steps=3)
    for bad in (-0.001, spec.tread_thickness_m):
        with pytest.raises(SpecError, match="nosing_wear_m"):
            dataclasses.replace(spec, nosing_wear_m=bad)
    from simstairs.procgen.spec import validate_ranges

    with pytest.raises(SpecError, match="worn_nosing_prob"):
        validate_ranges(StairRanges(worn_nosing_prob=1.5))
    with pytest.raises(SpecError, match="nosing_wear_m"):
        validate_ranges(StairRanges(nosing_wear_m=[0.02, 0.01]))
