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

import os
import sys
from itertools import pairwise

import mujoco
import numpy as np

import hw2lib.sim
from hw2lib.camera import intrinsics_from_fov, normalised_to_pixel, pixel_to_ray
from hw2lib.sim import gl
from hw2lib.sim.gl import BACKENDS
from hw2lib.sim.turtlebot import ROBOT_GROUP

_REPORTED = set()
_GL_WORKS = None


def _report(message: str) -> None:
    if message not in _REPORTED:
        _REPORTED.add(message)
        print(f"hw2lib.sim: {message}", file=sys.stderr)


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
    """A named MJCF camera rendered at width x height by the chosen backend; `K` matches the image.

    `ray_stride` (ray-cast camera only): 2 (default, or HW2_RAY_STRIDE) casts one ray per 2 x 2
    pixels on flat faces and one per pixel elsewhere; 1 casts one ray per pixel."""

    def __init__(self, model: mujoco.MjModel, camera: str = "camera", width: int = 300, height: int = 300,
                 backend: str | None = None, hidden_groups=(ROBOT_GROUP,), texture_maps=None,
                 ray_stride: int | None = None, shared_context: bool = False):
        self.model, self.width, self.height = model, width, height
        self.camera_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        if self.camera_id < 0:
            raise ValueError(f"no camera named {camera!r} in the model")
        self.fovy = np.radians(model.cam_fovy[self.camera_id])
        self.K = intrinsics_from_fov(width, height, self.fovy)
        self.backend = choose_backend(backend)
        _report(f"camera renderer: {self.backend} ({gl.SOURCE}; override with HW2_RENDERER=egl|osmesa|raycast)")
        self.visible_groups = np.array([g not in hidden_groups for g in range(6)], np.uint8)
        if self.backend == "raycast":
            if ray_stride is None:
                ray_stride = int(os.environ.get("HW2_RAY_STRIDE", "2"))
            self._impl = RayCastCamera(model, self.camera_id, self.K, width, height, self.visible_groups,
                                       texture_maps or {}, ray_stride)
        elif shared_context:  # many short-lived cameras (dataset generators): one GL context per process
            self._impl = SharedContextGLCamera(model, self.camera_id, width, height, self.visible_groups)
        else:
            self._impl = _GLCamera(model, self.camera_id, width, height, self.visible_groups)

    def render(self, data: mujoco.MjData) -> np.ndarray:
        """An RGB uint8 image (height x width x 3) from the camera at the state in `data`."""
        return self._impl.render(data)

    def segment(self, data: mujoco.MjData, groups=None) -> np.ndarray:
        """(height, width) int array: the id of the geom seen at each pixel, -1 where nothing is hit.

        `groups`: only the geoms of these geom groups are drawn (an object's unoccluded silhouette)."""
        if groups is None:
            return self._impl.segment(data)
        only = np.array([g in groups for g in range(6)], np.uint8) & self.visible_groups
        return self._impl.segment_groups(data, only)

    def world_to_optical(self, data: mujoco.MjData, points) -> np.ndarray:
        """(N, 3) world points in the optical frame (x right, y down, z forward) of the camera."""
        R = np.ascontiguousarray(data.cam_xmat[self.camera_id].reshape(3, 3))
        p_cam = (np.atleast_2d(points) - data.cam_xpos[self.camera_id]) @ R
        return p_cam @ optical_from_mujoco_camera().T

    def world_to_pixel(self, data: mujoco.MjData, points) -> tuple[np.ndarray, np.ndarray]:
        """Pixel coordinates (N, 2) of world points, u = fx X/Z + cx, v = fy Y/Z + cy, and their depth Z."""
        optical = self.world_to_optical(data, points)
        z = optical[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.column_stack(normalised_to_pixel(optical[:, 0] / z, optical[:, 1] / z, self.K)), z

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


def _gl_segment_groups(camera, data, only_groups):
    """`camera.segment` with only the geom groups `only_groups` drawn (a GL camera's `option.geomgroup`)."""
    shown = camera.option.geomgroup.copy()
    camera.option.geomgroup[:] = only_groups
    try:
        return camera.segment(data)
    finally:
        camera.option.geomgroup[:] = shown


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

    def segment(self, data):
        self.renderer.enable_segmentation_rendering()
        try:
            self.renderer.update_scene(data, self.camera_id, self.option)
            ids = self.renderer.render()
        finally:
            self.renderer.disable_segmentation_rendering()
        geom = int(mujoco.mjtObj.mjOBJ_GEOM)
        return np.where(ids[..., 1] == geom, ids[..., 0], -1).astype(np.int32)

    segment_groups = _gl_segment_groups

    def close(self):
        self.renderer.close()


_SHARED_GL: dict = {}


class SharedContextGLCamera:
    """An OpenGL camera on the process's one shared GL context (made once): only MuJoCo's per-model render
    context is built per camera, which makes a new camera ~10x cheaper than `mujoco.Renderer`."""

    def __init__(self, model, camera_id, width, height, visible_groups):
        if "context" not in _SHARED_GL:
            _SHARED_GL["context"] = mujoco.GLContext(1024, 1024)
        self.gl = _SHARED_GL["context"]
        self.gl.make_current()
        model.vis.global_.offwidth = max(width, model.vis.global_.offwidth)
        model.vis.global_.offheight = max(height, model.vis.global_.offheight)
        self.model = model
        self.scene = mujoco.MjvScene(model, maxgeom=max(1000, 2 * model.ngeom))
        self.option = mujoco.MjvOption()
        self.option.geomgroup[:] = visible_groups
        self.option.sitegroup[:] = 0
        self.cam = mujoco.MjvCamera()
        self.cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self.cam.fixedcamid = camera_id
        self.context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self.context)
        self.resize(width, height)

    def resize(self, width: int, height: int) -> None:
        """Draw width x height px from now on (within the model's offscreen buffer)."""
        self.rect = mujoco.MjrRect(0, 0, width, height)
        self.shape = (height, width)

    def _draw(self, data, segment: bool) -> np.ndarray:
        self.gl.make_current()
        mujoco.mjv_updateScene(self.model, data, self.option, None, self.cam, mujoco.mjtCatBit.mjCAT_ALL, self.scene)
        self.scene.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = segment
        self.scene.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = segment
        mujoco.mjr_render(self.rect, self.scene, self.context)
        rgb = np.empty((*self.shape, 3), np.uint8)
        mujoco.mjr_readPixels(rgb, None, self.rect, self.context)
        return np.flipud(rgb)

    def render(self, data):
        return self._draw(data, False).copy()

    def segment(self, data):
        ids = self._draw(data, True).astype(np.int64)
        segid = ids[..., 0] + ids[..., 1] * 256 + ids[..., 2] * 65536  # 0: background, else scene geom + 1
        lookup = np.full(self.scene.ngeom + 1, -1, np.int32)
        geom = int(mujoco.mjtObj.mjOBJ_GEOM)
        for g in self.scene.geoms[:self.scene.ngeom]:
            if g.segid >= 0 and g.objtype == geom:
                lookup[g.segid + 1] = g.objid
        return lookup[np.clip(segid, 0, self.scene.ngeom)]

    segment_groups = _gl_segment_groups

    def close(self):
        if self.context is not None:
            self.gl.make_current()
            self.context.free()
            self.context = None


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


def plane_texture_map(size, repeat, uniform: bool = True):
    """MuJoCo's 2-D texture coordinates on a plane (and on a box's local +-z faces), local xyz -> (u, v).

    Measured against MuJoCo's OpenGL render (a texture whose colours encode its own coordinates):
        u = (x + size_x) * repeat_x / 2,   v = (size_y - y) * repeat_y / 2
    with texuniform="true" (repeats per 2 m: the texture starts at the geom's -x, +y corner, image row 0
    along its +y edge). With texuniform="false" the repeats are over the whole geom instead (scale
    repeat / (2 size)); both measured, to ~0.002 of a texture, on the floor plane and on box walls.
    """
    sx, sy = float(size[0]), float(size[1])
    rx, ry = float(repeat[0]) / 2, float(repeat[1]) / 2
    if not uniform:
        rx, ry = rx / max(sx, 1e-9), ry / max(sy, 1e-9)

    def plane_uv(local):
        return np.column_stack([(local[:, 0] + sx) * rx, (sy - local[:, 1]) * ry])

    return plane_uv


def _pixels(a: np.ndarray) -> np.ndarray:
    """`a` (..., c), its last axis contiguous, viewed as (...) elements of c values each: copies and
    fancy indexing then move whole pixels at once (numpy's loops over a 3-long last axis are
    several times slower). The bytes are untouched."""
    return a.view(np.dtype((np.void, a.shape[-1] * a.itemsize)))[..., 0]


def _upsample(full: np.ndarray, coarse: np.ndarray, rows, cols) -> None:
    """Fill `full` from its even rows and columns `coarse`, either (h, w) integers (geom ids) or
    (h, w, c) floats (colours): those pixels copied, the ones in between the first of their two (or
    four) neighbours for integers, their mean for floats."""
    if np.issubdtype(coarse.dtype, np.integer):
        full[::2, ::2] = coarse
        full[::2, cols], full[rows, ::2], full[rows, cols] = coarse[:, :-1], coarse[:-1], coarse[:-1, :-1]
        return
    row_mean = (coarse[:, :-1] + coarse[:, 1:]) * 0.5
    out = _pixels(full)
    out[::2, ::2] = _pixels(coarse)
    out[::2, cols] = _pixels(row_mean)
    out[rows, ::2] = _pixels((coarse[:-1] + coarse[1:]) * 0.5)
    out[rows, cols] = _pixels((row_mean[:-1] + row_mean[1:]) * 0.5)


class _Band:
    """Pixel rows [top, bottom) of a ray-cast image, cast and shaded on their own (on one
    thread); the first `keep` rows are the band's share of the image. With `ray_stride` 2 a band
    that is not the last ends on an even row, the first of the next band, so the pixels between the
    two bands' rays are interpolated or cast exactly as in one image of all rows."""

    def __init__(self, rays_cam: np.ndarray, top: int, bottom: int, keep: int, stride: int):
        """`rays_cam`: (H, W, 3) camera rays of the whole image, one per pixel."""
        self.top, self.keep = top, keep
        self.cast_data = None  # an MjData of the band's own to cast on, a copy of the scene's each frame
        self.rays_cam = np.ascontiguousarray(rays_cam[top:bottom].reshape(-1, 3))
        self.rays_cam32 = self.rays_cam.astype(np.float32)
        height, width = bottom - top, rays_cam.shape[1]
        self.shape = (height, width)
        n = height * width
        self.geom_id = np.zeros(n, np.int32)  # per pixel, -1: no hit
        self.all = np.arange(n)
        if stride == 2:
            hc, wc = (height + 1) // 2, (width + 1) // 2
            self.coarse_shape = (hc, wc)
            self.coarse_idx = np.arange(n).reshape(height, width)[::2, ::2].ravel()  # pixels with a ray each
            self.coarse = self.rays_cam[self.coarse_idx]
            self.coarse32 = self.rays_cam32[self.coarse_idx]
            edge = np.zeros(self.shape, bool)  # the last row / column when it lies beyond the last even one
            edge[-1, :] = height % 2 == 0
            edge[:, -1] |= width % 2 == 0
            self.always_cast = edge
            self.between = slice(1, 2 * hc - 2, 2), slice(1, 2 * wc - 2, 2)  # rows / columns between rays
            self.in_between = np.ones(self.shape, bool)  # the pixels without a coarse ray
            self.in_between[::2, ::2] = False
            self.image = np.zeros((height, width, 3), np.float32)


def _bands(height: int, stride: int, count: int) -> list[tuple[int, int, int]]:
    """(top, bottom, keep) of up to `count` bands of rows that tile an image `height` rows high
    (`_Band`): with stride 2 split at even rows, each band but the last one row longer than it keeps."""
    if stride == 1:
        cuts = sorted({k * height // count for k in range(count + 1)})
        return [(a, b, b - a) for a, b in pairwise(cuts)]
    coarse_rows = (height + 1) // 2
    cuts = sorted({2 * (k * coarse_rows // count) for k in range(count)} | {height})
    return [(a, b if b == height else b + 1, b - a) for a, b in pairwise(cuts)]


class RayCastCamera:
    """A camera without OpenGL: `mj_multiRay` rays shaded by geom colour and texture, per pixel.

    Rays: with `ray_stride` 2 one ray is cast per 2 x 2 pixels (the even rows and columns); a pixel
    between two (or four) such rays takes their mean distance and normal when they hit the same
    geom with the same normal (a flat face: the interpolated hit lies on it to second order in the
    pixel spacing), and gets a ray of its own otherwise (silhouettes, box edges, curved surfaces),
    so edges stay exact to the pixel (only an object thinner than two pixels that falls between two
    rays on one face is missed). The image is rendered in bands of rows, one per thread (two on a
    machine of several cores; mj_multiRay and numpy's loops release the GIL), each cast and shaded
    on its own: every pixel's colour depends on its own rays alone, so the bands give the image of
    one band. `ray_stride` 1 casts one ray per pixel.

    Shading, per pixel, in float32: colour * (ambient + sum of diffuse * max(0, n . -light_dir))
    with the world's directional lights and a headlight. Textured: planes and boxes with a 2-D
    texture (the texture placement of MuJoCo's renderer, `plane_texture_map`; a box's texture on
    its local +-z faces) and the geoms in `texture_maps` (name -> local xyz -> uv, e.g. the stop
    sign's mesh).
    """

    SKY_TOP = np.array([0.45, 0.55, 0.7], np.float32)
    SKY_HORIZON = np.array([0.8, 0.82, 0.85], np.float32)
    SAME_FACE_COS = 0.999  # two rays' normals this close: the same flat face

    def __init__(self, model, camera_id, K, width, height, visible_groups, texture_maps, ray_stride: int = 2):
        if ray_stride not in (1, 2):
            raise ValueError(f"ray_stride {ray_stride}: expected 1 (a ray per pixel) or 2")
        self.model, self.camera_id, self.stride = model, camera_id, ray_stride
        u, v = np.meshgrid(np.arange(width), np.arange(height))
        self.rays_cam = pixel_to_ray(u, v, K).reshape(-1, 3) @ optical_from_mujoco_camera().T
        self.shape = (height, width)
        self.geomgroup = visible_groups
        self.colours = np.vstack([_geom_colours(model), np.zeros(3)]).astype(np.float32)  # row -1: misses
        self.textured = self._textured_geoms(texture_maps)
        self.geom_id = np.zeros(height * width, np.int32)  # per pixel, -1: no hit
        self.n_rays = height * width  # rays cast for the last frame
        self._threads = 2 if (os.cpu_count() or 1) > 1 else 1
        self._bands = [_Band(self.rays_cam.reshape(height, width, 3), *rows, ray_stride)
                       for rows in _bands(height, ray_stride, self._threads)]
        if len(self._bands) > 1:  # each band's thread casts on an MjData of its own (MuJoCo's scratch stack)
            for band in self._bands:
                band.cast_data = mujoco.MjData(model)
        self._pool = None
        # geoms whose texture carries detail (a sign's lettering): every pixel on them is shaded from its ray
        self._detail = np.zeros(model.ngeom + 1, bool)  # index -1: misses
        self._detail[[g for g, (*_, planar) in self.textured.items() if not planar]] = True
        hd = model.vis.headlight
        self._light_ambient = np.float32(hd.ambient[0] + model.light_ambient[:, 0].sum())
        self._headlight = np.float32(hd.diffuse[0])
        self._light_diffuse = model.light_diffuse[:, 0].astype(np.float32)
        self._visible = np.flatnonzero(visible_groups[np.clip(model.geom_group, 0, 5)] > 0)
        self._last_state, self._last_image = None, None

    def _textured_geoms(self, texture_maps):
        """geom id -> (texture image, local xyz -> uv, the box face axis or None, whether uv needs x, y only)."""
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
            image = (texture_image(m, tex).astype(np.float32) / 255 * m.mat_rgba[mat, :3]).astype(np.float32)
            if name in texture_maps:
                out[g] = (image, texture_maps[name], None, False)
            elif int(m.geom_type[g]) in (int(mujoco.mjtGeom.mjGEOM_PLANE), int(mujoco.mjtGeom.mjGEOM_BOX)):
                face_axis = None if int(m.geom_type[g]) == int(mujoco.mjtGeom.mjGEOM_PLANE) else 2
                out[g] = (image, plane_texture_map(m.geom_size[g], m.mat_texrepeat[mat], bool(m.mat_texuniform[mat])),
                          face_axis, True)
        return out

    def _cast(self, data, origin, rays_world: np.ndarray):
        """(geom id, distance, normal) of rays (n, 3) from `origin`."""
        n = len(rays_world)
        gid, dist, normal = np.empty(n, np.int32), np.empty(n), np.empty((n, 3))
        if n:
            mujoco.mj_multiRay(self.model, data, origin, np.ascontiguousarray(rays_world, dtype=float).ravel(),
                               self.geomgroup, 1, -1, gid, dist, normal.reshape(-1), n, 100.0)
        return gid, dist, normal

    def _thread_pool(self):
        if self._pool is None:
            from concurrent.futures import ThreadPoolExecutor

            self._pool = ThreadPoolExecutor(self._threads)
        return self._pool

    def _hits(self, band, data, origin, R_T):
        """The band's pixels shaded from a hit and their hits: (flat indices in the band, (camera rays
        (float32), geom ids, distances, normals (float32))), the number of rays cast; fills the
        band's `geom_id` of every pixel.

        With `ray_stride` 1 every pixel, from its own ray. With 2, in this order: the pixels with one
        ray per 2 x 2 (the even rows and columns); the pixels in between that are cast because those
        rays disagree (`_to_cast`); the other pixels in between on a geom with a detailed texture,
        their hits interpolated. The remaining pixels take the colour of the rays around them."""
        if self.stride == 1:
            gid, dist, normal = self._cast(data, origin, band.rays_cam @ R_T)
            band.geom_id[:] = gid
            return band.all, (band.rays_cam32, gid, dist.astype(np.float32), normal.astype(np.float32)), len(gid)
        h, w = band.shape
        hc, wc = band.coarse_shape
        gc, dc, nc = self._cast(data, origin, band.coarse @ R_T)
        gc, dc, nc = gc.reshape(hc, wc), dc.reshape(hc, wc).astype(np.float32), nc.reshape(hc, wc, 3).astype(np.float32)
        cast = self._to_cast(band, gc, nc)
        idx = np.flatnonzero(cast)
        gid, dist, normal = self._cast(data, origin, band.rays_cam[idx] @ R_T)
        _upsample(band.geom_id.reshape(h, w), gc, *band.between)
        band.geom_id[idx] = gid
        detail = self._detail_pixels(band, gc, cast)
        dist_detail, normal_detail = self._interpolate_hits(detail, w, dc, nc)
        rays = [band.coarse32] + [np.take(band.rays_cam32, p, axis=0) for p in (idx, detail)]
        hits = (np.concatenate(rays), np.concatenate([gc.ravel(), gid, band.geom_id[detail]]),
                np.concatenate([dc.ravel(), dist.astype(np.float32), dist_detail]),
                np.concatenate([nc.reshape(-1, 3), normal.astype(np.float32), normal_detail]))
        return np.concatenate([band.coarse_idx, idx, detail]), hits, gc.size + len(idx)

    def _to_cast(self, band, gc, nc):
        """(h, w) bool: the band's pixels that need a ray of their own, given the coarse rays' geom
        ids `gc` and normals `nc`: those between rays that do not hit one flat face, and the last
        row / column when it lies beyond the last even one."""
        ro, co = band.between

        def same(g0, g1, n0, n1):  # the same flat face (or both miss)
            return (g0 == g1) & ((g0 < 0) | (np.einsum("...i,...i->...", n0, n1) > self.SAME_FACE_COS))

        # pixels between two rays along a row, along a column, and in the middle of four
        s_row = same(gc[:, :-1], gc[:, 1:], nc[:, :-1], nc[:, 1:])
        s_col = same(gc[:-1], gc[1:], nc[:-1], nc[1:])
        s_mid = s_row[:-1] & s_row[1:] & s_col[:, :-1] & s_col[:, 1:]
        cast = band.always_cast.copy()
        cast[::2, co] |= ~s_row
        cast[ro, ::2] |= ~s_col
        cast[ro, co] |= ~s_mid
        return cast

    def _detail_pixels(self, band, gc, cast):
        """Flat indices of the band's pixels between rays, not cast, on a geom with a detailed texture
        (such a pixel takes the geom id of a coarse ray, so there are none unless a coarse ray hits one)."""
        if not self._detail[gc].any():
            return np.empty(0, np.intp)
        return np.flatnonzero(self._detail[band.geom_id.reshape(band.shape)] & band.in_between & ~cast)

    @staticmethod
    def _interpolate_hits(pixels, width, dc, nc):
        """Distances and normals of `pixels` (flat indices in rows `width` wide, between rays, on one
        flat face) from the coarse rays' `dc`, `nc` around them: the mean of the two (or four)
        neighbours, in `_upsample`'s order of operations (so the same numbers as a full upsampling,
        computed for these pixels only)."""
        r, c = np.divmod(pixels, width)
        i0, j0 = r // 2, c // 2
        i1, j1 = i0 + (r & 1), j0 + (c & 1)

        def mean(coarse):
            top = (coarse[i0, j0] + coarse[i0, j1]) * 0.5
            bottom = (coarse[i1, j0] + coarse[i1, j1]) * 0.5
            return (top + bottom) * 0.5

        return mean(dc), mean(nc)

    def _texture(self, data, origin, rays32, gid, dist, normal, base):
        """Replace the base colour of the pixels that hit a textured geom by its texel."""
        m = self.model
        base_pixels = _pixels(base)
        for g, (image, uv_of, face_axis, planar) in self.textured.items():
            sel = np.flatnonzero(gid == g)
            if not len(sel):
                continue
            R_geom = np.ascontiguousarray(data.geom_xmat[g].reshape(3, 3), dtype=np.float32)
            origin_local = (origin - data.geom_xpos[g]).astype(np.float32) @ R_geom
            if face_axis is not None:  # a box: the texture on its local +-z faces only
                sel = sel[np.abs(np.take(normal, sel, axis=0) @ R_geom[:, face_axis]) > 0.5]
            rays_sel, dist_sel = np.take(rays32, sel, axis=0), np.take(dist, sel)[:, None]
            mesh = m.geom_dataid[g]
            if planar:  # a plane's texture map needs only local x, y
                local = origin_local[:2] + (rays_sel @ R_geom[:, :2]) * dist_sel
            else:
                local = origin_local + (rays_sel @ R_geom) * dist_sel
                if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH and mesh >= 0:
                    # MuJoCo re-frames mesh vertices to their principal axes; undo it (asset = R p + pos).
                    R_mesh = np.zeros(9)
                    mujoco.mju_quat2Mat(R_mesh, m.mesh_quat[mesh])
                    local = local @ R_mesh.reshape(3, 3).T.astype(np.float32) + m.mesh_pos[mesh].astype(np.float32)
            uv = uv_of(local)
            h, w = image.shape[:2]
            index = (np.floor(uv[:, 1] * h).astype(np.int32) % h) * w + np.floor(uv[:, 0] * w).astype(np.int32) % w
            base_pixels[sel] = np.take(_pixels(image.reshape(-1, 3)), index)

    def _shade(self, data, origin, R_T, rays, gid, dist, normal):
        """Colours (n, 3) in [0, 1] of the pixels whose camera rays (n, 3) hit geoms `gid` (-1: none)
        at distances `dist` with normals `normal`: texture or geom colour times the light, the sky
        where a ray misses."""
        m = self.model
        rays32 = rays @ R_T.astype(np.float32)
        base = np.take(self.colours, gid, axis=0)  # misses take the last row, replaced by the sky below
        self._texture(data, origin, rays32, gid, dist, normal, base)
        light = self._light_ambient + self._headlight * np.abs(np.einsum("ij,ij->i", normal, rays32))
        if m.nlight:
            directions = np.ascontiguousarray(data.light_xdir[:m.nlight], dtype=np.float32)  # (nlight, 3)
            light += np.maximum(normal @ -directions.T, 0) @ self._light_diffuse
        np.minimum(light, 1.2, out=light)
        colour = base
        colour *= light[:, None]
        miss = np.flatnonzero(gid < 0)
        if len(miss):
            elevation = np.clip(rays32[miss, 2], 0, 1)[:, None]
            _pixels(colour)[miss] = _pixels(self.SKY_HORIZON + (self.SKY_TOP - self.SKY_HORIZON) * elevation)
        return np.clip(colour, 0, 1, out=colour)

    def render(self, data):
        """An RGB uint8 image. With `ray_stride` 2 a pixel between two rays on the same flat face takes
        the mean colour of those rays' pixels (bilinear upsampling within a face: tiled floor and wall
        textures at half the resolution), except on geoms with a detailed texture (`texture_maps`,
        such as a sign's lettering), which are shaded per pixel from the interpolated hit; every other
        pixel is shaded from its own ray. When neither the camera nor any visible geom nor a light has
        moved since the last frame (a parked robot), the last image is returned without casting."""
        state = self._scene_state(data)
        if self._last_state is not None and np.abs(state - self._last_state).max() < self.STILL:
            self.n_rays = 0  # nothing visible moved: the last image again
            return self._last_image.copy()
        image = self._render(data)
        self._last_state, self._last_image = state, image
        return image.copy()

    STILL = 1e-7  # m (and rad): camera and visible geoms that moved less than this are still

    def _scene_state(self, data) -> np.ndarray:
        """Everything the image depends on that can change: the camera pose, the visible geoms' poses
        and the lights' directions."""
        v = self._visible
        return np.concatenate([data.cam_xpos[self.camera_id], data.cam_xmat[self.camera_id],
                               data.geom_xpos[v].ravel(), data.geom_xmat[v].ravel(), data.light_xdir.ravel()])

    def _render(self, data):
        """The image (uint8), its bands rendered on the thread pool; fills `geom_id` and `n_rays`."""
        # Copies: numpy's matmul on views of MuJoCo's buffers takes a slow path (~100x slower).
        R_T = np.ascontiguousarray(data.cam_xmat[self.camera_id].reshape(3, 3).T)
        origin = data.cam_xpos[self.camera_id].copy()
        if len(self._bands) == 1:
            parts = [self._render_band(self._bands[0], data, origin, R_T)]
        else:
            parts = list(self._thread_pool().map(lambda band: self._render_band(band, data, origin, R_T), self._bands))
        h, w = self.shape
        image, geom_id = np.empty((h, w, 3), np.uint8), self.geom_id.reshape(h, w)
        for band, (rgb, _) in zip(self._bands, parts, strict=True):
            rows = slice(band.top, band.top + band.keep)
            image[rows], geom_id[rows] = rgb[:band.keep], band.geom_id.reshape(band.shape)[:band.keep]
        self.n_rays = sum(n for _, n in parts)
        return image

    def _render_band(self, band, data, origin, R_T):
        """The band's image (uint8) and the number of rays cast; fills the band's `geom_id`."""
        cast_data = data
        if band.cast_data is not None:  # two threads never cast on one MjData (mj_multiRay uses its scratch stack)
            mujoco.mj_copyData(band.cast_data, self.model, data)
            cast_data = band.cast_data
        pixels, hits, n_rays = self._hits(band, cast_data, origin, R_T)
        colour = self._shade(data, origin, R_T, *hits)
        h, w = band.shape
        if self.stride == 1:
            return (colour * 255).astype(np.uint8).reshape(h, w, 3), n_rays
        image, n_c = band.image, len(band.coarse_idx)
        _upsample(image, colour[:n_c].reshape(*band.coarse_shape, 3), *band.between)
        _pixels(image.reshape(-1, 3))[pixels[n_c:]] = _pixels(colour[n_c:])
        return (image * 255).astype(np.uint8), n_rays

    def segment(self, data):
        self.render(data)
        return self.geom_id.reshape(self.shape).copy()

    def segment_groups(self, data, only_groups):
        shown, self.geomgroup = self.geomgroup, only_groups
        self._last_state = None  # the cached frame was cast with every group
        try:
            self._render(data)
            return self.geom_id.reshape(self.shape).copy()
        finally:
            self.geomgroup, self._last_state = shown, None

    def close(self):
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None
