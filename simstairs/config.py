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
    raise `ConfigError` naming the key and the value."""
    try:
        merged = OmegaConf.merge(OmegaConf.structured(schema), cfg)
        return OmegaConf.to_object(merged)  # type: ignore[return-value]
    except Exception as e:  # omegaconf raises several error types; all name the key
        raise ConfigError(f"invalid {schema.__name__} config: {e}") from e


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
