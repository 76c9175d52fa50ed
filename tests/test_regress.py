"""The known-geometry regression suite (the full shipped suite runs here, ~10 s)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from simstairs.apps import regress as regress_app
from simstairs.cli import compose
from simstairs.eval.regress import RegressConfig, RegressView, run_suite
from simstairs.modeling import ModelingConfig


@pytest.fixture(scope="module")
def shipped(tmp_path_factory):
    out = tmp_path_factory.mktemp("regress")
    cfg = compose("regress", [f"out={out}"])
    assert isinstance(cfg, RegressConfig)
    code = regress_app.run(cfg, progress=False)
    return code, json.loads((out / "regress.json").read_text()), cfg


def test_shipped_suite_passes_its_targets(shipped):
    code, res, cfg = shipped
    assert len(res["cases"]) == 2 * 2 * 3 * 3 * 4 >= 24
    assert code == 0 and res["ok"], [c for c in res["cases"] if c["fails"]]
    clean, d455 = res["summary"]["clean"], res["summary"]["d455"]
    assert clean["HE_m"] <= 0.002 and clean["DE_m"] <= 0.003 and clean["NE"] >= 0.9999
    assert d455["HE_m"] <= 0.006 and d455["DE_m"] <= 0.012
    # every case modeled, oracle labels see every visible tread
    assert all(c["num_pred"] == c["num_visible"] >= 2 for c in res["cases"])


def test_correction_ablation_shows_the_correction(shipped):
    _, res, _ = shipped
    for key, v in res["ablation"].items():
        # without correction, tilted views mix depth into height and vice versa
        assert v["NoCor_HE_m"] > 20 * max(v["HE_m"], 1e-3), key
        assert v["NoCor_DE_m"] > 10 * max(v["DE_m"], 1e-3), key


def test_suite_fails_when_modeling_is_broken(tmp_path):
    cfg = RegressConfig(sensors=["clean"], open_risers=[False], rises_m=[0.17], goings_m=[0.3],
                        views=[RegressView("pitched45", "ascending", 1.2, 45.0, 0.0, 0.0, 0.6)],
                        modeling=ModelingConfig(correction="none"), out=str(tmp_path))
    assert regress_app.run(cfg, progress=False) == 1
    res = json.loads((tmp_path / "regress.json").read_text())
    assert res["cases"][0]["fails"] and not res["ok"]


def test_unknown_sensor_tolerance_is_an_error():
    with pytest.raises(ValueError, match="tolerances has no entry for sensor 'd455_harsh'"):
        run_suite(RegressConfig(sensors=["d455_harsh"]), progress=False)


def test_failure_mode_suite_tables_per_kind(shipped):
    _, res, cfg = shipped
    fail = res["failures"]
    assert set(fail["table"]) == set(cfg.failures.corruptions)
    for kind, by_sensor in fail["table"].items():
        for sensor, st in by_sensor.items():
            assert st["cases"] >= 20, (kind, sensor)
            assert set(st["by_setting"]) == {"imu", "cloud_only"}
            assert {"HE_per_se", "DE_per_se"} <= set(st)
            assert st["gated"] == (kind in cfg.failures.gate
                                   and sensor in cfg.failures.gate_sensors)
            if st["gated"]:
                assert all(st["checks"].values()), (kind, sensor, st)
    # both cameras and every approach are drawn
    cases = fail["cases"]
    assert {c["camera"] for c in cases} == {"d455", "narrow57"}
    assert {c["approach"] for c in cases} == {"ascending", "descending"}
    assert any(c["on_stair"] for c in cases) and min(c["cam_height_m"] for c in cases) < 0.5


def test_corruptions_do_what_they_say():
    from simstairs.procgen.spec import regular_spec
    from simstairs.eval.failures import CORRUPTIONS
    from simstairs.sensor.config import sensor_preset
    from simstairs.sensor.pipeline import render_cloud
    from simstairs.eval.regress import case_viewpoint

    spec = regular_spec(num_steps=6)
    view = RegressView("front", "ascending", 1.0, 30.0, 0.0, 0.0, 1.0)
    cloud, r = render_cloud(spec, case_viewpoint(spec, view), sensor_preset("clean"), 10000,
                            np.random.default_rng(0))
    r.close()
    lab = cloud.label.astype(np.int64)
    steps = set(np.unique(lab[lab > 0]).tolist())
    rng = lambda: np.random.default_rng(1)  # noqa: E731
    got = {k: CORRUPTIONS[k](lab, cloud, rng()) for k in CORRUPTIONS}
    count = lambda x: len(set(np.unique(x[x > 0]).tolist()))  # noqa: E731
    assert (got["none"] == lab).all()
    assert count(got["drop_one"]) == len(steps) - 1
    assert count(got["drop_two"]) == len(steps) - 2
    assert count(got["merge"]) == len(steps) - 1
    assert count(got["floor_strip"]) == len(steps) + 1 and (got["floor_strip"][cloud.cls == 1] == 1).any()
    for k in ("partial_near", "partial_far"):
        assert 0.6 * (lab > 0).sum() < (got[k] > 0).sum() < (lab > 0).sum()
    assert (got["riser_tread"][cloud.cls == 3] > 0).mean() > 0.9
    flipped = (got["flips_5pct"] != lab).mean()
    assert 0.03 < flipped < 0.06


def test_riser_points_under_a_tread_label_do_not_halve_the_rise():
    # The suite's d455 views 0-2 (seed 0) with every riser labelled as its step's tread:
    # on view 2 the riser's leftover points, split off as a piece half a rise below the
    # tread, made the global fit read the rise as half of it (0.106 m for 0.215 m).
    from simstairs.eval.failures import FailureConfig, _default_cameras, run_failures

    cfg = FailureConfig(views_per_camera=3, cameras=_default_cameras()[:1],
                        sensors=["clean", "d455"], corruptions=["riser_tread"], gate=[])
    rows = [r for r in run_failures(cfg, progress=False)["cases"] if r["scored"]]
    assert len(rows) >= 8
    for r in rows:
        assert r["h_m"] is not None and abs(r["h_m"] - r["true_h_m"]) < 0.25 * r["true_h_m"], r


def test_kind_cases_gate_the_rise_and_report_the_flight():
    from simstairs.eval.kinds import KindCasesConfig, format_kind_cases, run_kind_cases

    res = run_kind_cases(KindCasesConfig(kinds=["spiral", "u_turn"], scenes=1, views=2),
                         progress=False)
    rows = res["cases"]
    assert len(rows) == 4 and res["ok"]
    spiral = [r for r in rows if r["kind"] == "spiral"]
    assert all(r["scored"] and r["HE_m"] <= 0.005 for r in spiral)
    assert {r["flight"] for r in spiral} == {"curved"}
    assert "| spiral | 2 (2) |" in format_kind_cases(res)
    # a tolerance no model meets fails the cases
    tight = run_kind_cases(KindCasesConfig(kinds=["u_turn"], scenes=1, views=1,
                                           case_HE_m=1e-9), progress=False)
    assert not tight["ok"] and tight["cases"][0]["fails"]
    with pytest.raises(ValueError, match="zigzag"):
        run_kind_cases(KindCasesConfig(kinds=["zigzag"]), progress=False)


def test_error_per_standard_error_is_the_median_ratio():
    from simstairs.eval.failures import _error_per_se, _stats

    rng = np.random.default_rng(0)
    se = rng.uniform(0.001, 0.01, 4000)
    err = np.abs(rng.normal(0.0, se))  # errors drawn with exactly the stated SE
    rows = [{"HE_m": float(e), "h_se_m": float(s), "DE_m": float(2 * e), "d_se_m": float(s)}
            for e, s in zip(err, se)]
    assert _error_per_se(rows, "HE_m", "h_se_m") == pytest.approx(0.674, abs=0.03)
    assert _error_per_se(rows, "DE_m", "d_se_m") == pytest.approx(2 * 0.674, abs=0.06)
    # cases without an SE (two treads: no residual) or without an answer are left out
    rows += [{"HE_m": 1.0, "h_se_m": None, "DE_m": None, "d_se_m": 0.01}]
    st = _stats(rows, 0.02)
    assert st["HE_per_se"] == pytest.approx(0.674, abs=0.03)
    assert _error_per_se([{"HE_m": None, "h_se_m": 0.01}], "HE_m", "h_se_m") is None
