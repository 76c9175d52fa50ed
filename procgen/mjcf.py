"""MuJoCo scene assembly with `mujoco.MjSpec`, and the geom-id -> (class, step, material) table.

Geom names encode class and step (`tread_s03_012`: kind, step index, running number); the
explicit `GeomLabels` table is what downstream code uses, so nothing has to parse names.
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from .geometry import CLASS_NAMES, StairGeometry
from .spec import MATERIALS

# Display colours of materials (RGBA) for the scene render; the sensor ignores them.
MATERIAL_RGBA = {
    "concrete": (0.62, 0.62, 0.60, 1), "wood": (0.62, 0.44, 0.26, 1),
    "carpet": (0.45, 0.20, 0.22, 1), "tile": (0.85, 0.85, 0.80, 1),
    "painted": (0.80, 0.82, 0.86, 1), "metal": (0.55, 0.58, 0.62, 1),
    "stone": (0.50, 0.50, 0.45, 1), "plaster": (0.92, 0.90, 0.86, 1),
}
_NAME_RE = re.compile(r"^(?P<kind>[a-z]+)_s(?P<step>\d+)_(?P<i>\d+)$")


@dataclass(frozen=True)
class GeomLabels:
    """Labels per MuJoCo geom id (arrays indexed by geom id).

    cls_top: (G,) uint8 class of the geom's local +z face; cls_sides: (G,) uint8 class of its
    other faces; step: (G,) int16; material: (G,) int16 index into `material_names`.
    """

    names: tuple[str, ...]
    cls_top: np.ndarray
    cls_sides: np.ndarray
    step: np.ndarray
    material: np.ndarray
    material_names: tuple[str, ...] = MATERIALS

    def to_json(self) -> list[dict]:
        return [{"geom_id": i, "name": n, "class": int(self.cls_top[i]),
                 "class_name": CLASS_NAMES[self.cls_top[i]], "side_class": int(self.cls_sides[i]),
                 "step": int(self.step[i]), "material": self.material_names[self.material[i]]}
                for i, n in enumerate(self.names)]

    @staticmethod
    def from_json(rows: list[dict]) -> GeomLabels:
        return GeomLabels(
            names=tuple(r["name"] for r in rows),
            cls_top=np.array([r["class"] for r in rows], np.uint8),
            cls_sides=np.array([r["side_class"] for r in rows], np.uint8),
            step=np.array([r["step"] for r in rows], np.int16),
            material=np.array([MATERIALS.index(r["material"]) for r in rows], np.int16))


def build_mjspec(geom: StairGeometry, offscreen_size: tuple[int, int] = (1280, 720)) -> mujoco.MjSpec:
    """A `MjSpec` with one static box geom per `Box` (names encode class and step)."""
    spec = mujoco.MjSpec()
    spec.modelname = "simstairs"
    spec.visual.global_.offwidth = int(offscreen_size[0])
    spec.visual.global_.offheight = int(offscreen_size[1])
    spec.visual.map.znear = 0.01
    spec.stat.extent = 10.0
    spec.stat.center = geom.T_world_stair[:3, 3]
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.55, 0.55, 0.55]
    light = spec.worldbody.add_light()
    light.pos = [0, 0, 6]
    light.dir = [0.2, 0.3, -1]
    for box in geom.boxes:
        q = np.zeros(4)
        mujoco.mju_mat2Quat(q, np.ascontiguousarray(box.R).ravel())
        g = spec.worldbody.add_geom()
        g.name = box.name
        g.type = mujoco.mjtGeom.mjGEOM_BOX
        g.size = box.half
        g.pos = box.center
        g.quat = q
        g.rgba = MATERIAL_RGBA[box.material]
        g.contype = 0  # static scenery: no collisions needed
        g.conaffinity = 0
    return spec


def geom_labels(geom: StairGeometry) -> GeomLabels:
    """The label table for a model built by `build_mjspec` (geom i = box i: worldbody order)."""
    b = geom.boxes
    return GeomLabels(
        names=tuple(x.name for x in b),
        cls_top=np.array([x.cls_top for x in b], np.uint8),
        cls_sides=np.array([x.cls_sides for x in b], np.uint8),
        step=np.array([x.step for x in b], np.int16),
        material=np.array([MATERIALS.index(x.material) for x in b], np.int16))


def labels_from_model(model: mujoco.MjModel) -> GeomLabels:
    """Recover the label table of a loaded model from its geom names (for reloaded MJCF).

    The side class is implied by the kind (tread slabs and a worn nosing's boxes: side
    faces class 4).
    """
    from .geometry import FLOOR, OTHER, RISER, SIDE, TREAD

    kinds = {"tread": (TREAD, SIDE), "nosing": (TREAD, SIDE), "riser": (RISER, RISER),
             "landing": (FLOOR, OTHER),
             "floor": (FLOOR, OTHER), "stringer": (SIDE, SIDE)}
    rgba_to_mat = {tuple(np.round(v, 3)): k for k, v in MATERIAL_RGBA.items()}
    names, top, side, step, mat = [], [], [], [], []
    for i in range(model.ngeom):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, i)
        m = _NAME_RE.match(name or "")
        if m is None:
            raise ValueError(f"geom {i} name {name!r} does not encode class and step")
        c_top, c_side = kinds.get(m["kind"], (OTHER, OTHER))
        names.append(name)
        top.append(c_top)
        side.append(c_side)
        step.append(int(m["step"]))
        key = tuple(np.round(model.geom_rgba[i].astype(float), 3))
        mat.append(MATERIALS.index(rgba_to_mat.get(key, "painted")))
    return GeomLabels(tuple(names), np.array(top, np.uint8), np.array(side, np.uint8),
                      np.array(step, np.int16), np.array(mat, np.int16))


def compile_model(geom: StairGeometry, offscreen_size=(1280, 720)) -> tuple[mujoco.MjModel, GeomLabels]:
    """Compiled model and its label table."""
    model = build_mjspec(geom, offscreen_size).compile()
    labels = geom_labels(geom)
    if model.ngeom != len(labels.names):
        raise RuntimeError(f"compiled {model.ngeom} geoms for {len(labels.names)} boxes")
    return model, labels


def write_mjcf(geom: StairGeometry, out_dir: str | os.PathLike) -> Path:
    """Write `scene.xml` and `geom_labels.json`; returns the xml path. Files are written under
    a temporary name and renamed, so a partial write never looks complete."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    xml = _full_precision(build_mjspec(geom).to_xml(), geom)
    path = out / "scene.xml"
    _atomic_write(path, xml)
    _atomic_write(out / "geom_labels.json", json.dumps(geom_labels(geom).to_json(), indent=1))
    return path


def _full_precision(xml: str, geom: StairGeometry) -> str:
    """MuJoCo's XML writer keeps 6 significant digits (a few micrometres off on a 10 m scene);
    rewrite each geom's pos/size/quat with round-trip float precision so a reloaded scene
    still agrees with the analytic truth."""
    import xml.etree.ElementTree as ET

    root = ET.fromstring(xml)
    boxes = {b.name: b for b in geom.boxes}
    fmt = lambda a: " ".join(repr(float(x)) for x in a)  # noqa: E731
    for el in root.iter("geom"):
        box = boxes.get(el.get("name", ""))
        if box is None:
            continue
        q = np.zeros(4)
        mujoco.mju_mat2Quat(q, np.ascontiguousarray(box.R).ravel())
        el.set("pos", fmt(box.center))
        el.set("size", fmt(box.half))
        el.set("quat", fmt(q))
    return ET.tostring(root, encoding="unicode")


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)
