"""The world seen from above: each geom's footprint on the floor, for maps and plots (pure numpy).

A footprint is a dict: kind "polygon" (xy: (N, 2) corners) or "circle" (centre, radius), with the
geom's name, colour and group, and a "label" for the objects a map should name (the stop sign's
board, drawn in the sign's red rather than its material's white). Floors (planes) and the robot are
left out.
"""

import mujoco
import numpy as np

from hw2lib.sim.textures import STOP_RED
from hw2lib.sim.turtlebot import ROBOT_GROUP

STOP_SIGN_MESH = "stop_sign"

ROUND = {int(mujoco.mjtGeom.mjGEOM_CYLINDER), int(mujoco.mjtGeom.mjGEOM_SPHERE),
         int(mujoco.mjtGeom.mjGEOM_CAPSULE), int(mujoco.mjtGeom.mjGEOM_ELLIPSOID)}


def _box_corners(pos, mat, size):
    """The footprint of a box in any orientation: the hull of its 8 corners seen from above."""
    signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)
    corners = pos + (signs * size) @ np.ascontiguousarray(mat).T
    return _convex_hull(corners[:, :2])


def footprints(model: mujoco.MjModel, data: mujoco.MjData) -> list[dict]:
    """Footprints of the non-robot, non-floor geoms at the state in `data`."""
    out = []
    for g in range(model.ngeom):
        group, kind = int(model.geom_group[g]), int(model.geom_type[g])
        if group == ROBOT_GROUP or kind == mujoco.mjtGeom.mjGEOM_PLANE or model.geom_rgba[g, 3] == 0:
            continue
        pos, mat, size = data.geom_xpos[g], data.geom_xmat[g].reshape(3, 3), model.geom_size[g]
        colour = model.geom_rgba[g].copy()
        if model.geom_matid[g] >= 0:
            colour = model.mat_rgba[model.geom_matid[g]].copy()
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom{g}"
        item = {"name": name, "rgba": colour, "group": int(group)}
        if kind == mujoco.mjtGeom.mjGEOM_MESH and mujoco.mj_id2name(
                model, mujoco.mjtObj.mjOBJ_MESH, model.geom_dataid[g]) == STOP_SIGN_MESH:
            item |= {"rgba": np.array([*np.array(STOP_RED) / 255, 1.0]), "label": "stop sign"}
        if kind == mujoco.mjtGeom.mjGEOM_BOX:
            item |= {"kind": "polygon", "xy": _box_corners(pos, mat, size)}
        elif kind in ROUND:
            item |= {"kind": "circle", "centre": pos[:2].copy(), "radius": float(size[0])}
        elif kind == mujoco.mjtGeom.mjGEOM_MESH:
            mesh = model.geom_dataid[g]
            start, count = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
            verts = model.mesh_vert[start:start + count] @ mat.T + pos
            item |= {"kind": "polygon", "xy": _convex_hull(verts[:, :2])}
        else:
            continue
        out.append(item)
    return out


def _cross(a, b) -> float:
    """z of the cross product of two 2-D vectors."""
    return float(a[0] * b[1] - a[1] * b[0])


def _convex_hull(points: np.ndarray) -> np.ndarray:
    """Monotone-chain convex hull of 2-D points, counter-clockwise."""
    pts = np.unique(np.round(points, 9), axis=0)
    if len(pts) < 3:
        return pts

    def half(seq):
        hull = []
        for p in seq:
            while len(hull) >= 2 and _cross(hull[-1] - hull[-2], p - hull[-2]) <= 0:
                hull.pop()
            hull.append(p)
        return hull[:-1]

    return np.array(half(pts) + half(pts[::-1]))
