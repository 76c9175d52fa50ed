"""D455-like depth noise: statistics, stereo geometry, dropouts, determinism, presets, configs."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf
from omegaconf.errors import ConfigKeyError

from simstairs.sensor.camera import Intrinsics, camera_preset, intrinsics
from simstairs.sensor.config import (SENSOR_PRESETS, SensorConfig, SensorMix, draw_sensor,
                                     sensor_config, sensor_preset)
from simstairs.sensor.noise import (MASK_NAMES, NOISE_PRESETS, NoiseConfig, apply_noise,
                                    noise_preset, sample_valid_pixels)

CONF_DIR = Path(__file__).resolve().parents[1] / "conf" / "sensor"
INTR = intrinsics(camera_preset("d455"))  # 848 x 480, fx = 446.8 px
B = 0.095
FB = INTR.fx * B  # 42.45 px m
H, W = INTR.shape
NAMES = ["concrete", "wood", "metal", "glass"]


def quiet(**overrides) -> NoiseConfig:
    """Every artefact off (but the model enabled); switch on only what a test looks at."""
    base = dict(sigma_d_px_range=(0.0, 0.0), undulation_px=0.0, subpixel_px=0.0, depth_unit_m=0.0,
                min_range_m=0.0, max_range_m=math.inf, max_disparity_px=math.inf,
                stereo_shadow=False, left_band=False, flying_pixels_prob=0.0,
                dropout_fraction=0.0, material_dropout={})
    base.update(overrides)
    return NoiseConfig(**base)


def wall(z: float) -> np.ndarray:
    return np.full((H, W), z, np.float32)


def box_scene(z_fg=1.0, z_bg=3.0, rows=(150, 350), cols=(400, 600)) -> np.ndarray:
    d = wall(z_bg)
    d[rows[0]:rows[1], cols[0]:cols[1]] = z_fg
    return d


def run(depth, cfg, seed=0, **kw):
    return apply_noise(depth, INTR, B, cfg, np.random.default_rng(seed), **kw)


# ---------------------------------------------------------------------------------------------
# Axial noise


@pytest.mark.parametrize("z", [1.0, 2.0, 4.0])
def test_depth_std_follows_z_squared_law_and_disparity_is_unbiased(z):
    sigma_d, sub, unit = 0.2, 1 / 32, 0.001
    cfg = quiet(sigma_d_px_range=(sigma_d, sigma_d), subpixel_px=sub, depth_unit_m=unit,
                left_band=True, stereo_shadow=True, min_range_m=0.4, max_range_m=6.0)
    nd = run(wall(z), cfg, seed=1)
    assert nd.sigma_d_px == sigma_d
    zv = nd.depth_m[nd.valid].astype(np.float64)
    n = zv.size
    assert n > 0.9 * H * W
    # Linearised law plus both quantisation steps (uniform: step^2 / 12).
    sigma_eff = math.sqrt(sigma_d ** 2 + sub ** 2 / 12)
    expected = math.sqrt((z ** 2 * sigma_eff / FB) ** 2 + unit ** 2 / 12)
    assert zv.std() == pytest.approx(expected, rel=0.05)
    assert zv.std() == pytest.approx(z ** 2 * sigma_d / FB, rel=0.15)  # docs/design.md §5
    # The disparity is unbiased; the depth carries the second-order bias z * sigma^2 / d^2.
    d = FB / z
    assert abs((FB / zv).mean() - d) < 4 * sigma_eff / math.sqrt(n)
    assert abs(zv.mean() - z * (1 + sigma_eff ** 2 / d ** 2)) < 4 * zv.std() / math.sqrt(n)
    # Z16: every output is a whole number of millimetres.
    np.testing.assert_allclose(zv * 1000, np.round(zv * 1000), atol=1e-3)


def test_sigma_d_is_drawn_per_frame_within_range():
    cfg = quiet(sigma_d_px_range=(0.05, 0.25))
    sig = [run(wall(2.0), cfg, seed=s).sigma_d_px for s in range(8)]
    assert all(0.05 <= s <= 0.25 for s in sig)
    assert len(set(sig)) == 8


def test_undulation_is_smooth_and_has_the_configured_amplitude():
    z, u_px = 2.0, 0.1
    cfg = quiet(undulation_px=u_px, undulation_scale_px=10.0)
    errs = [FB / run(wall(z), cfg, seed=s).depth_m.astype(np.float64) - FB / z for s in range(4)]
    e = np.stack(errs)
    # Per-pixel marginal is exactly N(0, undulation_px); the estimate over 4 frames is tight.
    assert np.sqrt(np.mean(e ** 2)) == pytest.approx(u_px, rel=0.1)
    # Low frequency: neighbours nearly identical (i.i.d. noise would give 0).
    corr = np.mean(e[:, :, 1:] * e[:, :, :-1]) / np.mean(e ** 2)
    assert corr > 0.95


def test_random_fields_have_unit_variance_between_grid_nodes_too():
    # Fields are built on a coarse grid (spacing scale/2 px) and bilinearly upsampled; the
    # interpolation weights are renormalised so that pixels between nodes are N(0, 1) as well,
    # which keeps quantile thresholds (dropout fractions) exact.
    from simstairs.sensor.noise import _unit_field
    rng = np.random.default_rng(0)
    f = np.stack([_unit_field((H, W), 4.0, rng) for _ in range(10)])  # nodes every 2 px
    nodes, mids = f[:, 0::2, 0::2], f[:, 1::2, 1::2]
    assert np.mean(f ** 2) == pytest.approx(1.0, abs=0.03)
    assert np.mean(mids ** 2) / np.mean(nodes ** 2) == pytest.approx(1.0, abs=0.02)


# ---------------------------------------------------------------------------------------------
# Stereo geometry


@pytest.mark.parametrize("z_fg,z_bg", [(1.0, 3.0), (0.8, 4.0), (1.5, 2.0)])
def test_stereo_shadow_falls_left_of_the_foreground_with_analytic_width(z_fg, z_bg):
    rows, cols = (150, 350), (400, 600)
    nd = run(box_scene(z_fg, z_bg, rows, cols), quiet(stereo_shadow=True))
    shadow = nd.masks["shadow"]
    width = FB * (1 / z_fg - 1 / z_bg)
    band = shadow[rows[0]:rows[1]]
    for r in band:
        c = np.nonzero(r)[0]
        assert abs(c.size - width) <= 2
        # One run on the background, ending right at the foreground's left edge.
        assert c.max() == cols[0] - 1 and np.all(np.diff(c) == 1)
    assert not shadow[:rows[0]].any() and not shadow[rows[1]:].any()
    assert not shadow[:, cols[0]:].any()  # nothing on the box or to its right
    assert not nd.valid[shadow].any()
    assert nd.valid[~shadow].all()


def test_stereo_shadow_matches_a_3d_ray_test():
    # Independent check: a background point is shadowed iff the segment from the right imager
    # (at x = +B) to it passes through the box's front face (z = z_fg, x in [x0, x1]).
    z_fg, z_bg, (c0, c1) = 1.2, 3.5, (300, 520)
    nd = run(box_scene(z_fg, z_bg, (100, 380), (c0, c1)), quiet(stereo_shadow=True))
    u = np.arange(W)
    x_bg = (u - INTR.cx) / INTR.fx * z_bg
    x0 = (c0 - 0.5 - INTR.cx) / INTR.fx * z_fg   # the front face's pixel-footprint edges
    x1 = (c1 - 0.5 - INTR.cx) / INTR.fx * z_fg
    x_at_fg = B + (x_bg - B) * (z_fg / z_bg)     # where the segment crosses z = z_fg
    expected = (x_at_fg >= x0) & (x_at_fg <= x1) & ((u < c0) | (u >= c1))
    got = nd.masks["shadow"][200]
    assert np.sum(got != expected) <= 2


@pytest.mark.parametrize("z", [1.0, 4.0])
def test_left_band_width_is_fB_over_z(z):
    nd = run(wall(z), quiet(left_band=True))
    band = nd.masks["left_band"]
    counts = band.sum(axis=1)
    assert np.all(counts == math.ceil(FB / z))  # columns u < f B / z
    assert np.all(np.abs(counts - FB / z) <= 1)  # 42 px at 1 m, 11 px at 4 m
    assert band[:, :counts[0]].all()  # it is the LEFT edge
    assert not nd.valid[band].any() and nd.valid[~band].all()


# ---------------------------------------------------------------------------------------------
# Flying pixels, range


def _edge_pixels(depth, jump):
    e = np.zeros(depth.shape, bool)
    h = np.abs(np.diff(depth, axis=1)) > jump
    v = np.abs(np.diff(depth, axis=0)) > jump
    e[:, :-1] |= h
    e[:, 1:] |= h
    e[:-1] |= v
    e[1:] |= v
    return e


def test_flying_pixels_mix_both_sides_of_a_jump_and_stay_valid():
    depth = box_scene(1.0, 3.0)
    edges = _edge_pixels(depth, 0.1)
    nd = run(depth, quiet(flying_pixels_prob=1.0, flying_pixel_jump_m=0.1))
    fly = nd.masks["flying"]
    np.testing.assert_array_equal(fly, edges)
    assert nd.valid[fly].all()
    zf = nd.depth_m[fly]
    assert np.all((zf >= 1.0) & (zf <= 3.0))
    # Mixed in disparity: d = d_self + t (d_other - d_self), t ~ U(0, 1), on both sides.
    d_self = FB / depth[fly]
    d_other = np.where(depth[fly] == 1.0, FB / 3.0, FB / 1.0)
    t = (FB / zf - d_self) / (d_other - d_self)
    for side in (depth[fly] == 1.0, depth[fly] == 3.0):
        assert side.sum() > 700
        assert abs(t[side].mean() - 0.5) < 0.05 and abs(t[side].std() - math.sqrt(1 / 12)) < 0.03
    # Pixels away from the edges keep their depth exactly... up to float32 d -> z round trip.
    np.testing.assert_allclose(nd.depth_m[~fly], depth[~fly], rtol=1e-6)

    half = run(depth, quiet(flying_pixels_prob=0.5, flying_pixel_jump_m=0.1), seed=3)
    frac = half.masks["flying"][edges].mean()
    assert abs(frac - 0.5) < 0.06 and not half.masks["flying"][~edges].any()


def test_no_flying_pixels_below_the_jump_threshold():
    nd = run(box_scene(2.95, 3.0), quiet(flying_pixels_prob=1.0, flying_pixel_jump_m=0.1))
    assert not nd.masks["flying"].any()


def test_out_of_range_uses_limits_and_disparity_search_range():
    depth = np.tile(np.linspace(0.2, 8.0, W, dtype=np.float32), (H, 1))
    nd = run(depth, quiet(min_range_m=0.4, max_range_m=6.0, depth_unit_m=0.001))
    oor = nd.masks["out_of_range"]
    np.testing.assert_array_equal(oor, (depth < 0.3995) | (depth > 6.0005))
    v = nd.depth_m[nd.valid]
    assert v.min() >= 0.4 and v.max() <= 6.0
    # Max disparity 126 px: Z_min = f B / 126 = 0.337 m at 848 wide.
    cfg = quiet(max_disparity_px=126.0)
    assert run(wall(0.30), cfg).masks["out_of_range"].all()
    assert not run(wall(0.36), cfg).masks["out_of_range"].any()


# ---------------------------------------------------------------------------------------------
# Dropout


def _dropped_fraction(p, scale, seeds):
    out = []
    for s in seeds:
        nd = run(wall(2.0), quiet(dropout_fraction=p, dropout_blob_scale_px=scale), seed=s)
        out.append(nd.masks["dropout"])
    return np.stack(out)


@pytest.mark.parametrize("p", [0.1, 0.3])
def test_dropout_fraction_matches_and_blobs_are_correlated(p):
    m = _dropped_fraction(p, 6.0, range(4))
    fracs = m.mean(axis=(1, 2))
    assert np.all(np.abs(fracs - p) < 0.05)
    assert abs(fracs.mean() - p) < 0.02
    # Blobs: a dropped pixel's right neighbour is dropped far more often than p
    # (an independent mask would give p).
    both = (m[:, :, 1:] & m[:, :, :-1]).sum() / m[:, :, :-1].sum()
    assert both > 0.85
    rng = np.random.default_rng(0)
    indep = rng.random(m.shape) < p
    both_indep = (indep[:, :, 1:] & indep[:, :, :-1]).sum() / indep[:, :, :-1].sum()
    assert both_indep < p + 0.02 < both


def test_dropout_fraction_is_exact_in_expectation_at_preset_blob_scale():
    # Large blobs (few per frame): per-frame fractions vary, their mean converges to p.
    m = _dropped_fraction(0.2, 12.0, range(10))
    assert abs(m.mean() - 0.2) < 0.03


def test_dropout_invalidates_only_dropped_pixels():
    nd = run(wall(2.0), quiet(dropout_fraction=0.2))
    np.testing.assert_array_equal(nd.valid, ~nd.masks["dropout"])
    assert np.all(nd.depth_m[~nd.valid] == 0)


def test_material_dropout_applies_per_material_only():
    ids = np.full((H, W), NAMES.index("wood"), np.int16)
    ids[:, : W // 2] = NAMES.index("metal")
    ids[:40] = -1
    cfg = quiet(material_dropout={"metal": 0.5, "unobtainium": 0.9},  # unknown names allowed
                material_blob_scale_px=6.0)
    fracs = []
    for s in range(3):
        nd = run(wall(2.0), cfg, seed=s, material_ids=ids, material_names=NAMES)
        mat = nd.masks["material"]
        metal = ids == NAMES.index("metal")
        fracs.append(mat[metal].mean())
        assert not mat[~metal].any()  # wood and "no material" untouched
        assert nd.valid[~metal].all() and not nd.valid[mat].any()
        assert not nd.masks["dropout"].any()
    # Blobs make single frames vary (std ~0.017 here); their mean is tight.
    assert np.all(np.abs(np.array(fracs) - 0.5) < 0.08)
    assert abs(np.mean(fracs) - 0.5) < 0.05


def test_material_dropout_needs_no_ids():
    nd = run(wall(2.0), noise_preset("d455"))
    assert not nd.masks["material"].any()


# ---------------------------------------------------------------------------------------------
# Determinism, presets


def _scene():
    depth = box_scene(1.0, 3.0)
    depth[400:] = np.linspace(0.8, 2.5, W, dtype=np.float32)
    depth[:30, :200] = 0.0
    depth[30:40, :200] = np.nan
    ids = np.full((H, W), NAMES.index("metal"), np.int16)
    ids[:, 300:] = NAMES.index("concrete")
    return depth, ids


def test_same_seed_same_bytes_different_seed_different_output():
    depth, ids = _scene()
    cfg = noise_preset("d455_harsh")
    a = run(depth, cfg, seed=7, material_ids=ids, material_names=NAMES)
    b = run(depth, cfg, seed=7, material_ids=ids, material_names=NAMES)
    c = run(depth, cfg, seed=8, material_ids=ids, material_names=NAMES)
    assert a.depth_m.tobytes() == b.depth_m.tobytes() and a.sigma_d_px == b.sigma_d_px
    assert all(a.masks[k].tobytes() == b.masks[k].tobytes() for k in MASK_NAMES)
    assert a.depth_m.tobytes() != c.depth_m.tobytes()
    assert a.masks["dropout"].tobytes() != c.masks["dropout"].tobytes()


def test_rng_consumption_does_not_depend_on_the_config():
    depth, ids = _scene()
    after = []
    for name in NOISE_PRESETS:
        rng = np.random.default_rng(5)
        apply_noise(depth, INTR, B, noise_preset(name), rng, ids, NAMES)
        after.append(rng.random())
    assert len(set(after)) == 1


def test_toggling_one_artefact_leaves_the_others_random_values_unchanged():
    depth = wall(2.0)
    a = run(depth, quiet(sigma_d_px_range=(0.1, 0.3), dropout_fraction=0.1), seed=4)
    b = run(depth, quiet(sigma_d_px_range=(0.1, 0.3), dropout_fraction=0.0), seed=4)
    both = a.valid & b.valid
    np.testing.assert_array_equal(a.depth_m[both], b.depth_m[both])


def test_clean_preset_is_exactly_clean():
    depth, ids = _scene()
    depth[100, 100:110] = [0.05, 0.2, 7.0, 12.0, 50.0, np.inf, -0.0, 0.0, 2.0, 1e-3]
    nd = run(depth, noise_preset("clean"), material_ids=ids, material_names=NAMES)
    surface = np.isfinite(depth) & (depth > 0)
    np.testing.assert_array_equal(nd.valid, surface)
    assert nd.depth_m.dtype == np.float32
    assert nd.depth_m[surface].tobytes() == depth[surface].tobytes()
    assert np.all(nd.depth_m[~surface] == 0)
    np.testing.assert_array_equal(nd.masks["no_surface"], ~surface)
    assert not any(nd.masks[k].any() for k in MASK_NAMES if k != "no_surface")
    assert nd.sigma_d_px == 0.0


def test_d455_preset_output_is_consistent():
    depth, ids = _scene()
    nd = run(depth, noise_preset("d455"), material_ids=ids, material_names=NAMES)
    assert set(nd.masks) == set(MASK_NAMES)
    assert nd.depth_m.shape == (H, W) and nd.depth_m.dtype == np.float32
    np.testing.assert_array_equal(nd.valid, nd.depth_m > 0)
    invalid = np.zeros((H, W), bool)
    for k in MASK_NAMES:
        if k != "flying":
            invalid |= nd.masks[k]
    np.testing.assert_array_equal(nd.valid, ~invalid)
    v = nd.depth_m[nd.valid]
    assert v.min() >= 0.4 and v.max() <= 6.0
    for k in ("shadow", "left_band", "flying", "material"):
        assert nd.masks[k].any(), k
    assert 0.05 <= nd.sigma_d_px <= 0.25
    with pytest.raises(dataclasses.FrozenInstanceError):
        nd.sigma_d_px = 1.0


def test_presets():
    assert noise_preset("d455") == NoiseConfig()  # the schema's defaults are the d455 preset
    d455, harsh = noise_preset("d455"), noise_preset("d455_harsh")
    assert d455.sigma_d_px_range == (0.05, 0.25) and harsh.sigma_d_px_range == (0.15, 0.4)
    assert harsh.undulation_px > d455.undulation_px
    assert harsh.dropout_fraction == 0.12 and d455.dropout_fraction == 0.03
    assert harsh.flying_pixels_prob > d455.flying_pixels_prob
    assert harsh.dropout_blob_scale_px > d455.dropout_blob_scale_px
    assert d455.material_dropout["metal"] == 0.3
    p = noise_preset("d455")
    p.material_dropout["metal"] = 1.0  # fresh copies: no aliasing between calls
    assert noise_preset("d455").material_dropout["metal"] == 0.3
    with pytest.raises(ValueError, match="d999.*clean"):
        noise_preset("d999")


# ---------------------------------------------------------------------------------------------
# Validation


@pytest.mark.parametrize("field,value", [
    ("sigma_d_px_range", (-0.1, 0.2)), ("sigma_d_px_range", (0.3, 0.2)),
    ("sigma_d_px_range", (0.1,)), ("undulation_px", -1.0), ("undulation_scale_px", 0.0),
    ("subpixel_px", float("nan")), ("depth_unit_m", -0.001), ("min_range_m", -1.0),
    ("max_range_m", 0.0), ("max_disparity_px", 0.0), ("flying_pixels_prob", 1.5),
    ("flying_pixel_jump_m", 0.0), ("dropout_fraction", 1.5), ("dropout_fraction", -0.1),
    ("dropout_blob_scale_px", -3.0), ("material_blob_scale_px", 0.0), ("enabled", "yes"),
    ("left_band", 1), ("model", "lidar"), ("tof_sigma_m", -0.001), ("tof_sigma_frac", -1.0),
    ("multipath_m", float("nan")), ("multipath_materials", "metal"),
])
def test_bad_config_values_raise_naming_the_field(field, value):
    with pytest.raises(ValueError, match=rf"NoiseConfig\.{field}.*got"):
        NoiseConfig(**{field: value})


def test_bad_material_probability_and_min_max_order():
    with pytest.raises(ValueError, match=r"material_dropout\['metal'\].*2"):
        NoiseConfig(material_dropout={"metal": 2.0})
    with pytest.raises(ValueError, match="min_range_m.*max_range_m"):
        NoiseConfig(min_range_m=6.0, max_range_m=5.0)
    cfg = NoiseConfig()
    cfg.dropout_fraction = 3.0  # mutated after construction: apply_noise revalidates
    with pytest.raises(ValueError, match="dropout_fraction.*3.0"):
        run(wall(2.0), cfg)


@pytest.mark.parametrize("kind", ["3d", "shape", "int", "negative", "ids_shape", "ids_float",
                                  "ids_range", "ids_no_names", "baseline", "intr"])
def test_bad_inputs_raise_naming_the_argument(kind):
    depth = wall(2.0)
    ids = np.zeros((H, W), np.int32)
    kw = {}
    intr, baseline, match = INTR, B, None
    if kind == "3d":
        depth, match = depth[..., None], "depth_m.*shape"
    elif kind == "shape":
        depth, match = depth[:, :-1], "depth_m.*shape"
    elif kind == "int":
        depth, match = (depth * 1000).astype(np.uint16), "depth_m.*dtype"
    elif kind == "negative":
        depth[5, 5], match = -1.0, "depth_m.*-1.0"
    elif kind == "ids_shape":
        kw, match = dict(material_ids=ids[:-1], material_names=NAMES), "material_ids.*shape"
    elif kind == "ids_float":
        kw, match = dict(material_ids=ids.astype(float), material_names=NAMES), "material_ids.*dtype"
    elif kind == "ids_range":
        ids[0, 0] = len(NAMES)
        kw, match = dict(material_ids=ids, material_names=NAMES), "material_ids.*4"
    elif kind == "ids_no_names":
        kw, match = dict(material_ids=ids), "material_names"
    elif kind == "baseline":
        baseline, match = 0.0, "baseline_m.*0.0"
    elif kind == "intr":
        intr, match = Intrinsics(10, 10, 5.0, 5.0, 4.5, 4.5), "depth_m.*shape"
    with pytest.raises(ValueError, match=match):
        apply_noise(depth, intr, baseline, noise_preset("d455"), np.random.default_rng(0), **kw)


def test_float64_depth_is_accepted():
    a = run(wall(2.0).astype(np.float64), noise_preset("d455"), seed=2)
    b = run(wall(2.0), noise_preset("d455"), seed=2)
    assert a.depth_m.dtype == np.float32 and a.depth_m.tobytes() == b.depth_m.tobytes()


# ---------------------------------------------------------------------------------------------
# Hydra / OmegaConf presets


@pytest.mark.parametrize("name", SENSOR_PRESETS)
def test_yaml_presets_mirror_python_presets(name):
    path = CONF_DIR / f"{name}.yaml"
    raw = OmegaConf.load(path)
    # Complete: every schema field spelled out, so the YAML alone documents the preset.
    assert set(raw.keys()) == ({"camera", "noise", "mix"} if name == "mixed"
                               else {"camera", "noise"})
    assert set(raw.camera.keys()) == {f.name for f in dataclasses.fields(SensorConfig().camera)}
    assert set(raw.noise.keys()) == {f.name for f in dataclasses.fields(NoiseConfig)}
    if name == "mixed":
        assert set(raw.mix.keys()) == {f.name for f in dataclasses.fields(SensorMix)}
    merged = OmegaConf.merge(OmegaConf.structured(SensorConfig), raw)
    loaded = OmegaConf.to_object(merged)
    assert isinstance(loaded, SensorConfig) and isinstance(loaded.noise, NoiseConfig)
    assert loaded == sensor_preset(name)
    assert sensor_config(path) == sensor_preset(name)


@pytest.mark.parametrize("yaml_text,key", [
    ("noise: {bogus_sigma: 1.0}", "bogus_sigma"),
    ("camera: {fov: 90}", "fov"),
    ("lens: {}", "lens"),
])
def test_unknown_yaml_key_raises_naming_it(tmp_path, yaml_text, key):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml_text)
    with pytest.raises(ConfigKeyError, match=key):
        OmegaConf.merge(OmegaConf.structured(SensorConfig), OmegaConf.load(path))
    with pytest.raises(ConfigKeyError, match=key):
        sensor_config(path)


def test_yaml_bad_value_raises_value_error_naming_the_field():
    with pytest.raises(ValueError, match="dropout_fraction"):
        sensor_config({"noise": {"dropout_fraction": 1.5}})
    with pytest.raises(ValueError, match="baseline_m"):
        sensor_config({"camera": {"baseline_m": -1.0}})


# ---------------------------------------------------------------------------------------------
# Other cameras: each preset's noise law, on a wall inside its range


def _law_cfg(noise: NoiseConfig) -> NoiseConfig:
    """The preset's per-pixel noise and quantisation alone (no undulation, holes, flying)."""
    return dataclasses.replace(noise, undulation_px=0.0, flying_pixels_prob=0.0,
                               dropout_fraction=0.0, material_dropout={}, stereo_shadow=False,
                               left_band=False, multipath_m=0.0)


@pytest.mark.parametrize("name", ["d455", "d435", "kinect_v1", "kinect_v2_tof", "l515"])
def test_each_camera_preset_follows_its_noise_law(name):
    sensor = sensor_preset(name)
    intr = intrinsics(sensor.camera)
    cfg = _law_cfg(sensor.noise)
    fB = intr.fx * sensor.camera.baseline_m
    lo_z, hi_z = max(sensor.noise.min_range_m, 0.5), min(sensor.noise.max_range_m, 4.0)
    for z in (lo_z + 0.2, 0.5 * (lo_z + hi_z), hi_z - 0.3):
        nd = apply_noise(np.full(intr.shape, z, np.float32), intr, sensor.camera.baseline_m,
                         cfg, np.random.default_rng(3))
        zv = nd.depth_m[nd.valid].astype(np.float64)
        assert zv.size > 0.95 * intr.width * intr.height
        q = cfg.depth_unit_m ** 2 / 12
        if cfg.model == "stereo":
            sig = math.sqrt(nd.sigma_d_px ** 2 + cfg.subpixel_px ** 2 / 12)
            expected = math.sqrt((z * z * sig / fB) ** 2 + q)
        else:
            expected = math.sqrt((cfg.tof_sigma_m + cfg.tof_sigma_frac * z) ** 2 + q)
        # coarse disparity steps (kinect_v1's 1/8 px) make the error a few levels wide: the
        # uniform-quantisation variance holds to ~10 % there
        assert zv.std() == pytest.approx(expected, rel=0.12), (name, z)
        assert abs(zv.mean() - z) < 3 * expected + 0.002, (name, z)


def test_kinect_v1_matches_the_published_axial_noise():
    # Nguyen et al. 2012: sigma_z = 0.0012 + 0.0019 (z - 0.4)^2 m
    sensor = sensor_preset("kinect_v1")
    intr = intrinsics(sensor.camera)
    mid = float(np.mean(sensor.noise.sigma_d_px_range))
    cfg = dataclasses.replace(_law_cfg(sensor.noise), sigma_d_px_range=(mid, mid))
    for z in (1.5, 2.5, 3.5):
        d = apply_noise(np.full(intr.shape, z, np.float32), intr, 0.075, cfg,
                        np.random.default_rng(0)).depth_m
        got = d[d > 0].std()
        assert got == pytest.approx(0.0012 + 0.0019 * (z - 0.4) ** 2, rel=0.15), z


def test_tof_has_no_stereo_artefacts_and_multipath_only_on_its_materials():
    sensor = sensor_preset("kinect_v2_tof")
    intr = intrinsics(sensor.camera)
    depth = np.full(intr.shape, 3.0, np.float32)
    depth[100:300, 150:350] = 1.0
    ids = np.zeros(intr.shape, np.int64)  # concrete
    ids[:, 256:] = 2                      # metal (a multipath material)
    cfg = dataclasses.replace(_law_cfg(sensor.noise), tof_sigma_m=0.0, tof_sigma_frac=0.0,
                              depth_unit_m=0.0)
    nd = apply_noise(depth, intr, sensor.camera.baseline_m,
                     dataclasses.replace(cfg, multipath_m=0.03), np.random.default_rng(0),
                     material_ids=ids, material_names=NAMES)
    assert not nd.masks["shadow"].any() and not nd.masks["left_band"].any()
    err = nd.depth_m - depth
    plain, shiny = err[:, :256][nd.valid[:, :256]], err[:, 256:][nd.valid[:, 256:]]
    assert np.abs(plain).max() < 1e-5
    assert shiny.min() >= -1e-5 and 0.005 < shiny.mean() < 0.025 and shiny.max() <= 0.0301
    with pytest.raises(ValueError, match="stereo_shadow"):
        dataclasses.replace(cfg, stereo_shadow=True)


def test_mixed_draws_presets_by_weight_and_jitters_within_bounds():
    mixed = sensor_preset("mixed")
    rng = np.random.default_rng(0)
    drawn = [draw_sensor(mixed, rng) for _ in range(400)]
    names = [d.preset for d in drawn]
    share = {n: names.count(n) / len(names) for n in mixed.mix.presets}
    for n, w in mixed.mix.presets.items():
        assert share[n] == pytest.approx(w / sum(mixed.mix.presets.values()), abs=0.07), n
    for d in drawn:
        base = sensor_preset(d.preset)
        f0, f1 = intrinsics(base.camera).fx, intrinsics(d.sensor.camera).fx
        assert abs(f1 / f0 - 1) <= mixed.mix.focal_jitter_frac + 1e-9
        assert abs(math.degrees(d.pitch_offset_rad)) <= mixed.mix.pitch_jitter_deg
        assert abs(math.degrees(d.roll_offset_rad)) <= mixed.mix.roll_jitter_deg
        assert not d.sensor.mix.presets and d.sensor.noise.model == base.noise.model
    # no mixture: the config itself, and rng untouched
    r = np.random.default_rng(1)
    d = draw_sensor(sensor_preset("d455"), r)
    assert d.sensor == sensor_preset("d455") and r.random() == np.random.default_rng(1).random()
    with pytest.raises(ValueError, match="presets: unknown sensor preset 'kinect_v9'"):
        SensorMix(presets={"kinect_v9": 1.0})
    with pytest.raises(ValueError, match="pitch_jitter_deg"):
        SensorMix(pitch_jitter_deg=-1.0)


# ---------------------------------------------------------------------------------------------
# The noise at sampled pixels only (make_cloud's path)


def _random_boxes(shape, seed):
    rng = np.random.default_rng(seed)
    h, w = shape
    z = np.full(shape, 3.0, np.float32)
    for _ in range(40):
        r0, c0 = rng.integers(0, h - 5), rng.integers(0, w - 5)
        z[r0:r0 + rng.integers(2, 60), c0:c0 + rng.integers(2, 60)] = rng.uniform(0.2, 3.0)
    z[rng.random(shape) < 0.05] = 0.0
    return z


@pytest.mark.parametrize("shape", [(480, 848), (240, 320), (424, 512), (100, 77)])
def test_shadow_at_pixels_equals_the_whole_image_shadow(shape):
    from simstairs.sensor.noise import _ShadowIndex, _stereo_shadow
    z = _random_boxes(shape, sum(shape))
    surface = z > 0
    disp = np.zeros(shape, np.float32)
    np.divide(np.float32(FB), z, out=disp, where=surface)
    whole = _stereo_shadow(disp, np.arange(shape[1], dtype=np.float32)[None, :], surface)
    r, c = np.nonzero(surface)
    assert whole.sum() > 1000
    np.testing.assert_array_equal(_ShadowIndex(disp).blocked(r, c), whole[r, c])


@pytest.mark.parametrize("scale", [4.0, 6.0, 12.0, 40.0])
def test_fields_at_pixels_equal_the_whole_field(scale):
    from simstairs.sensor.noise import _coarse_field, _upsampled, _upsampled_at
    g = _coarse_field((H, W), scale, np.random.default_rng(1))
    rng = np.random.default_rng(2)
    r, c = rng.integers(0, H, 5000), rng.integers(0, W, 5000)
    at = _upsampled_at((H, W), scale, g, r, c)
    assert at.tobytes() == _upsampled((H, W), scale, g)[r, c].tobytes()


def _sample(depth, cfg, seed, n, **kw):
    return sample_valid_pixels(depth, INTR, B, cfg, np.random.default_rng(seed), n, **kw)


def test_sampled_pixels_are_valid_in_their_frame_and_the_frame_is_optional():
    depth, ids = _scene()
    kw = dict(material_at=ids.ravel().__getitem__, material_names=NAMES)
    cfg = noise_preset("d455_harsh")
    a = _sample(depth, cfg, 3, 20000, **kw)
    b = _sample(depth, cfg, 3, 20000, depth_image=True, **kw)
    # the whole frame only adds the image: the same pixels, depths and flags
    for f in ("idx", "depth_m", "flying"):
        assert getattr(a, f).tobytes() == getattr(b, f).tobytes(), f
    assert a.depth_image is None and a.sigma_d_px == b.sigma_d_px
    assert np.all(np.diff(a.idx) > 0) and len(a.idx) == 20000
    img = b.depth_image
    assert img.ravel()[a.idx].tobytes() == a.depth_m.tobytes()
    assert np.all(a.depth_m > 0)
    # the frame follows the model as apply_noise does: valid fraction, range, artefacts
    ref = run(depth, cfg, seed=3, material_ids=ids, material_names=NAMES)
    assert (img > 0).mean() == pytest.approx(ref.valid.mean(), abs=0.03)
    v = img[img > 0]
    assert v.min() >= cfg.min_range_m and v.max() <= cfg.max_range_m
    assert not (img > 0)[ref.masks["shadow"]].any()   # geometry: the same pixels
    assert not (img > 0)[ref.masks["left_band"]].any()
    assert not (img > 0)[~np.isfinite(depth) | (depth <= 0)].any()
    assert a.flying.any()


def test_sampled_pixels_are_a_uniform_draw_of_the_valid_ones():
    # metal (left of column 300) drops half its pixels in blobs: a uniform draw of the valid
    # pixels puts picks there in proportion to the valid pixels there
    ids = np.full((H, W), NAMES.index("concrete"), np.int16)
    ids[:, :300] = NAMES.index("metal")
    cfg = quiet(material_dropout={"metal": 0.5}, material_blob_scale_px=6.0,
                sigma_d_px_range=(0.1, 0.1))
    shares, expected = [], []
    for s in range(6):
        p = _sample(wall(2.0), cfg, s, 30000, material_at=ids.ravel().__getitem__,
                    material_names=NAMES, depth_image=True)
        valid = p.depth_image > 0
        shares.append(np.mean(p.idx % W < 300))
        expected.append(valid[:, :300].sum() / valid.sum())
    # binomial spread of one share: sqrt(0.2 * 0.8 / 30000) = 0.0023
    np.testing.assert_allclose(shares, expected, atol=0.01)
    assert 0.15 < np.mean(expected) < 0.25


def test_sampled_depth_noise_follows_the_z_squared_law():
    sigma_d, z = 0.2, 2.0
    cfg = quiet(sigma_d_px_range=(sigma_d, sigma_d))
    p = _sample(wall(z), cfg, 1, 50000)
    d = FB / p.depth_m.astype(np.float64)
    assert np.std(d) == pytest.approx(sigma_d, rel=0.03)
    assert abs(np.mean(d) - FB / z) < 0.005


def test_clean_sampling_is_one_choice_over_the_surface_pixels():
    depth, _ = _scene()
    rng = np.random.default_rng(4)
    p = sample_valid_pixels(depth, INTR, B, noise_preset("clean"), rng, 5000)
    flat = np.flatnonzero(np.isfinite(depth) & (depth > 0))
    ref = np.random.default_rng(4)
    ref.integers(0, 2**63 - 1, size=6, dtype=np.int64)   # apply_noise's block of stream seeds
    np.testing.assert_array_equal(p.idx, flat[np.sort(ref.choice(len(flat), 5000, replace=False))])
    assert p.depth_m.tobytes() == depth.ravel()[p.idx].tobytes() and not p.flying.any()
    assert rng.random() == ref.random()
    few = sample_valid_pixels(depth, INTR, B, noise_preset("clean"), rng, H * W)
    assert len(few.idx) == len(flat)   # fewer valid pixels than asked: all of them


@pytest.mark.parametrize("kw,match", [
    (dict(n=0), "n must be a positive integer, got 0"),
    (dict(n=2.5), "n must be a positive integer, got 2.5"),
    (dict(n=10, candidates=np.ones((3, 3), bool)), r"candidates must have shape \(480, 848\)"),
    (dict(n=10, material_at=lambda i: i), "material_names is required"),
])
def test_sample_bad_arguments_raise_naming_them(kw, match):
    with pytest.raises(ValueError, match=match):
        sample_valid_pixels(wall(2.0), INTR, B, noise_preset("d455"), np.random.default_rng(0),
                            **kw)
