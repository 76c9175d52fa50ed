"""Command line: `simstairs <command> key=value ...` with Hydra overrides.

Hydra composes `conf/<command>.yaml` (with its groups, e.g. `stairs=residential`); the result
is validated against the command's structured-config dataclass and passed to `run(cfg)`.
`simstairs <command> --help` (or -h) lists the command's keys with their defaults and docs
(`simstairs.cli_help`); an unknown key is an error naming the nearest known ones.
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
    "ablate": ("simstairs.apps.ablate", "simstairs.apps.ablate:AblateConfig",
               "the paper's Table I ablation on synthetic val + generalization sets"),
    "realism": ("simstairs.apps.realism", "simstairs.apps.realism:RealismConfig",
                "sim-to-real statistics of a real capture vs a simulated dataset -> JSON + PNGs"),
    "calibrate": ("simstairs.apps.calibrate", "simstairs.sim2real.calibrate:CalibrateConfig",
                  "fit the depth-noise model to a real depth capture -> sensor preset + report"),
    "label": ("simstairs.apps.label", "simstairs.apps.label:LabelConfig",
              "label a real capture for review (TXT/PLY + PNG + per-tread confidence)"),
    "regress": ("simstairs.apps.regress", "simstairs.eval.regress:RegressConfig",
                "known-geometry regression suite; exit 1 when outside tolerance"),
}


def unknown_command(command: str) -> str:
    import difflib

    near = difflib.get_close_matches(command, list(COMMANDS), n=2, cutoff=0.6)
    hint = f"did you mean {' or '.join(repr(c) for c in near)}? " if near else ""
    return f"unknown command {command!r}; {hint}commands: {', '.join(COMMANDS)}"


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
            from simstairs.cli_help import nearest_keys

            part, where, valid = bad
            scope = f"{schema.__name__}.{where}" if where else schema.__name__
            near = nearest_keys(key, [f"{where}.{v}" if where else v for v in valid], schema)
            hint = (f"did you mean {' or '.join(repr(k) for k in near)}? " if near
                    else "no known key is close; ")
            raise ConfigError(f"{command}: unknown key {key!r} ({part!r} is not a field of "
                              f"{scope}); {hint}valid keys{' under ' + where if where else ''}: "
                              f"{', '.join(valid)} (`simstairs {command} --help` lists them all "
                              f"with their defaults)")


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
        raise ConfigError(unknown_command(command))
    schema = _schema(COMMANDS[command][1])
    check_override_keys(command, schema, overrides)
    groups = {d.name for d in conf_dir().iterdir() if d.is_dir()}
    # `key={a: 1}` on a mapping field (weights) replaces the mapping: Hydra and the schema
    # merge would add its keys to the default ones ('stairs.kind_weights={l_turn:1.0}' would
    # still draw straight flights)
    replaced = {o.partition("=")[0]: o.partition("=")[2] for o in overrides
                if "=" in o and not o.startswith(("+", "~")) and _mapping_field(schema, o.partition("=")[0])}
    overrides = [o for o in overrides if o.partition("=")[0] not in replaced]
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
    obj = to_schema(schema, cfg)
    for key, text in replaced.items():
        _replace_mapping(obj, key, text, command)
    return obj


def _mapping_field(schema, key: str) -> bool:
    """Whether the dotted `key` names a mapping-typed field (dict[...]) of the schema."""
    import dataclasses
    import typing

    t = schema
    for part in key.split("."):
        if not (isinstance(t, type) and dataclasses.is_dataclass(t)):
            return False
        hints = typing.get_type_hints(t)
        if part not in hints:
            return False
        t = hints[part]
    return typing.get_origin(t) is dict


def _replace_mapping(obj, key: str, text: str, command: str) -> None:
    """Set the mapping field `key` of the config object to the override's value `text`."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from omegaconf import OmegaConf

    try:
        value = OverridesParser.create().parse_override(f"{key}={text}").value()
    except Exception as e:  # the parser's own error types
        raise ConfigError(f"{command}: {key}={text}: not a mapping ({e})") from e
    if not isinstance(value, dict):
        raise ConfigError(f"{command}: {key} must be a mapping like {{name: value}}; got {text!r}")
    *parents, last = key.split(".")
    owner = obj
    for part in parents:
        owner = getattr(owner, part)
    # typed like the field (e.g. floats): a schema-checked copy of the owner with the mapping
    node = OmegaConf.structured(owner)
    try:
        node[last] = value
    except Exception as e:
        raise ConfigError(f"{command}: invalid {key}={text}: {e}") from e
    setattr(owner, last, OmegaConf.to_container(node[last]))


def usage() -> str:
    lines = ["usage: simstairs <command> [key=value ...]   (Hydra overrides)", "", "commands:"]
    lines += [f"  {name:10s} {h}" for name, (_, _, h) in COMMANDS.items()]
    lines += ["", "a command's keys, defaults and docs: simstairs <command> --help",
              "show a command's resolved config: simstairs <command> --cfg"]
    return "\n".join(lines)


def _preset_groups(command: str, overrides: list[str]) -> dict[str, tuple[str, list[str]]]:
    """Config group -> (chosen preset, all its presets) for the groups in the defaults list of
    conf/<command>.yaml; `group=preset` overrides choose."""
    from omegaconf import OmegaConf

    root = conf_dir()
    defaults = OmegaConf.to_container(OmegaConf.load(root / f"{command}.yaml")).get("defaults", [])
    chosen = {k: str(v) for d in defaults if isinstance(d, dict) for k, v in d.items()}
    for o in overrides:
        k, sep, v = o.partition("=")
        if sep and k in chosen:
            chosen[k] = v
    return {g: (c, sorted(f.stem for f in (root / g).glob("*.yaml")))
            for g, c in chosen.items() if (root / g).is_dir()}


def command_help(command: str, overrides: list[str] | None = None) -> str:
    """The text of `simstairs <command> --help` (defaults: the composed config, with any
    `overrides` given before --help applied)."""
    from simstairs.cli_help import command_help as text
    from simstairs.cli_help import yaml_comments

    if command not in COMMANDS:
        raise ConfigError(unknown_command(command))
    module, dotted, one_line = COMMANDS[command]
    overrides = list(overrides or [])
    cfg = compose(command, overrides)
    groups = _preset_groups(command, overrides)
    docs = yaml_comments(conf_dir() / f"{command}.yaml")
    for g, (chosen, _) in groups.items():
        docs.update({f"{g}.{k}": c for k, c in
                     yaml_comments(conf_dir() / g / f"{chosen}.yaml").items()})
    return text(command, module, one_line, _schema(dotted), cfg, groups, docs)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(usage())
        return 0
    if argv[0] == "help":  # `simstairs help [command]`: `simstairs <command> --help`
        if len(argv) == 1:
            print(usage())
            return 0
        argv = [argv[1], "--help"]
    # MuJoCo reads MUJOCO_GL when it is first imported (below, by the command): offscreen
    # rendering without a display through Mesa's EGL unless the caller chose another back end
    os.environ.setdefault("MUJOCO_GL", "egl")
    command, overrides = argv[0], argv[1:]
    if "-h" in overrides or "--help" in overrides:  # before Hydra, which cannot parse them
        try:
            print(command_help(command, [o for o in overrides
                                         if o not in ("-h", "--help", "--cfg")]))
        except (ConfigError, ValueError, LookupError, OSError, RuntimeError) as e:
            print(f"simstairs {command}: error: {e}", file=sys.stderr)
            return 2
        return 0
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
