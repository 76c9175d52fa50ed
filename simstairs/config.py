"""Structured-config schemas of the commands (the single source of defaults).

YAML files under `conf/` are named presets of these dataclasses; Hydra is used only at the
CLI edge (`simstairs.cli`), and each command is a plain `run(cfg)` that tests call directly.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from omegaconf import OmegaConf

from simstairs.procgen.spec import StairRanges

T = TypeVar("T")


@dataclass
class SceneConfig:
    """`simstairs scene`: one sampled staircase -> MJCF, mesh, truth JSON, PNG render."""

    stairs: StairRanges = field(default_factory=StairRanges)
    seed: int = 0
    out: str = "scene"
    #: mesh formats written (any of ply, obj, glb)
    mesh_formats: list[str] = field(default_factory=lambda: ["ply"])
    render: bool = True
    render_width: int = 960
    render_height: int = 640


class ConfigError(ValueError):
    """A configuration key or value that the schema does not accept."""


def to_schema(schema: type[T], cfg: Any) -> T:
    """Validate a DictConfig/dict against a dataclass schema; unknown keys and wrong types
    raise `ConfigError` naming the key and the value. A mapping field the config gives
    (e.g. `stairs.kind_weights`) is the config's mapping, not merged into the default one:
    `{u_turn: 1.0}` means u-turns only."""
    try:
        merged = OmegaConf.merge(OmegaConf.structured(schema), cfg)
        obj = OmegaConf.to_object(merged)
    except Exception as e:  # omegaconf raises several error types; all name the key
        raise ConfigError(f"invalid {schema.__name__} config: {e}") from e
    _given_mappings(obj, cfg)
    return obj  # type: ignore[return-value]


def _given_mappings(obj: Any, src: Any) -> None:
    """In the dataclass `obj` (the merged config), cut every dict field that `src` (the
    given config) sets down to the keys `src` gives, recursively."""
    import dataclasses

    if not dataclasses.is_dataclass(obj) or not hasattr(src, "keys"):
        return
    for f in dataclasses.fields(obj):
        if f.name not in src:
            continue
        value, given = getattr(obj, f.name), src[f.name]
        if isinstance(value, dict) and hasattr(given, "keys"):
            setattr(obj, f.name, {k: value[k] for k in given})
        else:
            _given_mappings(value, given)


def load_preset(schema: type[T], path: str | Path) -> T:
    """A YAML preset file validated against `schema`."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"config preset not found: {path}")
    return to_schema(schema, OmegaConf.load(path))


def conf_dir() -> Path:
    """The repository's `conf/` folder (presets)."""
    d = Path(__file__).resolve().parent.parent / "conf"
    if not d.is_dir():
        raise ConfigError(f"conf/ folder not found at {d}; install simstairs with `pip install -e .`")
    return d
