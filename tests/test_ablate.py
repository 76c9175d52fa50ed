"""`simstairs ablate` end to end on tiny sets (the shipped `small` preset is a CLI run)."""

from __future__ import annotations

import json

import pytest

from simstairs.cli import compose
from simstairs.apps.ablate import ROWS, AblateConfig, AblateSet, run
from simstairs.nn.pointnet2 import PointNet2Config
from simstairs.nn.train import OptimConfig

TINY = PointNet2Config(width="lite", npoints=[128, 32, 8, 4], nsample=8, input_points=512,
                       num_steps=8)


def _cfg(out, rows):
    return AblateConfig(out=str(out), workers=1, model=TINY,
                        train_set=AblateSet("residential", "d455", 6, 0),
                        val_set=AblateSet("residential", "d455", 3, 1),
                        gen_set=AblateSet("industrial_open", "d455_harsh", 3, 2),
                        train=OptimConfig(epochs=1, batch_size=2, val_every=0),
                        samples_per_epoch=4, rows=rows, progress=False)


def _check(out, rows):
    res = json.loads((out / "ablation.json").read_text())["rows"]
    assert list(res) == rows
    for r in rows:
        for split in ("val", "gen"):
            assert res[r][split]["num_frames"] == 3
    md = (out / "ablation.md").read_text()
    for r in rows:
        assert f"| {r} |" in md and f"| Gen-{r} |" in md
    return res


def test_ablate_rows_share_the_baseline_net_for_nocor(tmp_path):
    res = _check_run(tmp_path, ["Baseline", "NoCor", "RBS"])
    # NoCor is the Baseline net: the same segmentation, so the same tread counts
    assert res["NoCor"]["val"]["FP_pct"] == res["Baseline"]["val"]["FP_pct"]
    assert res["NoCor"]["val"]["FN_pct"] == res["Baseline"]["val"]["FN_pct"]
    assert not (tmp_path / "runs" / "NoCor").exists()


def _check_run(out, rows):
    run(_cfg(out, rows))
    return _check(out, rows)


def test_ablate_preset_and_bad_rows(tmp_path):
    cfg = compose("ablate", [f"out={tmp_path}"])
    assert cfg.rows == list(ROWS) and cfg.model.width == "lite" and cfg.train_set.n == 600
    with pytest.raises(ValueError, match="unknown row"):
        run(_cfg(tmp_path, ["Baseline", "Dropout"]))


@pytest.mark.slow
def test_ablate_all_rows(tmp_path):
    _check_run(tmp_path, list(ROWS))


def test_cli_ablate_config_equals_the_schema_defaults():
    assert compose("ablate", []) == AblateConfig()
