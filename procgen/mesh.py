"""Triangle-mesh export of the scene via trimesh, with per-face labels.

Every face carries class, step and material ids. PLY stores them as face properties
(`cls`, `step`, `material`); OBJ and GLB cannot carry per-face integers portably, so each
export also writes `<name>.labels.npz` beside the mesh (face-aligned arrays).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import trimesh

from .geometry import StairGeometry
from .spec import MATERIALS

# trimesh box face order -> our face order (+x, -x, +y, -y, +z, -z) is resolved by normals
_AXES = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)


def scene_mesh(geom: StairGeometry) -> trimesh.Trimesh:
    """One mesh of all boxes; `mesh.metadata['face_labels']` holds (F,) cls, step, material."""
    parts, cls, step, mat = [], [], [], []
    for box in geom.boxes:
        T = np.eye(4)
        T[:3, :3] = box.R
        T[:3, 3] = box.center
        m = trimesh.creation.box(extents=2 * box.half, transform=T)
        local_n = m.face_normals @ box.R  # face normals in box axes
        face_axis = np.argmax(local_n @ _AXES.T, axis=1)
        cls.append(box.face_classes()[face_axis])
        step.append(np.full(len(m.faces), box.step, np.int16))
        mat.append(np.full(len(m.faces), MATERIALS.index(box.material), np.int16))
        parts.append(m)
    mesh = trimesh.util.concatenate(parts)
    mesh.metadata["face_labels"] = {
        "cls": np.concatenate(cls).astype(np.uint8), "step": np.concatenate(step),
        "material": np.concatenate(mat)}
    return mesh


def export_mesh(geom: StairGeometry, path: str | os.PathLike) -> Path:
    """Write the scene mesh as OBJ, PLY or GLB (by suffix) plus `<path>.labels.npz`."""
    path = Path(path)
    fmt = path.suffix.lower().lstrip(".")
    if fmt not in ("obj", "ply", "glb"):
        raise ValueError(f"mesh path must end in .obj, .ply or .glb, got {str(path)!r}")
    mesh = scene_mesh(geom)
    labels = mesh.metadata["face_labels"]
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".tmp" + path.suffix)
    if fmt == "ply":
        for k, v in labels.items():
            mesh.face_attributes[k] = v
        data = trimesh.exchange.ply.export_ply(mesh, encoding="binary", include_attributes=True)
    else:
        data = mesh.export(file_type=fmt)
    tmp.write_bytes(data if isinstance(data, bytes) else data.encode())
    os.replace(tmp, path)
    lab_path = path.with_name(path.name + ".labels.npz")
    tmp_lab = lab_path.with_name(lab_path.name + ".tmp.npz")
    np.savez(tmp_lab, material_names=np.array(MATERIALS), **labels)
    os.replace(tmp_lab, lab_path)
    return path
