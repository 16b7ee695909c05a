"""Worlds for the TurtleBot: the course's "signs" world and the 10 m room of Problem 2.

A `World` is MJCF text plus its in-memory assets (textures drawn by `hw2lib.sim.textures`) and the
facts the robot software needs (start pose, goal, stop-sign pose). `World.model()` compiles it.
The room is built from `hw2lib.room`'s own geometry, so the simulated lidar and Problem 2's ray
caster see the same walls, boxes and circles.
"""

from dataclasses import dataclass, field

import mujoco
import numpy as np

from hw2lib import room
from hw2lib.sim import textures
from hw2lib.sim.turtlebot import actuators_xml, robot_body_xml

STOP_SIGN_POSE = (0.15, -2.0, np.pi)  # x, y, yaw: facing the robot at the origin
SIGNS_GOAL = (1.5, -4.0, 0.0)
SIGN_RADIUS = 0.10  # m, circumradius of the octagon (20 cm across, a sign for a 20 cm robot)
SIGN_CENTRE_HEIGHT = 0.25  # m: the board spans 0.16-0.34 m, so the lidar plane (0.205 m, LIDAR_OFFSET) cuts it
SIGN_THICKNESS = 0.02
WALL_HEIGHT = 0.6
WALL_THICKNESS = 0.1


@dataclass
class World:
    """MJCF of a world with the robot in it, its assets, and the facts its tasks need."""

    name: str
    xml: str
    assets: dict = field(default_factory=dict)
    start: tuple = (0.0, 0.0, 0.0)
    goal: tuple | None = None
    stop_sign: tuple | None = None
    extent: tuple = (-1.0, 1.0, -1.0, 1.0)  # xmin, xmax, ymin, ymax of the top view
    texture_maps: dict = field(default_factory=dict)  # geom name -> local xyz -> uv, for ray casting
    info: dict = field(default_factory=dict)

    def model(self) -> mujoco.MjModel:
        return mujoco.MjModel.from_xml_string(self.xml, self.assets)


def world_xml(name: str, assets_xml: str, world_geoms_xml: str, start=(0.0, 0.0, 0.0),
              light_xml: str | None = None) -> str:
    """The common frame of every world: options, visual quality, floor light, robot, actuators."""
    light_xml = light_xml or ('<light name="sun" directional="true" pos="0 0 5" dir="0.3 0.2 -1" '
                              'diffuse="0.7 0.7 0.7" ambient="0.35 0.35 0.35" castshadow="false"/>')
    return f"""<mujoco model="{name}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast"/>
  <visual>
    <quality shadowsize="0" offsamples="0"/>
    <global offwidth="800" offheight="800"/>
    <headlight ambient="0.25 0.25 0.25" diffuse="0.3 0.3 0.3" specular="0 0 0"/>
    <map znear="0.01" zfar="60"/>
  </visual>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.45 0.55 0.7" rgb2="0.8 0.82 0.85"
             width="64" height="64"/>{assets_xml}
  </asset>
  <worldbody>
    {light_xml}
    {world_geoms_xml}
    {robot_body_xml(*start)}
  </worldbody>
  <actuator>{actuators_xml()}</actuator>
</mujoco>"""


def box_geom_xml(name: str, centre_xy, size_xy, height: float, yaw: float = 0.0, rgba=None,
                 material=None, group: int = 0, z0: float = 0.0) -> str:
    """An upright box standing on the floor: footprint centre, full footprint size, height."""
    look = f'material="{material}"' if material else f'rgba="{" ".join(map(str, rgba))}"'
    return (f'<geom name="{name}" type="box" pos="{centre_xy[0]:.6f} {centre_xy[1]:.6f} {z0 + height / 2:.6f}" '
            f'size="{size_xy[0] / 2:.6f} {size_xy[1] / 2:.6f} {height / 2:.6f}" euler="0 0 {yaw:.6f}" '
            f'{look} group="{group}"/>')


def cylinder_geom_xml(name: str, centre_xy, radius: float, height: float, rgba, group: int = 0,
                      z0: float = 0.0) -> str:
    return (f'<geom name="{name}" type="cylinder" pos="{centre_xy[0]:.6f} {centre_xy[1]:.6f} '
            f'{z0 + height / 2:.6f}" size="{radius:.6f} {height / 2:.6f}" '
            f'rgba="{" ".join(map(str, rgba))}" group="{group}"/>')


def wall_on_segment_xml(name: str, segment, interior_xy, material: str, height: float = WALL_HEIGHT,
                        thickness: float = WALL_THICKNESS) -> str:
    """A wall whose inner face lies exactly on `segment` (x1, y1, x2, y2), thick away from the interior."""
    p, q = np.asarray(segment[:2], float), np.asarray(segment[2:], float)
    along = q - p
    length = np.linalg.norm(along)
    normal = np.array([-along[1], along[0]]) / length
    if np.dot(np.asarray(interior_xy) - p, normal) > 0:
        normal = -normal  # point outwards
    centre = (p + q) / 2 + normal * thickness / 2
    x_axis = along / length
    # Local x along the wall, local y up, local z through it: MuJoCo maps a 2-D texture onto a box's
    # local x-y faces, so the wall's face shows the texture upright instead of smeared.
    return (f'<geom name="{name}" type="box" pos="{centre[0]:.6f} {centre[1]:.6f} {height / 2:.6f}" '
            f'size="{length / 2 + thickness:.6f} {height / 2:.6f} {thickness / 2:.6f}" '
            f'xyaxes="{x_axis[0]:.6f} {x_axis[1]:.6f} 0 0 0 1" material="{material}" group="0"/>')


def sign_mesh_xml(name: str, unit_polygon: np.ndarray, radius: float = SIGN_RADIUS,
                  thickness: float = SIGN_THICKNESS) -> str:
    """A sign board: the prism of a convex polygon (unit coordinates times `radius`) in the body's x-z plane,
    whose front face (local -y) carries a square texture at u = (x/R + 1)/2, w = (1 - z/R)/2 (image row 0
    at the top); the back and the edges take the texture's border grey."""
    corners = np.vstack([[0, 0], unit_polygon * radius])
    n = len(unit_polygon)
    front = np.column_stack([corners[:, 0], np.full(n + 1, -thickness / 2), corners[:, 1]])
    vertices = np.vstack([front, front * [1, -1, 1]])
    uv = np.column_stack([(corners[:, 0] / radius + 1) / 2, (1 - corners[:, 1] / radius) / 2])
    uv_back = np.tile([[0.02, 0.5]], (n + 1, 1))
    faces = []
    for i in range(n):
        a, b = 1 + i, 1 + (i + 1) % n
        m = n + 1
        faces += [[0, a, b], [m, m + b, m + a], [a, m + b, b], [a, m + a, m + b]]
    fmt = lambda arr: " ".join(f"{v:.6f}" for v in np.ravel(arr))  # noqa: E731
    return (f'<mesh name="{name}" vertex="{fmt(vertices)}" texcoord="{fmt(np.vstack([uv, uv_back]))}" '
            f'face="{" ".join(map(str, np.ravel(faces)))}"/>')


def stop_sign_mesh_xml(radius: float = SIGN_RADIUS, thickness: float = SIGN_THICKNESS) -> str:
    """The stop sign's board: the octagonal `sign_mesh_xml` named "stop_sign"."""
    return sign_mesh_xml("stop_sign", textures.octagon_vertices(1.0), radius, thickness)


def stop_sign_assets() -> tuple[str, dict]:
    xml = ('<texture name="stop_tex" type="2d" file="stop_sign.png"/>'
           '<material name="stop_mat" texture="stop_tex" specular="0.2"/>' + stop_sign_mesh_xml())
    return xml, {"stop_sign.png": textures.png_bytes(textures.stop_sign_texture(256))}


def stop_sign_body_xml(pose=STOP_SIGN_POSE, name: str = "stop_sign") -> str:
    """The sign on its post: the face normal is the body's -y axis, so yaw pi turns it toward +y."""
    x, y, yaw = pose
    h, r = SIGN_CENTRE_HEIGHT, SIGN_RADIUS
    return f"""<body name="{name}" pos="{x} {y} 0" euler="0 0 {yaw}">
      <geom name="{name}_board" type="mesh" mesh="stop_sign" material="stop_mat" pos="0 0 {h}" group="0"/>
      <geom name="{name}_post" type="cylinder" pos="0 {SIGN_THICKNESS / 2 + 0.012} {(h - r) / 2 + 0.01}"
            size="0.012 {(h - r) / 2 + 0.01}" rgba="0.55 0.55 0.57 1" group="0"/>
    </body>"""


def stop_sign_face(radius: float = SIGN_RADIUS, height: float = SIGN_CENTRE_HEIGHT,
                   thickness: float = SIGN_THICKNESS) -> np.ndarray:
    """(8, 3) corners of a stop sign's front face in its body frame (the board `height` up)."""
    corners = textures.octagon_vertices(radius)
    return np.column_stack([corners[:, 0], np.full(8, -thickness / 2), corners[:, 1] + height])


def stop_sign_outline(pose=STOP_SIGN_POSE, radius: float = SIGN_RADIUS, height: float = SIGN_CENTRE_HEIGHT,
                      thickness: float = SIGN_THICKNESS) -> np.ndarray:
    """(8, 3) world corners of a sign's front face (for labels: project them to get its image box)."""
    x, y, yaw = pose
    local = stop_sign_face(radius, height, thickness)
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    return local @ R.T + [x, y, 0]


def sign_texture_map(radius: float = SIGN_RADIUS, height: float = SIGN_CENTRE_HEIGHT):
    """For the ray-cast camera: a hit point in the mesh's own (asset) frame -> texture (u, w)."""

    def uv(local_xyz):
        return np.column_stack([(local_xyz[:, 0] / radius + 1) / 2, (1 - local_xyz[:, 2] / radius) / 2])

    return uv


FLOOR_TEXTURE_SIZE = 512


def floor_assets(name: str, image: np.ndarray, repeat: float) -> tuple[str, dict]:
    xml = (f'<texture name="{name}_tex" type="2d" file="{name}.png"/>'
           f'<material name="{name}" texture="{name}_tex" texrepeat="{repeat} {repeat}" texuniform="true" '
           f'specular="0.05"/>')
    return xml, {f"{name}.png": textures.png_bytes(image)}


def wall_assets(name: str, image: np.ndarray) -> tuple[str, dict]:
    xml = (f'<texture name="{name}_tex" type="2d" file="{name}.png"/>'
           f'<material name="{name}" texture="{name}_tex" texrepeat="2 1" texuniform="true" specular="0"/>')
    return xml, {f"{name}.png": textures.png_bytes(image)}


def floor_geom_xml(centre_xy, half_xy, material="floor") -> str:
    return (f'<geom name="floor" type="plane" pos="{centre_xy[0]} {centre_xy[1]} 0" '
            f'size="{half_xy[0]} {half_xy[1]} 0.1" material="{material}" group="1"/>')


def sun_light_xml(diffuse: float = 0.7, ambient: float = 0.35, direction=(0.3, 0.2, -1.0)) -> str:
    """One directional light, no shadows: the signs world's sun (defaults) or a dimmer / brighter one."""
    d = " ".join(f"{float(v):g}" for v in direction)
    return (f'<light name="sun" directional="true" pos="0 0 5" dir="{d}" diffuse="{diffuse:g} {diffuse:g} '
            f'{diffuse:g}" ambient="{ambient:g} {ambient:g} {ambient:g}" castshadow="false"/>')


RED_BOX_RGBA = (0.8, 0.08, 0.08, 1.0)


def signs_world(start=(0.0, 0.0, 0.0), stop_sign=STOP_SIGN_POSE, goal=SIGNS_GOAL, stop_signs=None,
                red_boxes=(), light: dict | None = None, yard=(-1.5, 3.5, -5.5, 1.5)) -> World:
    """The course's signs world: robot at the origin, a stop sign at (0.15, -2) facing it, goal (1.5, -4, 0).

    A low-walled yard (x in [-1.5, 3.5], y in [-5.5, 1.5]; `yard` = (xmin, xmax, ymin, ymax)) gives the
    lidar something to see. Variations for Problem 5's scenarios: `stop_signs` (a list of (x, y, yaw);
    replaces `stop_sign`), `red_boxes` (a list of (x, y, yaw, size): plain red cubes that are not signs) and `light`
    (keyword arguments of `sun_light_xml`: diffuse, ambient, direction). `world.info["stop_signs"]` and
    `world.info["red_boxes"]` list them; `world.stop_sign` is the first sign (or None).
    """
    signs = [tuple(map(float, s)) for s in (stop_signs if stop_signs is not None else [stop_sign])]
    boxes = [tuple(map(float, b)) for b in red_boxes]
    xmin, xmax, ymin, ymax = yard
    floor_xml, assets = floor_assets("floor", textures.checker_texture(
        FLOOR_TEXTURE_SIZE, 8, (150, 150, 145), (120, 122, 118), seed=0, grain=4), repeat=0.5)
    wall_xml, wall_png = wall_assets("wall", textures.noise_texture(256, (200, 196, 185), seed=1))
    sign_xml, sign_png = stop_sign_assets()
    assets |= wall_png | sign_png
    corners = [(xmin, ymin), (xmax, ymin), (xmax, ymax), (xmin, ymax)]
    interior = ((xmin + xmax) / 2, (ymin + ymax) / 2)
    walls = "\n    ".join(
        wall_on_segment_xml(f"wall{i}", [*corners[i], *corners[(i + 1) % 4]], interior, "wall")
        for i in range(4))
    names = ["stop_sign" if i == 0 else f"stop_sign{i}" for i in range(len(signs))]
    parts = [floor_geom_xml(interior, ((xmax - xmin) / 2 + 0.3, (ymax - ymin) / 2 + 0.3)), walls]
    parts += [stop_sign_body_xml(pose, name) for pose, name in zip(signs, names, strict=True)]
    parts += [box_geom_xml(f"red_box{i}", (x, y), (size, size), size, yaw, rgba=RED_BOX_RGBA)
              for i, (x, y, yaw, size) in enumerate(boxes)]
    xml = world_xml("signs", floor_xml + wall_xml + sign_xml, "\n    ".join(parts), start,
                    light_xml=sun_light_xml(**light) if light else None)
    return World("signs", xml, assets, tuple(start), tuple(goal), signs[0] if signs else None,
                 (xmin - 0.2, xmax + 0.2, ymin - 0.2, ymax + 0.2),
                 {f"{name}_board": sign_texture_map() for name in names},
                 {"stop_signs": signs, "red_boxes": boxes})


def _box_edges(corners: np.ndarray) -> np.ndarray:
    return np.hstack([corners, np.roll(corners, -1, axis=0)])


def _same_segment(a: np.ndarray, b: np.ndarray, tol: float = 1e-6) -> np.ndarray:
    """For each row of a, whether it equals some row of b (either direction)."""
    forward = np.abs(a[:, None, :] - b[None, :, :]).max(axis=2) < tol
    backward = np.abs(a[:, None, :] - b[None, :, [2, 3, 0, 1]]).max(axis=2) < tol
    return (forward | backward).any(axis=1)


def room_world(start=(5.0, 5.0, 0.0), box_height: float = 0.8, circle_height: float = 0.8) -> World:
    """Problem 2's 10 m room, built from `hw2lib.room`'s geometry (walls, boxes, circles, rotated box).

    Walls are the room segments that are not box edges; each wall's inner face lies on its segment.
    Circles of radius 0.1 are the table legs; a table top at 0.7 m spans them, above the lidar.
    """
    boxes = np.asarray(room.room_boxes(), float)
    circles = np.asarray(room.room_circles(), float)
    rotated = np.asarray(room.ROTATED_BOX, float)
    segments = np.asarray(room.ROOM.segments, float)
    box_edges = np.vstack([_box_edges(np.array([[x, y], [x + w, y], [x + w, y + h], [x, y + h]]))
                           for x, y, w, h in boxes] + [_box_edges(rotated)])
    wall_segments = segments[~_same_segment(segments, box_edges)]
    lo, hi = segments[:, :2].min(axis=0), segments[:, :2].max(axis=0)
    interior = (lo + hi) / 2

    floor_xml, assets = floor_assets("floor", textures.wood_texture(FLOOR_TEXTURE_SIZE, (160, 120, 80), seed=2),
                                     repeat=0.5)
    wall_xml, wall_png = wall_assets("wall", textures.noise_texture(256, (215, 210, 200), seed=3))
    assets |= wall_png
    parts = [floor_geom_xml(interior, (hi - lo) / 2 + 0.3)]
    parts += [wall_on_segment_xml(f"wall{i}", seg, interior, "wall") for i, seg in enumerate(wall_segments)]
    palette = [(0.55, 0.35, 0.2, 1), (0.3, 0.45, 0.6, 1), (0.5, 0.5, 0.45, 1)]
    parts += [box_geom_xml(f"box{i}", (x + w / 2, y + h / 2), (w, h), box_height, rgba=palette[i % 3])
              for i, (x, y, w, h) in enumerate(boxes)]
    edge = rotated[1] - rotated[0]
    side = rotated[3] - rotated[0]
    parts.append(box_geom_xml("rotated_box", rotated.mean(axis=0), (np.linalg.norm(edge), np.linalg.norm(side)),
                              box_height, yaw=np.arctan2(edge[1], edge[0]), rgba=(0.35, 0.5, 0.35, 1)))
    legs = circles[np.isclose(circles[:, 2], 0.1)]
    table_top = 0.7
    parts += [cylinder_geom_xml(f"circle{i}", (x, y), r, table_top if np.isclose(r, 0.1) else circle_height,
                                (0.45, 0.3, 0.2, 1) if np.isclose(r, 0.1) else (0.7, 0.7, 0.72, 1))
              for i, (x, y, r) in enumerate(circles)]
    if len(legs):
        (x0, y0), (x1, y1) = legs[:, :2].min(axis=0) - 0.2, legs[:, :2].max(axis=0) + 0.2
        parts.append(box_geom_xml("table_top", ((x0 + x1) / 2, (y0 + y1) / 2), (x1 - x0, y1 - y0), 0.04,
                                  rgba=(0.5, 0.33, 0.2, 1), z0=table_top, group=1))
    xml = world_xml("room", floor_xml + wall_xml, "\n    ".join(parts), start)
    return World("room", xml, assets, tuple(start), None, None,
                 (lo[0] - 0.3, hi[0] + 0.3, lo[1] - 0.3, hi[1] + 0.3))
