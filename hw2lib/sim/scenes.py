"""Seeded procedural scenes for the dataset generators: rooms, furniture, lighting, floor and wall
textures, clutter, distractor red objects and stop signs.

`random_scene_spec(seed)` draws a `SceneSpec` (plain data: what is where); `scene_world(spec)` turns
it into a `World` with the TurtleBot in it. A dataset generator can add its own objects to the spec
(`spec.extra_xml`, e.g. pedestrians) before building. Same seed, same scene, same pixels.
"""

import warnings
from dataclasses import dataclass, field

import numpy as np

from hw2lib.sim import textures
from hw2lib.sim.worlds import (
    World,
    box_geom_xml,
    cylinder_geom_xml,
    floor_assets,
    floor_geom_xml,
    sign_texture_map,
    stop_sign_assets,
    stop_sign_body_xml,
    wall_assets,
    wall_on_segment_xml,
    world_xml,
)

SIGN_TRIES = 200  # draws of (bearing, distance) per sign before giving up
SIGN_CLEARANCE = 0.35  # m, a sign's keep-out radius

FLOOR_KINDS = ("wood", "checker", "tiles", "carpet")
WALL_KINDS = ("plaster", "stripes", "checker")


@dataclass
class SceneObject:
    """One object on the floor: kind (box | cylinder | sphere | table | stop_sign), pose, size, colour."""

    kind: str
    x: float
    y: float
    yaw: float = 0.0
    size: tuple = ()  # box: (w, d, h); cylinder: (r, h); sphere: (r,); table: (w, d, h)
    rgba: tuple = (0.5, 0.5, 0.5, 1.0)
    role: str = "furniture"  # furniture | clutter | distractor | sign


@dataclass
class SceneSpec:
    seed: int
    room: tuple  # width (x), depth (y), wall height
    floor: dict
    wall: dict
    lights: list
    objects: list = field(default_factory=list)
    start: tuple = (0.0, 0.0, 0.0)
    extra_xml: str = ""
    extra_assets_xml: str = ""
    extra_assets: dict = field(default_factory=dict)
    counts: dict = field(default_factory=dict)  # {"requested": {role: n}, "placed": {role: n}}

    def signs(self) -> list[SceneObject]:
        return [o for o in self.objects if o.kind == "stop_sign"]


def _muted_colour(rng, lo=0.25, hi=0.85) -> tuple:
    """A colour that is not red by the detector's test (R <= G + B), so only distractors read as red."""
    while True:
        c = rng.uniform(lo, hi, 3)
        if c[0] <= c[1] + c[2] - 0.05:
            return (*np.round(c, 3), 1.0)


def _red_colour(rng) -> tuple:
    return (round(rng.uniform(0.6, 0.95), 3), round(rng.uniform(0.0, 0.15), 3), round(rng.uniform(0.0, 0.15), 3),
            1.0)


def _free_spot(rng, room, placed, radius, margin=0.3, keep_clear=((0.0, 0.0, 0.6),), tries=200):
    """A position in the room at least `radius` clear of the walls, of `placed` circles and of keep_clear."""
    w, d = room[0] / 2, room[1] / 2
    for _ in range(tries):
        x, y = rng.uniform(-w + radius + margin, w - radius - margin), rng.uniform(-d + radius + margin,
                                                                                   d - radius - margin)
        if all(np.hypot(x - px, y - py) > radius + pr for px, py, pr in placed) and all(
                np.hypot(x - cx, y - cy) > cr + radius for cx, cy, cr in keep_clear):
            return x, y
    return None


def _draw_look(rng, room_size):
    """Room size (w, d, wall height), floor, wall and lights of a scene, in the generator's draw order."""
    room = (float(rng.uniform(*room_size)), float(rng.uniform(*room_size)), float(rng.uniform(0.5, 1.2)))
    floor = {"kind": FLOOR_KINDS[rng.integers(len(FLOOR_KINDS))], "colour": _muted_colour(rng, 0.3, 0.8)[:3],
             "seed": int(rng.integers(1 << 30)), "repeat": float(rng.uniform(0.3, 1.0))}
    wall = {"kind": WALL_KINDS[rng.integers(len(WALL_KINDS))], "colour": _muted_colour(rng, 0.5, 0.95)[:3],
            "seed": int(rng.integers(1 << 30))}
    lights = []
    for _ in range(int(rng.integers(1, 4))):
        direction = np.array([rng.uniform(-0.6, 0.6), rng.uniform(-0.6, 0.6), -1.0])
        lights.append({"dir": tuple(np.round(direction, 3)), "diffuse": round(float(rng.uniform(0.3, 0.7)), 3),
                       "ambient": round(float(rng.uniform(0.05, 0.2)), 3)})
    return room, floor, wall, lights


def _place(rng, room, placed, objects, kind, radius, size, rgba, role, yaw=None):
    """Put an object of footprint `radius` on a free spot (appended to `placed` and `objects`); None if none."""
    spot = _free_spot(rng, room, placed, radius)
    if spot is None:
        return None
    placed.append((*spot, radius))
    obj = SceneObject(kind, *np.round(spot, 4), round(float(rng.uniform(-np.pi, np.pi) if yaw is None else yaw), 4),
                      tuple(np.round(size, 4)), rgba, role)
    objects.append(obj)
    return obj


def _place_signs(rng, seed, room, start, n, placed, objects):
    """Stop signs facing the robot's start, within its camera's view half of the time; ValueError if one
    does not fit."""
    for k in range(n):
        in_view = rng.random() < 0.5
        for _ in range(SIGN_TRIES):
            bearing = start[2] + (rng.uniform(-0.5, 0.5) if in_view else rng.uniform(-np.pi, np.pi))
            dist = rng.uniform(0.8, min(room[:2]) / 2 - 0.4)
            x, y = dist * np.cos(bearing), dist * np.sin(bearing)
            if all(np.hypot(x - px, y - py) >= pr + SIGN_CLEARANCE for px, py, pr in placed):
                break
        else:
            raise ValueError(f"scene seed {seed}: no room for stop sign {k + 1} of {n} in a "
                             f"{room[0]:.1f} x {room[1]:.1f} m room; ask for fewer signs (n_signs)")
        placed.append((x, y, SIGN_CLEARANCE))
        # The face normal is R(yaw) (0, -1) = (sin yaw, -cos yaw); yaw = bearing - pi/2 points it at the origin.
        objects.append(SceneObject("stop_sign", round(float(x), 4), round(float(y), 4),
                                   round(float(bearing - np.pi / 2), 4), (), (0.8, 0.1, 0.1, 1), "sign"))


def _place_distractors(rng, seed, room, n, placed, objects):
    """Red boxes, spheres and cylinders (what a colour detector mistakes for signs); ValueError if one
    does not fit."""
    for k in range(n):
        kind = ("box", "sphere", "cylinder")[rng.integers(3)]
        s = rng.uniform(0.1, 0.3)
        size = {"box": (s, s, s * rng.uniform(0.8, 2.5)), "sphere": (s / 2,), "cylinder": (s / 2, s * 2)}[kind]
        if _place(rng, room, placed, objects, kind, s, size, _red_colour(rng), "distractor") is None:
            raise ValueError(f"scene seed {seed}: no room for distractor {k + 1} of {n} in a "
                             f"{room[0]:.1f} x {room[1]:.1f} m room; ask for fewer (n_distractors)")


def _place_furniture_and_clutter(rng, room, n_furniture, n_clutter, placed, objects):
    """Furniture, then clutter, in what room is left; what does not fit is left out."""
    for _ in range(n_furniture):
        kind = ("box", "table", "cylinder")[rng.integers(3)]
        if kind == "cylinder":
            r = rng.uniform(0.1, 0.35)
            _place(rng, room, placed, objects, kind, r, (r, rng.uniform(0.3, 1.0)), _muted_colour(rng), "furniture")
        else:
            w, dd = rng.uniform(0.4, 1.4), rng.uniform(0.3, 0.9)
            h = rng.uniform(0.4, 0.9)
            _place(rng, room, placed, objects, kind, np.hypot(w, dd) / 2, (w, dd, h), _muted_colour(rng), "furniture")
    for _ in range(n_clutter):
        kind = ("box", "sphere", "cylinder")[rng.integers(3)]
        s = rng.uniform(0.04, 0.15)
        size = {"box": (s, s * rng.uniform(0.6, 1.5), s * rng.uniform(0.6, 2.0)), "sphere": (s / 2,),
                "cylinder": (s / 2, s * rng.uniform(0.8, 3.0))}[kind]
        _place(rng, room, placed, objects, kind, s, size, _muted_colour(rng, 0.1, 0.95), "clutter")


def random_scene_spec(seed: int, n_furniture=(3, 7), n_clutter=(3, 10), n_distractors=(0, 3),
                      n_signs=(0, 2), room_size=(4.0, 9.0), warn: bool = True) -> SceneSpec:
    """Draw a scene: the robot at the room centre facing +x, everything else placed around it.

    Counts are (low, high) inclusive ranges; each is drawn, then the objects are placed: stop signs first
    (facing the robot's start, within its camera's view half of the time), then red distractors, then
    furniture and clutter. The drawn and placed counts are in `spec.counts`; a sign or distractor that
    does not fit is a ValueError, furniture or clutter that does not fit is dropped with a warning
    (`warn=False`: silently, still counted).
    """
    rng = np.random.default_rng(seed)
    room, floor, wall, lights = _draw_look(rng, room_size)
    start = (0.0, 0.0, float(rng.uniform(-np.pi, np.pi)))
    placed: list = []
    objects: list[SceneObject] = []
    requested = {role: int(rng.integers(lo, hi + 1)) for role, (lo, hi) in
                 [("sign", n_signs), ("distractor", n_distractors), ("furniture", n_furniture),
                  ("clutter", n_clutter)]}
    _place_signs(rng, seed, room, start, requested["sign"], placed, objects)
    _place_distractors(rng, seed, room, requested["distractor"], placed, objects)
    _place_furniture_and_clutter(rng, room, requested["furniture"], requested["clutter"], placed, objects)
    counts = {"requested": requested, "placed": {role: sum(o.role == role for o in objects) for role in requested}}
    dropped = {role: n - counts["placed"][role] for role, n in requested.items() if counts["placed"][role] < n}
    if dropped and warn:
        warnings.warn(f"scene seed {seed}: no room left for {dropped} in a {room[0]:.1f} x {room[1]:.1f} m room "
                      f"(placed {counts['placed']}; see spec.counts)", stacklevel=2)
    return SceneSpec(seed, room, floor, wall, lights, objects, start, counts=counts)


def _floor_image(floor: dict) -> np.ndarray:
    colour = np.array(floor["colour"]) * 255
    kind, seed = floor["kind"], floor["seed"]
    if kind == "wood":
        return textures.wood_texture(512, colour, seed=seed)
    if kind == "checker":
        return textures.checker_texture(512, 8, colour, colour * 0.7, seed=seed, grain=5)
    if kind == "tiles":
        image = textures.checker_texture(512, 4, colour, colour * 0.95, seed=seed, grain=3)
        grout = (np.arange(512) % 128) < 4
        image[grout, :] = image[:, grout] = (colour * 0.5).astype(np.uint8)
        return image
    return textures.noise_texture(512, colour, seed=seed, amplitude=8)


def _wall_image(wall: dict) -> np.ndarray:
    colour = np.array(wall["colour"]) * 255
    kind, seed = wall["kind"], wall["seed"]
    if kind == "stripes":
        image = textures.noise_texture(256, colour, seed=seed, amplitude=6)
        stripes = (np.arange(256) // 16) % 2 == 0
        image[:, stripes] = (image[:, stripes] * 0.85).astype(np.uint8)
        return image
    if kind == "checker":
        return textures.checker_texture(256, 8, colour, colour * 0.85, seed=seed, grain=3)
    return textures.noise_texture(256, colour, seed=seed)


def _object_xml(i: int, obj: SceneObject) -> str:
    name = f"{obj.role}{i}_{obj.kind}"
    if obj.kind == "box":
        w, d, h = obj.size
        return box_geom_xml(name, (obj.x, obj.y), (w, d), h, obj.yaw, rgba=obj.rgba)
    if obj.kind == "cylinder":
        r, h = obj.size
        return cylinder_geom_xml(name, (obj.x, obj.y), r, h, obj.rgba)
    if obj.kind == "sphere":
        (r,) = obj.size
        return (f'<geom name="{name}" type="sphere" pos="{obj.x} {obj.y} {r}" size="{r}" '
                f'rgba="{" ".join(map(str, obj.rgba))}" group="0"/>')
    if obj.kind == "table":
        w, d, h = obj.size
        c, s = np.cos(obj.yaw), np.sin(obj.yaw)
        legs = [(obj.x + c * dx - s * dy, obj.y + s * dx + c * dy)
                for dx in (-w / 2 + 0.05, w / 2 - 0.05) for dy in (-d / 2 + 0.05, d / 2 - 0.05)]
        parts = [box_geom_xml(f"{name}_top", (obj.x, obj.y), (w, d), 0.04, obj.yaw, rgba=obj.rgba, z0=h - 0.04)]
        parts += [cylinder_geom_xml(f"{name}_leg{k}", leg, 0.025, h - 0.04, obj.rgba) for k, leg in enumerate(legs)]
        return "\n    ".join(parts)
    if obj.kind == "stop_sign":
        return stop_sign_body_xml((obj.x, obj.y, obj.yaw), name=f"stop_sign{i}")
    raise ValueError(f"scene object {i}: unknown kind {obj.kind!r}")


def scene_world(spec: SceneSpec) -> World:
    """The MJCF `World` of a scene spec, with the robot at `spec.start`."""
    width, depth, height = spec.room
    floor_xml, assets = floor_assets("floor", _floor_image(spec.floor), spec.floor["repeat"])
    wall_xml, wall_png = wall_assets("wall", _wall_image(spec.wall))
    sign_xml, sign_png = stop_sign_assets()
    assets |= wall_png | sign_png | spec.extra_assets
    corners = [(-width / 2, -depth / 2), (width / 2, -depth / 2), (width / 2, depth / 2), (-width / 2, depth / 2)]
    walls = [wall_on_segment_xml(f"wall{i}", [*corners[i], *corners[(i + 1) % 4]], (0, 0), "wall", height=height)
             for i in range(4)]
    parts = [floor_geom_xml((0, 0), (width / 2 + 0.3, depth / 2 + 0.3)), *walls]
    parts += [_object_xml(i, obj) for i, obj in enumerate(spec.objects)]
    parts.append(spec.extra_xml)
    lights = "\n    ".join(
        f'<light name="light{i}" directional="true" pos="0 0 4" dir="{" ".join(map(str, L["dir"]))}" '
        f'diffuse="{L["diffuse"]} {L["diffuse"]} {L["diffuse"]}" ambient="{L["ambient"]} {L["ambient"]} '
        f'{L["ambient"]}" castshadow="false"/>' for i, L in enumerate(spec.lights))
    xml = world_xml(f"scene{spec.seed}", floor_xml + wall_xml + sign_xml + spec.extra_assets_xml,
                    "\n    ".join(parts), spec.start, light_xml=lights)
    signs = [(o.x, o.y, o.yaw) for o in spec.signs()]
    texture_maps = {f"stop_sign{i}_board": sign_texture_map() for i, o in enumerate(spec.objects)
                    if o.kind == "stop_sign"}
    return World(f"scene{spec.seed}", xml, assets, spec.start, None, signs[0] if signs else None,
                 (-width / 2 - 0.3, width / 2 + 0.3, -depth / 2 - 0.3, depth / 2 + 0.3), texture_maps,
                 {"spec": spec, "stop_signs": signs})


def random_scene(seed: int, **counts) -> World:
    """`scene_world(random_scene_spec(seed, **counts))`."""
    return scene_world(random_scene_spec(seed, **counts))
