"""Articulated human figures for the rendered datasets (Problem 3's pedestrian windows, Problem 4's scenes).

A person is plain data, a `PersonSpec` (body build, colours, clothing, hair, bag, and the body pose:
walking phase and stride, arm swing, elbows, torso twist, head turn, lean), drawn by
`random_person(rng)`; `person_parts(person, pose, name)` turns it into MJCF at a floor pose
(x, y, yaw): a `<body>` of capsules, ellipsoids and boxes (head, hair, neck, torso, hips, upper and
lower arms, hands, upper and lower legs, feet), its materials (matte: specular 0.05, MuJoCo's default
0.5 makes figures look glossy) and in-memory textures (cloth weave, stripes, checks). The figure's
forward is its local +x, so yaw is the direction it faces; yaw pointing at the camera shows its front.

    rng = np.random.default_rng(0)
    person = random_person(rng)                        # seeded: same rng state, same person
    parts = person_parts(person, (2.0, 0.5, np.pi), "person0")
    add_person(scene_spec, parts)                      # hw2lib.sim.scenes.SceneSpec extras
    # or: xml = ... parts.body_xml ..., assets_xml = ... parts.assets_xml ..., assets |= parts.assets
    model = world.model(); data = mujoco.MjData(model); mujoco.mj_forward(model, data)
    box = person_pixel_box(camera, data, "person0")   # [ymin, xmin, ymax, xmax] px, or None

Sizes are metres for a person `person.height` tall (1.5-1.95 m by default); `scale` in
`person_parts` shrinks the whole figure (e.g. for the TurtleBot's toy-sized worlds). Geoms are in
geom group `group` (default 0: seen by cameras and the lidar; the pedestrian scenes use 2 so a
view can be rendered with and without its people); their names start with the person's name, so
`person_geom_ids(model, name)` finds them. The pose kinds are "walking" (stride 0.15-0.4 rad, arms
swinging against the legs), "standing" (feet together or apart, arms hanging, bent or on a phone) and
"turned" (a standing or slow walking figure whose upper body and head twist against the legs);
facing variety comes from the placement yaw.

Body proportions follow the usual anthropometric fractions of stature (Drillis & Contini 1966):
shoulder 0.818 H, hip 0.53 H, knee 0.285 H, ankle 0.039 H, upper arm 0.186 H, forearm 0.146 H,
hand 0.108 H, head 0.13 H.
"""

from dataclasses import dataclass, field

import cv2
import mujoco
import numpy as np

from hw2lib.sim import textures

POSE_KINDS = ("walking", "standing", "turned")
PATTERNS = ("plain", "weave", "stripes", "checks")
SPECULAR = 0.05  # matte (MuJoCo's default 0.5 makes skin and cloth look like plastic)

# Skin tones (RGB 0-1), light to dark; clothes drawn from a palette weighted to the muted colours of street
# clothing (dark blues, greys, blacks, browns) with some bright ones.
SKIN_TONES = np.array([[0.94, 0.80, 0.70], [0.87, 0.70, 0.57], [0.78, 0.58, 0.44], [0.62, 0.44, 0.32],
                       [0.45, 0.31, 0.22], [0.32, 0.22, 0.16]])
HAIR_COLOURS = np.array([[0.08, 0.06, 0.05], [0.18, 0.12, 0.08], [0.35, 0.24, 0.14], [0.55, 0.42, 0.25],
                         [0.75, 0.62, 0.40], [0.55, 0.55, 0.55]])
CLOTH_COLOURS = np.array([[0.10, 0.10, 0.12], [0.18, 0.20, 0.28], [0.12, 0.16, 0.35], [0.35, 0.35, 0.37],
                          [0.55, 0.55, 0.55], [0.85, 0.85, 0.82], [0.30, 0.22, 0.15], [0.50, 0.40, 0.28],
                          [0.25, 0.32, 0.22], [0.60, 0.15, 0.15], [0.20, 0.40, 0.65], [0.75, 0.65, 0.45],
                          [0.45, 0.20, 0.40], [0.85, 0.55, 0.20]])
CLOTH_WEIGHTS = np.array([4, 4, 3, 3, 2, 2, 2, 1.5, 1.5, 1, 1, 1, 0.7, 0.5])


@dataclass(frozen=True)
class PersonSpec:
    """One person: build, looks and body pose (angles in radians; flexion forward is positive)."""

    height: float = 1.75  # m, stature H
    build: float = 1.0  # width factor (shoulders, hips)
    girth: float = 1.0  # limb and torso thickness factor
    skin: tuple = (0.87, 0.70, 0.57)
    hair: tuple = (0.18, 0.12, 0.08)
    hair_style: str = "short"  # short | long | bald | cap
    top: tuple = (0.2, 0.3, 0.5)
    top_pattern: str = "plain"
    sleeves: str = "long"  # long | short
    coat: bool = False  # a coat down to mid-thigh over the top
    bottom: tuple = (0.15, 0.15, 0.2)
    bottom_kind: str = "trousers"  # trousers | shorts | skirt
    shoes: tuple = (0.1, 0.1, 0.1)
    bag: str = "none"  # none | backpack | shoulder
    bag_colour: tuple = (0.2, 0.2, 0.2)
    kind: str = "standing"  # one of POSE_KINDS
    hip: tuple = (0.0, 0.0)  # left, right hip flexion
    knee: tuple = (0.05, 0.05)  # left, right knee flexion (>= 0)
    spread: float = 0.03  # leg abduction (each leg)
    shoulder: tuple = (0.0, 0.0)  # left, right shoulder flexion
    abduction: tuple = (0.08, 0.08)  # left, right arm abduction (away from the body)
    elbow: tuple = (0.15, 0.15)  # left, right elbow flexion (>= 0)
    twist: float = 0.0  # upper body yaw against the legs
    head_yaw: float = 0.0
    head_pitch: float = 0.0
    lean: float = 0.0  # whole-body forward lean
    seed: int = 0  # texture seed
    extra: dict = field(default_factory=dict, compare=False)


def _pick(rng, table, weights=None):
    p = None if weights is None else np.asarray(weights, float) / np.sum(weights)
    colour = table[rng.choice(len(table), p=p)] * rng.uniform(0.85, 1.12, 3)
    return tuple(float(c) for c in np.round(np.clip(colour, 0.02, 0.98), 3))


def _pose(rng, kind: str) -> dict:
    """Joint angles of a walking, standing or turned figure."""
    if kind == "walking" or (kind == "turned" and rng.random() < 0.4):
        stride = rng.uniform(0.15, 0.4) if kind == "walking" else rng.uniform(0.08, 0.2)
        phase = rng.uniform(0, 2 * np.pi)
        s = np.sin(phase)
        hip = (stride * s, -stride * s)
        # The leg swinging forward bends its knee (most at mid-swing); the stance leg is nearly straight.
        knee = tuple(0.05 + 1.1 * stride * max(0.0, np.cos(phase + sign * np.pi / 2)) for sign in (1, -1))
        swing = rng.uniform(0.4, 0.9) * stride
        shoulder = (-swing * s, swing * s)
        elbow = tuple(rng.uniform(0.1, 0.5, 2))
        spread = rng.uniform(0.0, 0.04)
        abduction = tuple(rng.uniform(0.05, 0.15, 2))
    else:
        hip = tuple(rng.uniform(-0.08, 0.08, 2))
        knee = tuple(rng.uniform(0.0, 0.12, 2))
        spread = rng.uniform(0.0, 0.12)
        arms = rng.choice(["hanging", "bent", "phone", "pockets"], p=[0.45, 0.25, 0.15, 0.15])
        shoulder = tuple(rng.uniform(-0.15, 0.15, 2))
        abduction = tuple(rng.uniform(0.04, 0.2, 2))
        elbow = tuple(rng.uniform(0.05, 0.3, 2))
        if arms == "bent":
            shoulder, elbow = tuple(rng.uniform(0.0, 0.4, 2)), tuple(rng.uniform(0.6, 1.4, 2))
        elif arms == "phone":
            side = int(rng.integers(2))
            shoulder = tuple(rng.uniform(0.3, 0.6) if i == side else shoulder[i] for i in range(2))
            elbow = tuple(rng.uniform(1.6, 2.1) if i == side else elbow[i] for i in range(2))
        elif arms == "pockets":
            shoulder, elbow = tuple(rng.uniform(-0.25, -0.05, 2)), tuple(rng.uniform(0.4, 0.8, 2))
            abduction = tuple(rng.uniform(0.15, 0.3, 2))
    twist = rng.uniform(-0.7, 0.7) if kind == "turned" else rng.uniform(-0.1, 0.1)
    head_yaw = (rng.uniform(-1.0, 1.0) if kind == "turned" else rng.uniform(-0.4, 0.4))
    return {"hip": tuple(map(float, hip)), "knee": tuple(map(float, knee)), "spread": float(spread),
            "shoulder": tuple(map(float, shoulder)), "abduction": tuple(map(float, abduction)),
            "elbow": tuple(map(float, elbow)), "twist": float(twist), "head_yaw": float(head_yaw),
            "head_pitch": float(rng.uniform(-0.15, 0.25)), "lean": float(rng.uniform(-0.04, 0.08))}


def random_person(rng: np.random.Generator, kind: str | None = None, height=(1.5, 1.95)) -> PersonSpec:
    """A seeded random person: `kind` in POSE_KINDS (None: walking 50 %, standing 30 %, turned 20 %)."""
    if kind is None:
        kind = str(rng.choice(POSE_KINDS, p=[0.5, 0.3, 0.2]))
    if kind not in POSE_KINDS:
        raise ValueError(f"person kind {kind!r}: expected one of {', '.join(POSE_KINDS)}")
    H = float(rng.uniform(*height)) if np.ndim(height) else float(height)
    skin = _pick(rng, SKIN_TONES)
    bottom_kind = str(rng.choice(["trousers", "shorts", "skirt"], p=[0.75, 0.12, 0.13]))
    return PersonSpec(
        height=round(H, 3), build=round(float(rng.uniform(0.9, 1.2)), 3),
        girth=round(float(rng.uniform(0.9, 1.3)), 3),
        skin=skin, hair=_pick(rng, HAIR_COLOURS),
        hair_style=str(rng.choice(["short", "long", "bald", "cap"], p=[0.5, 0.3, 0.08, 0.12])),
        top=_pick(rng, CLOTH_COLOURS, CLOTH_WEIGHTS), top_pattern=str(rng.choice(PATTERNS, p=[0.4, 0.3, 0.2, 0.1])),
        sleeves=str(rng.choice(["long", "short"], p=[0.7, 0.3])), coat=bool(rng.random() < 0.25),
        bottom=_pick(rng, CLOTH_COLOURS, CLOTH_WEIGHTS), bottom_kind=bottom_kind,
        shoes=_pick(rng, CLOTH_COLOURS[:8]),
        bag=str(rng.choice(["none", "backpack", "shoulder"], p=[0.6, 0.2, 0.2])),
        bag_colour=_pick(rng, CLOTH_COLOURS, CLOTH_WEIGHTS), kind=kind, seed=int(rng.integers(1 << 30)),
        **_pose(rng, kind))


def cloth_texture(pattern: str, colour, seed: int, size: int = 64) -> np.ndarray:
    """An RGB uint8 cloth texture: plain (faint folds), weave (fine noise), stripes or checks."""
    rng = np.random.default_rng(seed)
    base = np.asarray(colour, float) * 255
    folds = cv2.GaussianBlur(rng.normal(0, 1, (size, size)), (0, 0), size / 12)
    folds /= folds.std() + 1e-9
    shade = 1 + 0.05 * folds
    if pattern == "weave":
        shade = shade + 0.04 * rng.normal(0, 1, (size, size))
    elif pattern == "stripes":
        period = int(rng.integers(6, 16))
        shade = shade * np.where((np.arange(size)[:, None] // (period // 2)) % 2 == 0, 1.0, rng.uniform(0.5, 0.8))
    elif pattern == "checks":
        period = int(rng.integers(8, 20))
        i = np.arange(size) // (period // 2)
        shade = shade * np.where((i[:, None] + i[None, :]) % 2 == 0, 1.0, rng.uniform(0.55, 0.8))
    image = base[None, None, :] * np.broadcast_to(shade, (size, size))[..., None]
    return np.clip(image, 0, 255).astype(np.uint8)


@dataclass
class PersonParts:
    """MJCF of one person: a worldbody `<body>`, its `<asset>` entries and their in-memory files."""

    name: str
    body_xml: str
    assets_xml: str
    assets: dict
    pose: tuple  # x, y, yaw on the floor
    height: float  # m, after scale


def _q(rx: float, ry: float, rz: float) -> str:
    """MJCF quat of intrinsic x-y-z Euler angles in radians (independent of the model's compiler angle unit)."""
    q = np.zeros(4)
    mujoco.mju_euler2Quat(q, np.array([rx, ry, rz], float), "xyz")
    return _f(q)


def _f(values) -> str:
    return " ".join(f"{v:.5f}" for v in np.ravel(values))


def _materials(p: PersonSpec, name: str) -> tuple[str, dict]:
    xml, files = [], {}
    looks = {"skin": (p.skin, "weave", 0), "hair": (p.hair, "weave", 1), "top": (p.top, p.top_pattern, 2),
             "bottom": (p.bottom, "plain" if p.top_pattern != "plain" else "weave", 3),
             "shoes": (p.shoes, "plain", 4), "bag": (p.bag_colour, "weave", 5)}
    for part, (colour, pattern, k) in looks.items():
        mat = f"{name}_{part}"
        if part == "skin":  # skin: a flat colour (no texture), just matte
            xml.append(f'<material name="{mat}" rgba="{_f(colour)} 1" specular="{SPECULAR}" shininess="0.1"/>')
            continue
        files[f"{mat}.png"] = textures.png_bytes(cloth_texture(pattern, colour, p.seed + k))
        xml.append(f'<texture name="{mat}_tex" type="2d" file="{mat}.png"/>'
                   f'<material name="{mat}" texture="{mat}_tex" texrepeat="2 2" specular="{SPECULAR}" '
                   f'shininess="0.1"/>')
    return "".join(xml), files


def _leg_drop(H, hip, knee):
    """Height the foot sole sits above the floor for hip/knee flexion (planar FK, straight leg = 0)."""
    T, S = 0.245 * H, 0.246 * H
    return T * (1 - np.cos(hip)) + S * (1 - np.cos(hip - knee))


def person_parts(p: PersonSpec, pose=(0.0, 0.0, 0.0), name: str = "person0", scale: float = 1.0,
                 group: int = 0) -> PersonParts:
    """MJCF of person `p` standing on the floor at pose (x, y, yaw), every name prefixed with `name`,
    its geoms in geom `group` (0: seen by cameras and lidar; another group lets a renderer hide people)."""
    H = p.height * scale
    bw, g = p.build, p.girth
    x, y, yaw = map(float, pose)
    geoms = _GeomWriter(name, group)
    # Grounding: the lowest foot touches the floor.
    drop = min(_leg_drop(H, p.hip[i], p.knee[i]) for i in range(2))
    hip_z = 0.53 * H - drop
    pelvis_w = 0.095 * H * bw
    out = [f'<body name="{name}" pos="{x:.5f} {y:.5f} 0" quat="{_q(0, 0, yaw)}">',
           f'<body name="{name}_pelvis" pos="0 0 {hip_z:.5f}" quat="{_q(0, p.lean, 0)}">']
    bottom = "bottom"
    out.append(geoms.ellipsoid("hips", (0, 0, 0.01 * H), (0.065 * H * g, pelvis_w, 0.07 * H), bottom))
    for i, side in enumerate((1, -1)):
        thigh_r, shank_r = 0.044 * H * g, 0.033 * H * g
        T, S = 0.245 * H, 0.246 * H
        leg_cloth = "bottom" if p.bottom_kind == "trousers" else "skin"
        thigh_cloth = "bottom" if p.bottom_kind != "skirt" else "skin"
        out.append(f'<body name="{name}_thigh{i}" pos="0 {side * 0.05 * H * bw:.5f} 0" '
                   f'quat="{_q(side * p.spread, -p.hip[i], 0)}">')
        out.append(geoms.capsule(f"thigh{i}", (0, 0, -0.02 * H), (0, 0, -T), thigh_r, thigh_cloth))
        out.append(f'<body name="{name}_shank{i}" pos="0 0 {-T:.5f}" quat="{_q(0, p.knee[i], 0)}">')
        out.append(geoms.capsule(f"shank{i}", (0, 0, 0), (0, 0, -S + 0.012 * H), shank_r, leg_cloth))
        foot_pitch = p.hip[i] - p.knee[i] - p.lean
        out.append(f'<body name="{name}_foot{i}" pos="0 0 {-S:.5f}" quat="{_q(0, foot_pitch, 0)}">')
        out.append(geoms.ellipsoid(f"foot{i}", (0.035 * H, 0, -0.017 * H),
                                   (0.07 * H, 0.03 * H * g, 0.022 * H), "shoes"))
        out.append("</body></body></body>")
    if p.bottom_kind == "skirt":
        out.append(geoms.ellipsoid("skirt", (0, 0, -0.1 * H), (0.075 * H * g, pelvis_w * 1.1, 0.14 * H), bottom))
    out.extend(_upper_body(p, H, geoms, name))
    out.append("</body></body>")
    assets_xml, files = _materials(p, name)
    return PersonParts(name, "\n".join(out), assets_xml, files, (x, y, yaw), H)


def _upper_body(p: PersonSpec, H: float, geoms, name: str) -> list[str]:
    bw, g = p.build, p.girth
    top = "top"
    out = [f'<body name="{name}_torso" pos="0 0 {0.03 * H:.5f}" quat="{_q(0, 0, p.twist)}">']
    chest_z = 0.19 * H
    out.append(geoms.ellipsoid("abdomen", (0, 0, 0.07 * H), (0.07 * H * g, 0.095 * H * bw, 0.1 * H), top))
    out.append(geoms.ellipsoid("chest", (0, 0, chest_z), (0.075 * H * g, 0.108 * H * bw, 0.105 * H), top))
    shoulder_z, shoulder_y = 0.288 * H - 0.03 * H, 0.12 * H * bw
    out.append(geoms.capsule("shoulders", (0, -shoulder_y + 0.03 * H, shoulder_z - 0.02 * H),
                             (0, shoulder_y - 0.03 * H, shoulder_z - 0.02 * H), 0.04 * H * g, top))
    if p.coat:
        out.append(geoms.ellipsoid("coat", (0, 0, 0.02 * H), (0.082 * H * g, 0.112 * H * bw, 0.2 * H), top))
    if p.bag == "backpack":
        out.append(geoms.box("bag", (-0.1 * H * g, 0, chest_z - 0.02 * H), (0.035 * H, 0.07 * H, 0.09 * H), "bag"))
    elif p.bag == "shoulder":
        out.append(geoms.box("bag", (0.0, 0.11 * H * bw, -0.02 * H), (0.06 * H, 0.03 * H, 0.06 * H), "bag"))
        out.append(geoms.capsule("strap", (0.0, 0.11 * H * bw, 0.02 * H), (0.0, -0.06 * H * bw, shoulder_z),
                                 0.006 * H, "bag"))
    for i, side in enumerate((1, -1)):
        U, F = 0.186 * H, 0.146 * H
        sleeve = "top" if p.sleeves == "long" else "skin"
        out.append(f'<body name="{name}_upperarm{i}" pos="0 {side * shoulder_y:.5f} {shoulder_z:.5f}" '
                   f'quat="{_q(side * p.abduction[i], -p.shoulder[i], 0)}">')
        out.append(geoms.capsule(f"upperarm{i}", (0, 0, 0), (0, 0, -U), 0.032 * H * g, top))
        out.append(f'<body name="{name}_forearm{i}" pos="0 0 {-U:.5f}" quat="{_q(0, -p.elbow[i], 0)}">')
        out.append(geoms.capsule(f"forearm{i}", (0, 0, 0), (0, 0, -F), 0.026 * H * g, sleeve))
        out.append(geoms.ellipsoid(f"hand{i}", (0, 0, -F - 0.045 * H), (0.02 * H, 0.014 * H, 0.045 * H), "skin"))
        out.append("</body></body>")
    neck_z = 0.3 * H
    out.append(geoms.capsule("neck", (0, 0, neck_z - 0.03 * H), (0, 0, neck_z + 0.03 * H), 0.03 * H, "skin"))
    out.append(f'<body name="{name}_head" pos="0 0 {neck_z + 0.035 * H:.5f}" '
               f'quat="{_q(0, p.head_pitch, p.head_yaw)}">')
    head = (0.055 * H, 0.045 * H, 0.065 * H)
    out.append(geoms.ellipsoid("head", (0.005 * H, 0, head[2]), head, "skin"))
    if p.hair_style in ("short", "long"):
        out.append(geoms.ellipsoid("hair", (-0.012 * H, 0, head[2] + 0.014 * H),
                                   (head[0] * 0.98, head[1] * 1.06, head[2] * 0.85), "hair"))
    if p.hair_style == "long":
        out.append(geoms.ellipsoid("hairlong", (-0.03 * H, 0, 0.02 * H), (0.03 * H, 0.05 * H, 0.08 * H), "hair"))
    if p.hair_style == "cap":
        out.append(geoms.ellipsoid("cap", (0, 0, head[2] + 0.025 * H), (head[0] * 1.05, head[1] * 1.07,
                                                                         head[2] * 0.62), "bag"))
    out.append("</body></body>")
    return out


class _GeomWriter:
    """MJCF geom lines, named <person>_<part>, with the person's materials, in one geom group."""

    def __init__(self, name: str, group: int = 0):
        self.name, self.group = name, group

    def _tail(self, part, material):
        return (f'name="{self.name}_{part}" material="{self.name}_{material}" group="{self.group}" contype="0" '
                f'conaffinity="0"')

    def capsule(self, part, a, b, radius, material):
        return f'<geom type="capsule" fromto="{_f(a)} {_f(b)}" size="{radius:.5f}" {self._tail(part, material)}/>'

    def ellipsoid(self, part, pos, half, material):
        return f'<geom type="ellipsoid" pos="{_f(pos)}" size="{_f(half)}" {self._tail(part, material)}/>'

    def box(self, part, pos, half, material):
        return f'<geom type="box" pos="{_f(pos)}" size="{_f(half)}" {self._tail(part, material)}/>'


def add_person(scene_spec, parts: PersonParts) -> None:
    """Append a person to a `hw2lib.sim.scenes.SceneSpec` (its extra_xml / extra_assets_xml / extra_assets)."""
    scene_spec.extra_xml += "\n" + parts.body_xml
    scene_spec.extra_assets_xml += parts.assets_xml
    scene_spec.extra_assets.update(parts.assets)


def person_geom_ids(model: mujoco.MjModel, name: str) -> np.ndarray:
    """Ids of the geoms of person `name` (geoms named `<name>_<part>`)."""
    ids = [g for g in range(model.ngeom)
           if (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or "").startswith(name + "_")]
    if not ids:
        raise ValueError(f"no person named {name!r} in the model")
    return np.array(ids)


_DIRECTIONS = np.array([[i, j, k] for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1)
                        if (i, j, k) != (0, 0, 0)], float)
_DIRECTIONS /= np.linalg.norm(_DIRECTIONS, axis=1, keepdims=True)


def person_points(model: mujoco.MjModel, data: mujoco.MjData, name: str) -> np.ndarray:
    """(N, 3) world points on the surfaces of person `name`'s geoms (26 directions per sphere/end cap).

    Capsule: the two end-cap spheres; ellipsoid: its size along each direction; box: its corners and
    edge midpoints. After `mj_forward`.
    """
    points = []
    for gid in person_geom_ids(model, name):
        R = data.geom_xmat[gid].reshape(3, 3)
        c = data.geom_xpos[gid]
        size = model.geom_size[gid]
        kind = model.geom_type[gid]
        if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
            local = np.vstack([_DIRECTIONS * size[0] + [0, 0, s * size[1]] for s in (-1, 1)])
        elif kind == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
            local = _DIRECTIONS * size[:3]
        else:  # box
            local = np.sign(_DIRECTIONS) * size[:3]
        points.append(c + local @ R.T)
    return np.vstack(points)


def person_pixel_box(camera, data: mujoco.MjData, name: str) -> tuple | None:
    """[ymin, xmin, ymax, xmax] pixel box (clipped to the image) of person `name` seen by a
    `hw2lib.sim.render.Camera`, from its surface points; None when it is behind the camera or off-image."""
    return camera.bounding_box(data, person_points(camera.model, data, name))
