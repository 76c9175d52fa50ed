"""The `scene` command: config composition, presets, errors, written files."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest
from omegaconf import OmegaConf

from simstairs.apps import scene
from simstairs.cli import compose, main
from simstairs.config import ConfigError, SceneConfig, conf_dir, load_preset
from simstairs.procgen.spec import StairRanges, StairSpec


def test_default_preset_equals_schema_defaults():
    assert load_preset(StairRanges, conf_dir() / "stairs" / "default.yaml") == StairRanges()


@pytest.mark.parametrize("preset", ["residential", "public", "industrial_open", "irregular"])
def test_presets_compose_and_sample(preset, tmp_path):
    cfg = compose("scene", [f"stairs={preset}", "seed=5", f"out={tmp_path}", "render=false"])
    assert isinstance(cfg, SceneConfig)
    paths = scene.run(cfg)
    spec = StairSpec.from_dict(json.loads(paths["spec"].read_text()))
    lo, hi = cfg.stairs.rise_m
    j = cfg.stairs.rise_jitter_m
    assert all(lo - j - 1e-9 <= r <= hi + j + 1e-9 for r in spec.rises_m)
    if preset == "industrial_open":
        assert spec.open_risers
    if preset == "irregular":  # rises vary by up to +-2 cm, treads slope up to 3 deg
        assert cfg.stairs.rise_jitter_m == 0.02 and cfg.stairs.tread_slope_deg == 3.0
        assert max(abs(a) for a in spec.tread_slopes_rad) <= np.radians(3.0)
        assert np.ptp(spec.rises_m) > 0.005


def test_unknown_keys_and_bad_values_are_clear_errors():
    with pytest.raises(ConfigError, match="foo"):
        compose("scene", ["foo=1"])
    with pytest.raises(ConfigError, match="bogus"):
        compose("scene", ["+stairs.bogus=1"])
    with pytest.raises(ConfigError, match="seed"):
        compose("scene", ["seed=abc"])
    with pytest.raises(ConfigError, match="stairs/nope"):
        compose("scene", ["stairs=nope"])
    with pytest.raises(ConfigError, match="unknown command"):
        compose("sceen", [])


def test_scene_run_writes_loadable_outputs(tmp_path):
    cfg = SceneConfig(seed=3, out=str(tmp_path / "s"), mesh_formats=["ply", "glb"],
                      render_width=320, render_height=240)
    paths = scene.run(cfg)
    for key in ("mjcf", "mesh_ply", "mesh_glb", "spec", "truth", "config", "png"):
        assert paths[key].is_file() and paths[key].stat().st_size > 0, key
    model = mujoco.MjModel.from_xml_path(str(paths["mjcf"]))
    assert model.ngeom == len(json.loads((tmp_path / "s" / "geom_labels.json").read_text()))
    meta = OmegaConf.load(paths["config"])
    assert meta.seed == 3 and "mujoco" in meta.versions
    from PIL import Image

    img = np.asarray(Image.open(paths["png"]))
    assert img.shape == (240, 320, 3) and img.std() > 5  # a picture, not a blank frame
    assert not list((tmp_path / "s").glob("*.tmp*"))


def test_cli_main_exit_codes(tmp_path, capsys):
    assert main(["scene", f"out={tmp_path}", "render=false"]) == 0
    assert main(["scene", "nope=1"]) == 2
    assert "nope" in capsys.readouterr().err
    f = tmp_path / "afile"
    f.write_text("x")
    assert main(["scene", f"out={f}/sub", "render=false"]) == 2
    assert "out=" in capsys.readouterr().err
    assert main([]) == 0


@pytest.mark.parametrize("command", ["demo", "scene", "generate", "view", "predict", "eval",
                                     "train", "ablate", "label", "regress"])
def test_command_yaml_equals_schema_defaults(command):
    """conf/<command>.yaml restates the dataclass defaults (realism/calibrate YAMLs are
    presets for the Kinect v2 sample instead)."""
    from simstairs.cli import COMMANDS, _schema

    assert compose(command, []) == _schema(COMMANDS[command][1])()


def test_a_mapping_override_replaces_the_mapping():
    # Hydra and the schema would merge {u_turn: 1.0} into the default weights
    cfg = compose("generate", ["stairs.kind_weights={u_turn:1.0}", "n=3"])
    assert cfg.stairs.kind_weights == {"u_turn": 1.0} and cfg.n == 3
    cfg = compose("scene", ["stairs.kind_weights={l_turn: 2, straight: 1}"])
    assert cfg.stairs.kind_weights == {"l_turn": 2.0, "straight": 1.0}
    with pytest.raises(ConfigError, match="kind_weights"):
        compose("scene", ["stairs.kind_weights=[1, 2]"])


def test_spiral_scene_loads_in_mujoco(tmp_path):
    assert main(["scene", "stairs.kind_weights={spiral:1.0}", "seed=3", f"out={tmp_path}",
                 "render=false"]) == 0
    spec = StairSpec.from_dict(json.loads((tmp_path / "spec.json").read_text()))
    assert spec.kind == "spiral"
    model = mujoco.MjModel.from_xml_path(str(tmp_path / "scene.xml"))
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, i) for i in range(model.ngeom)]
    assert sum(n.startswith("tread_") for n in names) == spec.num_steps - 1
    assert any(n.startswith("column_") for n in names)
    truth = json.loads((tmp_path / "truth.json").read_text())
    assert truth["walkline_radius_m"] == pytest.approx(spec.walkline_radius_m)


def test_winder_scene_loads_in_mujoco(tmp_path):
    assert main(["scene", "stairs.kind_weights={winder:1.0}", "seed=4", f"out={tmp_path}",
                 "render=false"]) == 0
    spec = StairSpec.from_dict(json.loads((tmp_path / "spec.json").read_text()))
    assert spec.kind == "winder" and spec.winder_count >= 2
    model = mujoco.MjModel.from_xml_path(str(tmp_path / "scene.xml"))
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, i) for i in range(model.ngeom)]
    assert sum(n.startswith("tread_") for n in names) == spec.num_steps - 1


def test_worn_nosing_scene_loads_in_mujoco(tmp_path):
    assert main(["scene", "stairs=irregular", "stairs.worn_nosing_prob=1.0",
                 "stairs.kind_weights={straight:1.0}", "seed=5", f"out={tmp_path}",
                 "render=false"]) == 0
    spec = StairSpec.from_dict(json.loads((tmp_path / "spec.json").read_text()))
    assert 0.005 <= spec.nosing_wear_m <= 0.025
    model = mujoco.MjModel.from_xml_path(str(tmp_path / "scene.xml"))
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, i) for i in range(model.ngeom)]
    assert sum(n.startswith("tread_") for n in names) == len(spec.tread_steps)
    assert sum(n.startswith("nosing_") for n in names) == 3 * len(spec.tread_steps)
