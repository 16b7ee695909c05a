"""Cameras: MuJoCo's OpenGL renderer (EGL or OSMesa, headless) or a pure ray-cast camera.

The backend is chosen automatically and reported once: the OpenGL platform picked at import by
`hw2lib.sim.gl` (your MUJOCO_GL if set; else EGL, then OSMesa, each only if a context can really be
made) if a context can be made, else the ray-cast camera. Override with HW2_RENDERER
(egl | osmesa | raycast, read before mujoco is imported) or `backend="raycast"` at any time.

Pinhole model (OpenCV pixel convention: u right, v down, origin at the top-left pixel centre):
    u = fx X/Z + cx,  v = fy Y/Z + cy,  fx = fy = (W/2) / tan(hfov/2),  cx = (W-1)/2, cy = (H-1)/2
for a point (X, Y, Z) in the optical frame (z forward, x right, y down). MuJoCo's camera frame is
x right, y up, looking along -z, so optical = (x, -y, -z) of MuJoCo's.
"""

import sys

import mujoco
import numpy as np

import hw2lib.sim
from hw2lib.sim import gl
from hw2lib.sim.gl import BACKENDS
from hw2lib.sim.turtlebot import ROBOT_GROUP

_REPORTED = set()
_GL_WORKS = None


def _report(message: str) -> None:
    if message not in _REPORTED:
        _REPORTED.add(message)
        print(f"hw2lib.sim: {message}", file=sys.stderr)


def intrinsics(width: int, height: int, fovy: float) -> np.ndarray:
    """3x3 K of a MuJoCo camera with vertical field of view fovy (rad) rendering width x height."""
    f = (height / 2) / np.tan(fovy / 2)
    return np.array([[f, 0, (width - 1) / 2], [0, f, (height - 1) / 2], [0, 0, 1.0]])


def optical_from_mujoco_camera() -> np.ndarray:
    """Rotation from MuJoCo's camera axes (x right, y up, -z forward) to the optical frame."""
    return np.diag([1.0, -1.0, -1.0])


def gl_available() -> bool:
    """Whether an OpenGL context can be made on the platform chosen at import (tried once)."""
    global _GL_WORKS
    if _GL_WORKS is None:
        platform = hw2lib.sim.GL_PLATFORM
        if platform is None:
            _GL_WORKS = False
        else:
            try:
                probe = mujoco.Renderer(mujoco.MjModel.from_xml_string("<mujoco/>"), 8, 8)
                probe.close()
                _GL_WORKS = True
            except Exception as err:  # no display / driver: fall back (or fail, if asked for), say why once
                gl.REASONS[platform] = gl.context_error(platform, err)
                _GL_WORKS = False
    return _GL_WORKS


def choose_backend(requested: str | None = None) -> str:
    """The camera backend: `requested`, else HW2_RENDERER, else the GL platform chosen at import, else raycast.

    An explicit request (argument or HW2_RENDERER) that cannot be met is a ValueError saying why
    ("libEGL not found", "cannot create an EGL context (...)"); the automatic choice falls back to the
    ray-cast camera and reports why on stderr, once.
    """
    wanted = requested or gl.requested_backend()
    how = f"renderer={requested!r}" if requested else f"HW2_RENDERER={wanted}"
    if wanted is not None and wanted not in BACKENDS:
        raise ValueError(f"renderer {wanted!r}: expected one of {', '.join(BACKENDS)}")
    if wanted == "raycast":
        return "raycast"
    platform = hw2lib.sim.GL_PLATFORM
    if wanted is not None:
        if platform != wanted:
            if platform is None and wanted in gl.REASONS:
                raise ValueError(f"{how}: {gl.REASONS[wanted]}; install it, or use HW2_RENDERER=raycast")
            raise ValueError(f"{how}, but MuJoCo was imported with MUJOCO_GL={platform or '(unset)'} ({gl.SOURCE}); "
                             f"set HW2_RENDERER={wanted} (and no MUJOCO_GL) before starting Python")
        if not gl_available():
            raise ValueError(f"{how}: {gl.REASONS[platform]}; use HW2_RENDERER=raycast (or another platform)")
        return platform
    if platform is None:
        why = "; ".join(f"{p}: {r}" for p, r in gl.REASONS.items()) or gl.SOURCE
        _report(f"no OpenGL platform ({why}): the ray-cast camera is used")
        return "raycast"
    if gl_available():
        return platform
    _report(f"OpenGL {platform} ({gl.SOURCE}): {gl.REASONS[platform]}: the ray-cast camera is used")
    return "raycast"


class Camera:
    """A named MJCF camera rendered at width x height by the chosen backend; `K` matches the image."""

    def __init__(self, model: mujoco.MjModel, camera: str = "camera", width: int = 300, height: int = 300,
                 backend: str | None = None, hidden_groups=(ROBOT_GROUP,), texture_maps=None):
        self.model, self.width, self.height = model, width, height
        self.camera_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        if self.camera_id < 0:
            raise ValueError(f"no camera named {camera!r} in the model")
        self.fovy = np.radians(model.cam_fovy[self.camera_id])
        self.K = intrinsics(width, height, self.fovy)
        self.backend = choose_backend(backend)
        _report(f"camera renderer: {self.backend} ({gl.SOURCE}; override with HW2_RENDERER=egl|osmesa|raycast)")
        self.visible_groups = np.array([g not in hidden_groups for g in range(6)], np.uint8)
        if self.backend == "raycast":
            self._impl = RayCastCamera(model, self.camera_id, self.K, width, height, self.visible_groups,
                                       texture_maps or {})
        else:
            self._impl = _GLCamera(model, self.camera_id, width, height, self.visible_groups)

    def render(self, data: mujoco.MjData) -> np.ndarray:
        """An RGB uint8 image (height x width x 3) from the camera at the state in `data`."""
        return self._impl.render(data)

    def world_to_optical(self, data: mujoco.MjData, points) -> np.ndarray:
        """(N, 3) world points in the optical frame (x right, y down, z forward) of the camera."""
        R = np.ascontiguousarray(data.cam_xmat[self.camera_id].reshape(3, 3))
        p_cam = (np.atleast_2d(points) - data.cam_xpos[self.camera_id]) @ R
        return p_cam @ optical_from_mujoco_camera().T

    def world_to_pixel(self, data: mujoco.MjData, points) -> tuple[np.ndarray, np.ndarray]:
        """Pixel coordinates (N, 2) of world points, u = fx X/Z + cx, v = fy Y/Z + cy, and their depth Z."""
        optical = self.world_to_optical(data, points)
        z = optical[:, 2]
        uvw = optical @ self.K.T
        with np.errstate(divide="ignore", invalid="ignore"):
            return uvw[:, :2] / uvw[:, 2:3], z

    def bounding_box(self, data: mujoco.MjData, points) -> tuple | None:
        """[ymin, xmin, ymax, xmax] (DetectedObject's corner order) of points in front of the camera,
        clipped to the image; None when no point is in front or the box misses the image."""
        uv, z = self.world_to_pixel(data, points)
        uv = uv[z > 0]
        if not len(uv):
            return None
        xmin, ymin = np.maximum(uv.min(axis=0), -0.5)
        xmax, ymax = np.minimum(uv.max(axis=0), [self.width - 0.5, self.height - 0.5])
        if xmin >= xmax or ymin >= ymax:
            return None
        return float(ymin), float(xmin), float(ymax), float(xmax)

    def close(self):
        getattr(self._impl, "close", lambda: None)()


class _GLCamera:
    def __init__(self, model, camera_id, width, height, visible_groups):
        if width > model.vis.global_.offwidth or height > model.vis.global_.offheight:
            model.vis.global_.offwidth = max(width, model.vis.global_.offwidth)
            model.vis.global_.offheight = max(height, model.vis.global_.offheight)
        self.renderer = mujoco.Renderer(model, height, width)
        self.camera_id = camera_id
        self.option = mujoco.MjvOption()
        self.option.geomgroup[:] = visible_groups
        self.option.sitegroup[:] = 0

    def render(self, data):
        self.renderer.update_scene(data, self.camera_id, self.option)
        return self.renderer.render().copy()

    def close(self):
        self.renderer.close()


def _geom_colours(model: mujoco.MjModel) -> np.ndarray:
    """(ngeom, 3) base colour per geom: material rgba times the mean of its texture, else geom rgba."""
    colours = model.geom_rgba[:, :3].copy()
    for g in np.flatnonzero(model.geom_matid >= 0):
        mat = model.geom_matid[g]
        colour = model.mat_rgba[mat, :3].copy()
        tex = model.mat_texid[mat, mujoco.mjtTextureRole.mjTEXROLE_RGB]
        if tex >= 0:
            colour *= texture_image(model, tex).reshape(-1, 3).mean(axis=0) / 255
        colours[g] = colour
    return colours


def texture_image(model: mujoco.MjModel, tex_id: int) -> np.ndarray:
    """Texture `tex_id` as an (H, W, 3) uint8 array (first three channels)."""
    h, w, c = model.tex_height[tex_id], model.tex_width[tex_id], model.tex_nchannel[tex_id]
    adr = model.tex_adr[tex_id]
    return model.tex_data[adr:adr + h * w * c].reshape(h, w, c)[..., :3]


class RayCastCamera:
    """A camera without OpenGL: one `mj_multiRay` ray per pixel, shaded by geom colour.

    Shading: colour * (ambient + sum of diffuse * max(0, n . -light_dir)) with the world's directional
    lights and a headlight; planes with textures and the geoms in `texture_maps` are textured.
    """

    SKY_TOP = np.array([0.45, 0.55, 0.7])
    SKY_HORIZON = np.array([0.8, 0.82, 0.85])

    def __init__(self, model, camera_id, K, width, height, visible_groups, texture_maps):
        self.model, self.camera_id = model, camera_id
        u, v = np.meshgrid(np.arange(width), np.arange(height))
        optical = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u, float)], -1)
        rays = optical.reshape(-1, 3) @ optical_from_mujoco_camera().T
        self.rays_cam = rays / np.linalg.norm(rays, axis=1, keepdims=True)
        self.shape = (height, width)
        self.geomgroup = visible_groups
        self.colours = _geom_colours(model)
        self.textured = self._textured_geoms(texture_maps)
        n = len(self.rays_cam)
        self.geom_id = np.zeros(n, np.int32)
        self.dist = np.zeros(n)
        self.normal = np.zeros((n, 3))

    def _textured_geoms(self, texture_maps):
        m = self.model
        out = {}
        for g in range(m.ngeom):
            mat = m.geom_matid[g]
            if mat < 0:
                continue
            tex = m.mat_texid[mat, mujoco.mjtTextureRole.mjTEXROLE_RGB]
            if tex < 0:
                continue
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g)
            if name in texture_maps:
                out[g] = (texture_image(m, tex).astype(float) / 255 * m.mat_rgba[mat, :3], texture_maps[name])
            elif m.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE:
                repeat = m.mat_texrepeat[mat]
                out[g] = (texture_image(m, tex).astype(float) / 255 * m.mat_rgba[mat, :3],
                          lambda local, r=repeat / 2: np.column_stack([local[:, 0] * r[0], -local[:, 1] * r[1]]))
        return out

    def render(self, data):
        m = self.model
        # Copies: numpy's matmul on views of MuJoCo's buffers takes a slow path (~100x slower).
        R_T = np.ascontiguousarray(data.cam_xmat[self.camera_id].reshape(3, 3).T)
        origin = data.cam_xpos[self.camera_id].copy()
        rays = self.rays_cam @ R_T
        mujoco.mj_multiRay(m, data, origin, rays.ravel(), self.geomgroup, 1, -1, self.geom_id, self.dist,
                           self.normal.reshape(-1), len(rays), 100.0)
        hit = self.geom_id >= 0
        colour = np.empty((len(rays), 3))
        miss = ~hit
        elevation = np.clip(rays[miss, 2], 0, 1)[:, None]
        colour[miss] = self.SKY_HORIZON + (self.SKY_TOP - self.SKY_HORIZON) * elevation
        gid = self.geom_id[hit]
        hit_rays = rays[hit]
        base = self.colours[gid]
        points = origin + hit_rays * self.dist[hit, None]
        for g, (image, uv_of) in self.textured.items():
            sel = gid == g
            if not sel.any():
                continue
            local = (points[sel] - data.geom_xpos[g]) @ np.ascontiguousarray(data.geom_xmat[g].reshape(3, 3))
            mesh = m.geom_dataid[g]
            if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH and mesh >= 0:
                # MuJoCo re-frames mesh vertices to their principal axes; undo it (asset = R p + pos).
                R_mesh = np.zeros(9)
                mujoco.mju_quat2Mat(R_mesh, m.mesh_quat[mesh])
                local = local @ R_mesh.reshape(3, 3).T + m.mesh_pos[mesh]
            uv = uv_of(local)
            h, w = image.shape[:2]
            col = (np.floor(uv[:, 0] * w).astype(np.int64)) % w
            row = (np.floor(uv[:, 1] * h).astype(np.int64)) % h
            base[sel] = image[row, col]
        normal = self.normal[hit]
        light = m.vis.headlight.ambient[0] + m.vis.headlight.diffuse[0] * np.abs(np.einsum("ij,ij->i", normal,
                                                                                            hit_rays))
        for i in range(m.nlight):
            direction = data.light_xdir[i].copy()
            light += m.light_ambient[i, 0] + m.light_diffuse[i, 0] * np.maximum(-(normal @ direction), 0)
        colour[hit] = base * np.minimum(light, 1.2)[:, None]
        return (np.clip(colour, 0, 1) * 255).astype(np.uint8).reshape(*self.shape, 3)
