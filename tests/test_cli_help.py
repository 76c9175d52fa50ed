"""`simstairs <command> --help`: purpose, keys with defaults and docs; unknown keys and
commands answered with the nearest known ones."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import dataclass, field

import pytest

from simstairs.cli import COMMANDS, main
from simstairs.cli_help import config_keys, field_docs, fmt_value, nearest_keys


def _help(capsys, *argv: str) -> str:
    assert main(list(argv)) == 0
    out = capsys.readouterr()
    assert not out.err
    return out.out


def _row(text: str, key: str) -> str:
    """The help line of `key` (`  key=value  doc`); the doc may be on the next line."""
    lines = text.splitlines()
    for i, line in enumerate(lines):
        if line.startswith(f"  {key}="):
            nxt = lines[i + 1] if i + 1 < len(lines) else ""
            return line + (" " + nxt.strip() if nxt.startswith("      ") else "")
    raise AssertionError(f"no row for {key!r} in:\n{text}")


def test_generate_help(capsys):
    out = _help(capsys, "generate", "--help")
    assert out.startswith("usage: simstairs generate ")
    assert "render a labeled synthetic dataset" in out  # its purpose
    assert _row(out, "n").startswith("  n=64")
    assert "consecutive samples sharing one staircase" in _row(out, "views_per_scene")
    assert _row(out, "stairs.rise_m").startswith("  stairs.rise_m=[0.1, 0.22]")  # nested: dotted
    assert "per-step irregularity" in _row(out, "stairs.rise_jitter_m")  # a `#:` comment
    assert "stairs=default" in out and "residential" in out  # the presets of a group
    assert "Hydra" not in out and "Lexer" not in out


def test_predict_help_short_flag_and_docstring_docs(capsys):
    out = _help(capsys, "predict", "-h")
    assert "e.g. simstairs predict input=FILE" in out  # the app module's usage line
    assert _row(out, "segmenter").startswith("  segmenter=baseline")
    assert _row(out, "max_points").startswith("  max_points=10000")
    # from BaselineConfig's docstring (`normal_knn: neighbours per point ...`)
    assert "neighbours per point" in _row(out, "baseline.normal_knn")
    assert _row(out, "up").startswith("  up=[]")


def test_eval_help(capsys):
    out = _help(capsys, "eval", "--help")
    assert "eval: segmenter + modeling over datasets" in out
    assert _row(out, "dataset").startswith("  dataset=[dataset]")
    assert _row(out, "settings").startswith("  settings=[imu, cloud_only]")
    assert _row(out, "modeling.min_points").startswith("  modeling.min_points=30")
    assert "a tread needs this many points" in _row(out, "min_visible_points")
    assert _row(out, "baseline.plane_method").startswith("  baseline.plane_method=height")


def test_help_shows_the_values_of_the_overrides_before_it(capsys):
    out = _help(capsys, "generate", "stairs=industrial_open", "seed=7", "--help")
    assert "stairs=industrial_open" in out and _row(out, "seed").startswith("  seed=7")
    assert _row(out, "stairs.open_riser_prob").startswith("  stairs.open_riser_prob=1.0")


def test_every_command_has_help(capsys):
    for command in COMMANDS:
        out = _help(capsys, command, "--help")
        assert out.startswith(f"usage: simstairs {command} "), command
        assert f"\n{command}: " in out and "config keys" in out, command


def test_top_level_help_lists_the_commands(capsys):
    for argv in ([], ["--help"], ["-h"], ["help"]):
        out = _help(capsys, *argv)
        for name, (_, _, purpose) in COMMANDS.items():
            assert f"  {name:10s} {purpose}" in out
        assert "simstairs <command> --help" in out
    assert _help(capsys, "help", "view").startswith("usage: simstairs view ")


def test_unknown_key_names_the_nearest_keys(capsys):
    assert main(["eval", "segmentr=baseline"]) == 2
    err = capsys.readouterr().err
    assert "unknown key 'segmentr'" in err and "did you mean 'segmenter'" in err
    assert "+segmentr" not in err
    assert main(["eval", "min_point=3"]) == 2  # a nested key, by its last part
    assert "'modeling.min_points'" in capsys.readouterr().err
    assert main(["generate", "stairs.rise=[0.1,0.2]"]) == 2
    assert "did you mean 'stairs.rise_m'" in capsys.readouterr().err
    assert main(["eval", "segmentr=baseline", "--help"]) == 2  # --help does not hide it
    assert "did you mean 'segmenter'" in capsys.readouterr().err
    assert main(["evl", "--help"]) == 2
    assert "did you mean 'eval'" in capsys.readouterr().err


def test_help_from_the_command_line():
    """The console script's path: `eval --help` was a Hydra lexer error."""
    out = subprocess.run([sys.executable, "-m", "simstairs.cli", "eval", "--help"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "modeling.min_points=30" in out.stdout


@dataclass
class _Inner:
    """Inner part.

    depth: how deep it is, continued
        on the next line.
    """

    depth: int = 2


@dataclass
class _Doc:
    """Schema for the parser test.

    a, b: two fields, one text; c: a third after a semicolon.
    """

    #: from a comment block
    #: of two lines
    x: float = 1.5
    y: list[str] = field(default_factory=lambda: ["p", "q"])  #: a trailing comment
    a: int = 0
    b: int = 1
    c: str = ""
    inner: _Inner = field(default_factory=_Inner)
    plain: bool = True


def test_field_docs_and_keys():
    d = field_docs(_Doc)
    assert d["x"] == "from a comment block of two lines"
    assert d["y"] == "a trailing comment"
    assert d["a"] == d["b"] == "two fields, one text"
    assert d["c"] == "a third after a semicolon."
    assert "plain" not in d
    assert field_docs(_Inner)["depth"] == "how deep it is, continued on the next line."
    rows = {k: (v, doc) for k, v, doc in config_keys(_Doc())}
    assert rows["inner.depth"] == (2, "how deep it is, continued on the next line.")
    assert rows["y"] == (["p", "q"], "a trailing comment")
    assert fmt_value(["p", "q"]) == "[p, q]" and fmt_value(None) == "null"
    assert fmt_value("") == "''" and fmt_value(True) == "true"
    assert fmt_value(list(range(100))).endswith("(100 items)")
    assert nearest_keys("inner.dept", ["inner.depth"], _Doc) == ["inner.depth"]
    assert nearest_keys("zzzz", ["x", "y"], _Doc) == []


@pytest.mark.parametrize("argv", [["scene", "--help", "--cfg"], ["scene", "--cfg", "-h"]])
def test_help_wins_over_cfg(argv, capsys):
    assert "config keys" in _help(capsys, *argv)
