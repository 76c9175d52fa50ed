"""Clean depth + geom-id rendering of a stair scene from a camera pose.

Two backends behind one interface, `render(T_world_cam) -> RenderOut`:
- `MujocoGLRenderer` (default): MuJoCo's OpenGL renderer offscreen (EGL / Mesa on CPUs), one
  pass with segmentation colours on; `mjr_readPixels` reads the id colours and the depth
  buffer of that same pass.
- `MultiRayRenderer`: GL-free `mujoco.mj_multiRay`, one ray per pixel centre.

Both use exact pinhole intrinsics (MuJoCo camera `sensorsize`/`focalpixel`/`principalpixel`),
so they agree pixel for pixel. Per-hit labels and exact normals come from the box geometry
(`hit_labels`), not from the renderer.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from simstairs.procgen.geometry import StairGeometry
from simstairs.procgen.mjcf import GeomLabels, build_mjspec, geom_labels
from simstairs.sensor.camera import Intrinsics

# optical frame (x right, y down, z forward) -> MuJoCo camera frame (x right, y up, looks -z)
_OPT_TO_MJ = np.diag([1.0, -1.0, -1.0])
BACKENDS = ("mujoco", "multiray", "open3d")


@dataclass(frozen=True)
class RenderOut:
    """depth_m: (H, W) float32 clean z-depth in metres, 0 where no surface;
    geom_id: (H, W) int32 geom id per pixel, -1 where no surface."""

    depth_m: np.ndarray
    geom_id: np.ndarray


@dataclass(frozen=True)
class SceneModel:
    """A compiled scene with the sensor camera (camera id 0) and its label table."""

    model: mujoco.MjModel
    labels: GeomLabels
    geometry: StairGeometry
    intr: Intrinsics


def scene_model(geometry: StairGeometry, intr: Intrinsics) -> SceneModel:
    """Compile `geometry` with a pinhole camera of intrinsics `intr` (fx != fy allowed)."""
    spec = build_mjspec(geometry, offscreen_size=(max(intr.width, 1280), max(intr.height, 720)))
    cam = spec.worldbody.add_camera()
    cam.name = "sensor"
    cam.resolution = [intr.width, intr.height]
    # MuJoCo's intrinsics: a sensor of 1 unit per pixel, focal length and principal offset in
    # pixels; the principal offset is measured from the image centre.
    cam.sensor_size = [float(intr.width), float(intr.height)]
    cam.focal_pixel = [intr.fx, intr.fy]
    cam.principal_pixel = [intr.cx - (intr.width - 1) / 2.0, intr.cy - (intr.height - 1) / 2.0]
    # clip range 0.04-20 m; the float depth buffer then resolves ~50 um at 6 m
    spec.visual.map.znear = 0.01
    spec.visual.map.zfar = 5.0
    spec.stat.extent = 4.0
    model = spec.compile()
    return SceneModel(model, geom_labels(geometry), geometry, intr)


def _set_camera(sm: SceneModel, data: mujoco.MjData, T_world_cam: np.ndarray) -> None:
    T = np.asarray(T_world_cam, dtype=float)
    if T.shape != (4, 4) or not np.isfinite(T).all():
        raise ValueError(f"T_world_cam must be a finite (4, 4) pose, got shape {T.shape}")
    R_mj = T[:3, :3] @ _OPT_TO_MJ
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R_mj).ravel())
    sm.model.cam_pos[0] = T[:3, 3]
    sm.model.cam_quat[0] = q
    mujoco.mj_kinematics(sm.model, data)
    mujoco.mj_camlight(sm.model, data)


def _box_only(model: mujoco.MjModel) -> bool:
    return (model.nmesh == 0 and model.ntex == 0 and model.nskin == 0 and model.nhfield == 0
            and model.nflex == 0)


class MujocoGLRenderer:
    """OpenGL offscreen renderer: one pass gives the id colours and the depth buffer.

    Needs an OpenGL context: without a display set MUJOCO_GL=egl before mujoco is first
    imported (the `simstairs` command does; a library import does not).

    One GL context per instance (per worker process); the MuJoCo render context is rebuilt
    only when the scene changes.
    """

    def __init__(self, sm: SceneModel):
        self._gl = mujoco.GLContext(sm.model.vis.global_.offwidth, sm.model.vis.global_.offheight)
        self._gl.make_current()
        self._ctx = None
        self.set_scene(sm)

    def set_scene(self, sm: SceneModel) -> None:
        if (sm.intr.width > sm.model.vis.global_.offwidth
                or sm.intr.height > sm.model.vis.global_.offheight):
            raise ValueError(f"image {sm.intr.width}x{sm.intr.height} exceeds the offscreen buffer")
        self._gl.make_current()
        self.sm = sm
        self._data = mujoco.MjData(sm.model)
        fits = self._ctx is not None and (sm.intr.width <= self._ctx.offWidth
                                          and sm.intr.height <= self._ctx.offHeight)
        if not fits or not _box_only(sm.model):
            # The render context holds uploaded meshes/textures/skins and the offscreen
            # buffer; scenes made only of primitive geoms share one while their image fits
            # its buffer (rebuilding it costs ~45 ms a scene here).
            if self._ctx is not None:
                self._ctx.free()
            self._ctx = mujoco.MjrContext(sm.model, mujoco.mjtFontScale.mjFONTSCALE_100)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._ctx)
        self._scn = mujoco.MjvScene(sm.model, maxgeom=sm.model.ngeom + 16)
        self._scn.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = True
        self._scn.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = True
        self._opt = mujoco.MjvOption()
        self._cam = mujoco.MjvCamera()
        self._cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._cam.fixedcamid = 0
        self._rect = mujoco.MjrRect(0, 0, sm.intr.width, sm.intr.height)
        self._rgb = np.empty((sm.intr.height, sm.intr.width, 3), np.uint8)
        self._depth = np.empty((sm.intr.height, sm.intr.width), np.float32)

    def render(self, T_world_cam: np.ndarray) -> RenderOut:
        sm = self.sm
        self._gl.make_current()
        _set_camera(sm, self._data, T_world_cam)
        mujoco.mjv_updateScene(sm.model, self._data, self._opt, None, self._cam,
                               mujoco.mjtCatBit.mjCAT_ALL, self._scn)
        mujoco.mjr_render(self._rect, self._scn, self._ctx)
        mujoco.mjr_readPixels(self._rgb, self._depth, self._rect, self._ctx)
        # GL rows start at the bottom
        rgb = self._rgb[::-1].astype(np.int32)
        seg = rgb[..., 0] | (rgb[..., 1] << 8) | (rgb[..., 2] << 16)  # segid + 1, 0 = none
        n = self._scn.ngeom
        lut = np.full(n + 1, -1, np.int32)
        for i in range(n):
            g = self._scn.geoms[i]
            if g.objtype == mujoco.mjtObj.mjOBJ_GEOM and g.segid >= 0:
                lut[g.segid + 1] = g.objid
        geom_id = lut[np.clip(seg, 0, n)]
        # window depth in [0, 1] -> metric z-depth (standard OpenGL perspective, in float64)
        extent = sm.model.stat.extent
        near = sm.model.vis.map.znear * extent
        far = sm.model.vis.map.zfar * extent
        ndc = 2.0 * self._depth[::-1].astype(np.float64) - 1.0
        z = 2.0 * far * near / ((far + near) - ndc * (far - near))
        depth = np.where(geom_id >= 0, z, 0.0).astype(np.float32)
        return RenderOut(depth, geom_id)

    def close(self) -> None:
        if self._ctx is not None:
            self._ctx.free()
            self._ctx = None
        self._gl.free()


class MultiRayRenderer:
    """GL-free backend: `mj_multiRay` from the camera centre through every pixel centre."""

    def __init__(self, sm: SceneModel):
        self.set_scene(sm)

    def set_scene(self, sm: SceneModel) -> None:
        self.sm = sm
        self._data = mujoco.MjData(sm.model)
        mujoco.mj_forward(sm.model, self._data)
        rays = sm.intr.pixel_rays().reshape(-1, 3)
        self._rays_cam = rays
        self._norm = np.linalg.norm(rays, axis=1)

    def render(self, T_world_cam: np.ndarray) -> RenderOut:
        sm = self.sm
        T = np.asarray(T_world_cam, dtype=float)
        _set_camera(sm, self._data, T)
        n = len(self._rays_cam)
        vec = np.ascontiguousarray((self._rays_cam / self._norm[:, None]) @ T[:3, :3].T)
        geom_id = np.empty(n, np.int32)
        dist = np.empty(n, np.float64)
        mujoco.mj_multiRay(sm.model, self._data, np.ascontiguousarray(T[:3, 3]), vec.ravel(), None,
                           1, -1, geom_id, dist, None, n, 1e3)
        hit = geom_id >= 0
        depth = np.where(hit, dist / self._norm, 0.0)  # ray length -> z-depth
        H, W = sm.intr.height, sm.intr.width
        return RenderOut(depth.reshape(H, W).astype(np.float32), geom_id.reshape(H, W))

    def close(self) -> None:
        pass


class Open3DRenderer:
    """Peer backend: Open3D `RaycastingScene` over the scene's triangle mesh (12 triangles a
    box, so triangle // 12 is the geom id); depth and primitive ids come from one cast."""

    def __init__(self, sm: SceneModel):
        self.set_scene(sm)

    def set_scene(self, sm: SceneModel) -> None:
        import open3d as o3d

        from simstairs.procgen.mesh import scene_mesh

        self.sm = sm
        mesh = scene_mesh(sm.geometry)
        self._scene = o3d.t.geometry.RaycastingScene()
        self._scene.add_triangles(o3d.core.Tensor(mesh.vertices.astype(np.float32)),
                                  o3d.core.Tensor(mesh.faces.astype(np.uint32)))
        rays = sm.intr.pixel_rays().reshape(-1, 3)
        self._norm = np.linalg.norm(rays, axis=1)
        self._dirs_cam = rays / self._norm[:, None]

    def render(self, T_world_cam: np.ndarray) -> RenderOut:
        import open3d as o3d

        T = np.asarray(T_world_cam, dtype=float)
        d = self._dirs_cam @ T[:3, :3].T
        rays = np.concatenate([np.broadcast_to(T[:3, 3], d.shape), d], axis=1).astype(np.float32)
        ans = self._scene.cast_rays(o3d.core.Tensor(rays))
        t = ans["t_hit"].numpy()
        prim = ans["primitive_ids"].numpy().astype(np.int64)
        hit = np.isfinite(t)
        H, W = self.sm.intr.height, self.sm.intr.width
        geom_id = np.where(hit, prim // 12, -1).astype(np.int32).reshape(H, W)
        depth = np.where(hit, t / self._norm, 0.0).astype(np.float32).reshape(H, W)
        return RenderOut(depth, geom_id)

    def close(self) -> None:
        pass


def make_renderer(backend: str, sm: SceneModel):
    if backend == "mujoco":
        return MujocoGLRenderer(sm)
    if backend == "multiray":
        return MultiRayRenderer(sm)
    if backend == "open3d":
        return Open3DRenderer(sm)
    raise ValueError(f"render backend must be one of {BACKENDS}, got {backend!r}")


@dataclass(frozen=True)
class HitLabels:
    """Per-hit labels: cls (M,) uint8, step (M,) int16 (stair rise index), material (M,) int16,
    normal_world (M, 3) float64 exact outward face normal, face (M,) int8 (0..5: +x -x +y -y +z -z)."""

    cls: np.ndarray
    step: np.ndarray
    material: np.ndarray
    normal_world: np.ndarray
    face: np.ndarray


def hit_labels(geometry: StairGeometry, labels: GeomLabels, geom_id: np.ndarray,
               points_world: np.ndarray) -> HitLabels:
    """Class, step, material and the exact surface normal of hits on the scene's boxes.

    geom_id: (M,) int >= 0; points_world: (M, 3) hit points (exact, i.e. from the clean depth).
    The face is the one whose plane the point is nearest to, in units of the box half size.
    """
    geom_id = np.asarray(geom_id)
    if (geom_id < 0).any():
        raise ValueError("hit_labels: geom_id must be >= 0 for every hit")
    centers = np.stack([b.center for b in geometry.boxes])
    Rs = np.stack([b.R for b in geometry.boxes])
    halves = np.stack([b.half for b in geometry.boxes])
    R = Rs[geom_id]
    local = np.einsum("mji,mj->mi", R, points_world - centers[geom_id])  # R^T (p - c)
    ratio = local / halves[geom_id]
    axis = np.argmax(np.abs(ratio), axis=1)
    sign = np.sign(ratio[np.arange(len(axis)), axis])
    sign[sign == 0] = 1
    face = (2 * axis + (sign < 0)).astype(np.int8)
    # R's column `axis`, signed: row 3 g + axis of the stacked R^T
    normal = Rs.transpose(0, 2, 1).reshape(-1, 3)[3 * geom_id + axis] * sign[:, None]
    is_top = face == 4
    cls = np.where(is_top, labels.cls_top[geom_id], labels.cls_sides[geom_id]).astype(np.uint8)
    return HitLabels(cls, labels.step[geom_id].astype(np.int16), labels.material[geom_id],
                     normal, face)
