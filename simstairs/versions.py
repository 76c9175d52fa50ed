"""Package versions recorded with every generated artefact."""

from __future__ import annotations

import platform
import sys
from importlib import metadata

_PACKAGES = ("simstairs", "numpy", "scipy", "trimesh", "mujoco", "open3d-cpu", "open3d", "torch",
             "hydra-core", "omegaconf")


def package_versions() -> dict[str, str]:
    out = {"python": sys.version.split()[0], "platform": platform.platform(),
           "machine": platform.machine()}
    for name in _PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            continue
    return out
