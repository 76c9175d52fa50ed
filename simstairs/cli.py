"""Command line: `simstairs <command> key=value ...` with Hydra overrides.

Hydra composes `conf/<command>.yaml` (with its groups, e.g. `stairs=residential`); the result
is validated against the command's structured-config dataclass and passed to `run(cfg)`.
"""

from __future__ import annotations

import os
import sys
from importlib import import_module

from simstairs.config import ConfigError, conf_dir, to_schema

# command -> (module with run(cfg), schema dotted name, one-line help)
COMMANDS = {
    "demo": ("simstairs.apps.demo", "simstairs.apps.demo:DemoConfig",
             "the main job on a small default: scene, dataset, view, modeling vs truth"),
    "scene": ("simstairs.apps.scene", "simstairs.config:SceneConfig",
              "sample one staircase; write MJCF, mesh, truth JSON and a PNG render"),
    "generate": ("simstairs.apps.generate", "simstairs.dataset.generate:GenerateConfig",
                 "render a labeled synthetic dataset (shards + manifest), resumable"),
    "view": ("simstairs.apps.view", "simstairs.apps.view:ViewConfig",
             "PNG of one sample: depth, classes, steps, truth centres and normals"),
    "predict": ("simstairs.apps.predict", "simstairs.apps.predict:PredictConfig",
                "segment + model one cloud (PLY, PCD, TXT, our samples) -> model.json (+ PNG)"),
    "eval": ("simstairs.apps.eval", "simstairs.eval.evaluate:EvalConfig",
             "segmenter + modeling over datasets -> the paper's metrics table"),
    "train": ("simstairs.apps.train", "simstairs.nn.train:TrainConfig",
              "train the PointNet++ tread segmenter (weighted sim/real sources)"),
    "ablate": ("simstairs.apps.ablate", "simstairs.nn.ablate:AblateConfig",
               "the paper's Table I ablation on synthetic val + generalization sets"),
    "realism": ("simstairs.apps.realism", "simstairs.apps.realism:RealismConfig",
                "sim-to-real statistics of a real capture vs a simulated dataset -> JSON + PNGs"),
    "calibrate": ("simstairs.apps.calibrate", "simstairs.calibrate:CalibrateConfig",
                  "fit the depth-noise model to a real depth capture -> sensor preset + report"),
    "label": ("simstairs.apps.label", "simstairs.apps.label:LabelConfig",
              "label a real capture for review (TXT/PLY + PNG + per-tread confidence)"),
    "regress": ("simstairs.apps.regress", "simstairs.eval.regress:RegressConfig",
                "known-geometry regression suite; exit 1 when outside tolerance"),
}


def _schema(dotted: str):
    mod, name = dotted.split(":")
    return getattr(import_module(mod), name)


_MISSING = object()


def _schema_node(schema, key: str):
    """None when the dotted `key` names a field of the schema (or lies inside a free-form
    dict / list field), else (the part not found, the dotted path to its parent, the valid
    keys there)."""
    from omegaconf import DictConfig, OmegaConf

    node = OmegaConf.structured(schema)
    path: list[str] = []
    for part in key.split("."):
        if not isinstance(node, DictConfig) or node._is_none() or node._is_missing():
            return None
        if OmegaConf.get_type(node) is dict:  # a free-form mapping (e.g. kind_weights)
            return None
        if part not in node:
            return part, ".".join(path), sorted(node.keys())
        node = node._get_node(part)
        path.append(part)
    return None


def check_override_keys(command: str, schema, overrides: list[str]) -> None:
    """ConfigError for an override whose key is not in the command's schema: it names the
    key and lists the valid ones (never suggests `+key`, which the schema refuses too)."""
    for o in overrides:
        key, sep, _ = o.partition("=")
        key = key.lstrip("+~")
        if not sep or not key or key.startswith("hydra") or "@" in key or "/" in key:
            continue
        bad = _schema_node(schema, key)
        if bad is not None:
            part, where, valid = bad
            scope = f"{schema.__name__}.{where}" if where else schema.__name__
            raise ConfigError(f"{command}: unknown key {key!r} ({part!r} is not a field of "
                              f"{scope}); valid keys{' under ' + where if where else ''}: "
                              f"{', '.join(valid)}")


def compose(command: str, overrides: list[str]):
    """The validated config object of `command` with Hydra `overrides` applied.

    Every key of the command's schema can be set, also one its YAML preset does not list;
    an unknown key is a ConfigError naming it with the valid keys."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.errors import HydraException
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    if command not in COMMANDS:
        raise ConfigError(f"unknown command {command!r}; commands: {', '.join(COMMANDS)}")
    schema = _schema(COMMANDS[command][1])
    check_override_keys(command, schema, overrides)
    groups = {d.name for d in conf_dir().iterdir() if d.is_dir()}
    try:
        with initialize_config_dir(config_dir=str(conf_dir()), version_base=None):
            plain = [o for o in overrides if "=" in o and not o.startswith(("+", "~"))
                     and o.partition("=")[0] not in groups]
            if plain:
                # keys of the schema that the YAML preset does not list are appended
                base = hydra_compose(config_name=command,
                                     overrides=[o for o in overrides if o not in plain])
                overrides = [("+" + o) if OmegaConf.select(base, o.partition("=")[0],
                                                           default=_MISSING) is _MISSING
                             else o for o in overrides]
            cfg = hydra_compose(config_name=command, overrides=overrides)
    except (HydraException, OmegaConfBaseException) as e:
        raise ConfigError(f"{command}: {e}") from e
    return to_schema(schema, cfg)


def usage() -> str:
    lines = ["usage: simstairs <command> [key=value ...]   (Hydra overrides)", "", "commands:"]
    lines += [f"  {name:10s} {h}" for name, (_, _, h) in COMMANDS.items()]
    lines += ["", "show a command's resolved config: simstairs <command> --cfg"]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(usage())
        return 0
    # MuJoCo reads MUJOCO_GL when it is first imported (below, by the command): offscreen
    # rendering without a display through Mesa's EGL unless the caller chose another back end
    os.environ.setdefault("MUJOCO_GL", "egl")
    command, overrides = argv[0], argv[1:]
    show = "--cfg" in overrides
    overrides = [o for o in overrides if o != "--cfg"]
    try:
        cfg = compose(command, overrides)
        if show:
            from omegaconf import OmegaConf

            print(OmegaConf.to_yaml(OmegaConf.structured(cfg)))
            return 0
        result = import_module(COMMANDS[command][0]).run(cfg)
    except (ConfigError, ValueError, LookupError, OSError, RuntimeError) as e:
        print(f"simstairs {command}: error: {e}", file=sys.stderr)
        return 2
    if isinstance(result, dict):
        for k, v in result.items():
            print(f"{k}: {v}")
    return int(result) if isinstance(result, int) else 0


if __name__ == "__main__":
    sys.exit(main())
