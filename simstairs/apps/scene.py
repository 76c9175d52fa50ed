"""`simstairs scene`: sample one staircase and write its MJCF, mesh, truth and a render."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from simstairs.config import SceneConfig
from simstairs.io.files import atomic_write_bytes, ensure_out_dir, write_json
from simstairs.procgen.geometry import build_geometry
from simstairs.procgen.mesh import export_mesh
from simstairs.procgen.mjcf import compile_model, write_mjcf
from simstairs.procgen.spec import sample_spec, validate_ranges
from simstairs.procgen.truth import stair_truth
from simstairs.validation import check_int
from simstairs.versions import package_versions


def run(cfg: SceneConfig) -> dict[str, Path]:
    """Write scene.xml, geom_labels.json, mesh.<fmt> (+ labels), spec.json, truth.json,
    config.yaml and scene.png into `cfg.out`; returns the written paths by role."""
    for fmt in cfg.mesh_formats:
        if fmt not in ("ply", "obj", "glb"):
            raise ValueError(f"mesh_formats: unknown format {fmt!r} (use ply, obj, glb)")
    validate_ranges(cfg.stairs)
    for name in ("render_width", "render_height"):
        check_int(getattr(cfg, name), name)
    out = ensure_out_dir(cfg.out)  # after every check: a rejected config creates nothing
    rng = np.random.default_rng(cfg.seed)
    spec = sample_spec(cfg.stairs, rng)
    geom = build_geometry(spec)
    truth = stair_truth(spec)
    paths: dict[str, Path] = {"mjcf": write_mjcf(geom, out)}
    for fmt in cfg.mesh_formats:
        paths[f"mesh_{fmt}"] = export_mesh(geom, out / f"mesh.{fmt}")
    paths["spec"] = write_json(out / "spec.json", spec.to_dict())
    paths["truth"] = write_json(out / "truth.json", truth.to_dict())
    meta = {"config": OmegaConf.to_container(OmegaConf.structured(cfg)), "seed": cfg.seed,
            "versions": package_versions()}
    paths["config"] = atomic_write_bytes(out / "config.yaml", OmegaConf.to_yaml(meta).encode())
    if cfg.render:
        from simstairs.procgen.preview import render_preview
        from simstairs.viz import save_rgb

        model, _ = compile_model(geom)
        img = render_preview(model, geom, cfg.render_width, cfg.render_height)
        paths["png"] = save_rgb(out / "scene.png", img)
    return paths
