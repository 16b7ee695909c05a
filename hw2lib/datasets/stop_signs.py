"""The rendered sign dataset of Problem 4: stop_sign / pedestrian / neg (its file format: hw2lib.transfer.data).

`write_signs(seed)` (`hw2 data signs`) renders procedural MuJoCo scenes (`hw2lib.sim.scenes`) from the
robot's 300x300 camera into the original's folder layout:

    data/generated/signs/datasets/train/<label>/*.jpg   (>= 300 per class)
    data/generated/signs/datasets/test/<label>/*.jpg    (>= 80 per class)
    data/generated/signs/datasets/both/*.jpg + *.json   (a stop sign and a pedestrian apart, pixel boxes)
    data/generated/signs/views.json                      (what each image shows: `read_views`)

What makes it transfer to real photos: the STOP lettering on varied sign faces; in every class textured
walls and floors drawn from a bank (facades, foliage, brick, asphalt, posters, red walls), coloured sky,
random lights, furniture and clutter, red distractor objects and other sign shapes (yield, no entry,
speed, ...; more of them in neg); partial occlusion by boxes; and camera effects (`PHOTO`: gamma, gain,
white balance, blur, noise, JPEG).

Every label is unambiguous: the person shows at least MIN_VISIBLE of its silhouette drawn alone (so a
wall, a piece of furniture or a sign in front of it counts, not only the occluder box), targets stand
inside the room (not behind a low wall), and the signs in the background are never red-faced look-alikes
(no entry, do not enter, ...): far off, a red disc or square on a post passes for a small stop sign, so
a look-alike is only shown close up, LOOKALIKE_MIN_PX wide or more, where its shape and lettering tell
it apart. The hardest cases are rebalanced: a sign close up stands in CLOSE_OTHER_SIGN of the scenes,
most in neg (so a sign close up does not by itself say stop_sign); SMALL_SIGN[0] of the stop signs are
20-40 px wide, the rest 45-140 px, turned up to SIGN_TURN from facing the camera; people stand
PERSON_DISTANCE from it. Each image is seeded by (seed, split, label, index), so the same seed gives the
same bytes; train and test scenes are disjoint. The folder is written to a temporary sibling and renamed
into place (atomic), and skipped when a manifest of the same seed, size and generator version is already
there (cached).

views.json records per image what the classifier is up against (`view_facts`): the target boxes, the
stop sign's width in pixels, whether another sign stands close up and whether it is a red-faced
look-alike, how much of the target the occluder box hides. It sits beside datasets/, so that datasets/ keeps
the original layout exactly.
"""

import json
import os
import zlib
from dataclasses import dataclass
from pathlib import Path

import cv2
import mujoco
import numpy as np
from tqdm.auto import tqdm

from hw2lib import safe_io
from hw2lib.datasets import people, signs
from hw2lib.datasets.workers import worker_pool
from hw2lib.photo import PhotoEffects, photograph
from hw2lib.sim.render import Camera
from hw2lib.sim.scenes import random_scene_spec, scene_world
from hw2lib.sim.textures import background_texture, png_bytes
from hw2lib.sim.turtlebot import CAMERA_OFFSET, CAMERA_SIZE
from hw2lib.sim.worlds import SIGN_RADIUS, sign_texture_map, stop_sign_face
from hw2lib.transfer.data import LABELS, dataset_dir

VERSION = 7  # of the generator, in the manifest: a set made by another version is rendered again
VIEWS_PER_SCENE = 4
IMAGE_SIZE = CAMERA_SIZE  # px, square: the robot camera's
SIGN_PX = (20, 150)  # sign width in pixels
MIN_VISIBLE = 0.7  # fraction of a target's pixels left after occlusion


@dataclass(frozen=True)
class Size:
    train: int  # images per class
    test: int
    both: int  # scenes with a stop sign and a pedestrian


SIZES = {"full": Size(400, 80, 24), "quick": Size(36, 12, 6)}
# Share of scenes with another sign close up, at a stop sign's scale: more of them in neg, so that a sign
# close up does not by itself say "stop_sign".
CLOSE_OTHER_SIGN = {"neg": 0.7, "pedestrian": 0.2, "stop_sign": 0.2, "both": 0.35}
RED_SIGN_SHARE = 0.3  # of the close-up other signs, the share of red-faced look-alikes (no entry, ...)
LOOKALIKE_MIN_PX = 70  # a red-faced other sign is only shown this wide or wider: smaller, it passes for a stop sign
TARGET_GROUP = 2  # geom group of the target sign and person (drawn alone for their unoccluded silhouettes)
ROOM_MARGIN = 0.3  # m, targets stay this far inside the room's walls
PERSON_DISTANCE = (1.2, 2.6)  # m from the camera: about 110 to 250 px tall


def default_size() -> str:
    """'quick' when HW2_QUICK=1 (tests, CI), else 'full'."""
    return "quick" if os.environ.get("HW2_QUICK", "") not in ("", "0") else "full"


def _seed(*parts) -> int:
    return zlib.crc32(json.dumps(parts).encode())


# ---------------------------------------------------------------- scenes
def person_parts(name: str, rng, group: int = 0):
    """An articulated figure (hw2lib.datasets.people, shared with Problem 3) named `name`, at the origin."""
    return people.person_parts(people.random_person(rng), (0.0, 0.0, 0.0), name, group=group)


@dataclass
class Scene:
    """A compiled scene and the handles the views move: robot, target(s), occluder."""

    world: object
    model: object
    data: object
    camera: object
    bodies: dict  # role -> body id
    geoms: dict  # role -> array of geom ids (for the visible-pixel masks)
    close_lookalike: bool = False  # the close-up other sign is red-faced (shown LOOKALIKE_MIN_PX wide or more)


def is_lookalike(name: str) -> bool:
    """Whether another sign has a red face (no entry, do not enter, ...): small, it passes for a stop sign."""
    return signs.OTHER_SIGNS[name][1] == signs.RED


def _face_materials(rng, label, n_other, close_other):
    """Sign faces: the stop sign's (stop_sign, both), `n_other` background signs that are never red-faced
    look-alikes (far off they would pass for a stop sign), and the close-up one, a look-alike at
    RED_SIGN_SHARE. Returns ({material: (shape, image)}, whether the close-up sign is a look-alike)."""
    faces = {}
    if label in ("stop_sign", "both"):
        faces["stopface"] = ("octagon", signs.stop_face(rng))
    names = list(signs.OTHER_SIGNS)
    lookalike = np.array([is_lookalike(n) for n in names])
    plain = [n for n, red in zip(names, lookalike, strict=True) if not red]
    for k in range(n_other):
        name = plain[rng.integers(len(plain))]
        faces[f"other{k}"] = (signs.OTHER_SIGNS[name][0], signs.other_face(name, rng))
    close_lookalike = False
    if close_other:
        p = np.where(lookalike, RED_SIGN_SHARE / lookalike.sum(), (1 - RED_SIGN_SHARE) / (~lookalike).sum())
        name = names[rng.choice(len(names), p=p)]
        faces[f"other{n_other}"] = (signs.OTHER_SIGNS[name][0], signs.other_face(name, rng))
        close_lookalike = is_lookalike(name)
    return faces, close_lookalike


def _scene_parts(rng, label, spec):
    """Extra MJCF (targets, other signs, occluder), sign faces and person assets of a scene of `label`."""
    # The same background population in every class: only the stop sign or the person tells them apart.
    n_other = int(rng.integers(1, 4))
    close_other = rng.random() < CLOSE_OTHER_SIGN[label]  # another sign close up, at a stop sign's scale
    faces, close_lookalike = _face_materials(rng, label, n_other, close_other)
    xml, person_assets = [], ("", {})
    if label in ("stop_sign", "both"):
        xml.append(signs.sign_body_xml("target_sign", "octagon", "stopface", group=TARGET_GROUP))
    if label in ("pedestrian", "both"):
        person = person_parts("target_person", rng, TARGET_GROUP)
        xml.append(person.body_xml)
        person_assets = (person.assets_xml, person.assets)
    if close_other:
        shape = faces[f"other{n_other}"][0]
        xml.append(signs.sign_body_xml("close_other", shape, f"other{n_other}"))
    w, d = spec.room[0] / 2 - 0.3, spec.room[1] / 2 - 0.3
    for k in range(n_other):
        angle, r = rng.uniform(-np.pi, np.pi), rng.uniform(0.7, 2.5)
        x, y = np.clip(r * np.cos(angle), -w, w), np.clip(r * np.sin(angle), -d, d)
        yaw = np.arctan2(y, x) - np.pi / 2 + rng.uniform(-0.6, 0.6)
        height = rng.uniform(0.12, 0.45)
        xml.append(signs.sign_body_xml(f"other{k}", faces[f"other{k}"][0], f"other{k}", (x, y, yaw), height))
    colour = " ".join(f"{v:.3f}" for v in rng.uniform(0.1, 0.9, 3))
    xml.append(f'<body name="occluder" pos="0 0 -5"><geom name="occluder_box" type="box" size="0.05 0.05 0.1" '
               f'rgba="{colour} 1" contype="0" conaffinity="0"/></body>')
    return "\n    ".join(xml), faces, person_assets, close_lookalike


def _sky(rng) -> str:
    """Skybox gradient colours: clear blue, hazy or overcast grey (MJCF rgb1 = zenith, rgb2 = horizon)."""
    kind = rng.integers(3)
    if kind == 0:
        top, horizon = rng.uniform([0.2, 0.4, 0.7], [0.5, 0.65, 0.95]), rng.uniform([0.6, 0.7, 0.8], [0.85, 0.9, 1.0])
    elif kind == 1:
        top = horizon = np.full(3, rng.uniform(0.55, 0.9))
        horizon = horizon + rng.uniform(0, 0.08)
    else:
        top, horizon = rng.uniform(0.4, 0.8, 3), rng.uniform(0.6, 0.95, 3)
    top, horizon = np.clip(top, 0, 1), np.clip(horizon, 0, 1)
    return 'rgb1="{:.3f} {:.3f} {:.3f}" rgb2="{:.3f} {:.3f} {:.3f}"'.format(*top, *horizon)


def build_scene(scene_seed: int, label: str, renderer: str | None = None) -> Scene:
    """Compile one scene of `label` (stop_sign | pedestrian | neg | both) with its background drawn from the bank."""
    rng = np.random.default_rng(scene_seed)
    spec = random_scene_spec(scene_seed, n_signs=(0, 0), n_distractors=(0, 3),
                             n_furniture=(2, 6), n_clutter=(3, 12), warn=False)
    spec.room = (*spec.room[:2], float(rng.uniform(0.5, 3.5)))  # low yard walls to building-high ones
    spec.extra_xml, faces, (person_xml, person_files), close_lookalike = _scene_parts(rng, label, spec)
    sign_xml, sign_files = signs.sign_assets(faces)
    spec.extra_assets_xml, spec.extra_assets = sign_xml + person_xml, sign_files | person_files
    world = scene_world(spec)
    red_wall = rng.random() < 0.15
    world.assets["wall.png"] = png_bytes(background_texture(rng, 256, red=red_wall))
    if rng.random() < 0.6:
        world.assets["floor.png"] = png_bytes(background_texture(rng, 512))
    world.xml = world.xml.replace('rgb1="0.45 0.55 0.7" rgb2="0.8 0.82 0.85"', _sky(rng))
    names = [n for n in ("target_sign", "close_other", *[f"other{k}" for k in range(8)]) if f'name="{n}"' in world.xml]
    world.texture_maps.update({f"{n}_board": sign_texture_map(SIGN_RADIUS, 0.0) for n in names})
    model = world.model()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    camera = Camera(model, "camera", IMAGE_SIZE, IMAGE_SIZE, backend=renderer, texture_maps=world.texture_maps,
                    shared_context=True)
    bodies = {n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n)
              for n in ("target_sign", "target_person", "occluder", "close_other")}
    bodies = {k: v for k, v in bodies.items() if v >= 0}
    geom_names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or "" for g in range(model.ngeom)]
    geoms = {"target_sign": np.array([g for g, n in enumerate(geom_names) if n == "target_sign_board"]),
             "target_person": np.array([g for g, n in enumerate(geom_names) if n.startswith("target_person")])}
    return Scene(world, model, data, camera, bodies, geoms, close_lookalike)


# ---------------------------------------------------------------- views
FOCAL = (IMAGE_SIZE / 2) / np.tan(np.radians(40.0))  # px, the TurtleBot camera (hfov 1.396 rad)
HALF_FOV = np.radians(40.0)
BOX_LABEL = {"target_sign": "stop_sign", "target_person": "pedestrian"}
CAMERA_X = CAMERA_OFFSET[0]  # m, the camera's x offset from base_footprint


def _quat(yaw):
    return [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]


def _put(scene, role, x, y, yaw=0.0, z=0.0):
    b = scene.bodies[role]
    scene.model.body_pos[b] = [x, y, z]
    scene.model.body_quat[b] = _quat(yaw)


def _park(scene):
    for role in scene.bodies:
        _put(scene, role, 0.0, 0.0, 0.0, -5.0)


def _facing(x, y, cam):
    """Yaw that turns a sign's face (normal R(yaw)(0, -1)) toward the camera at cam."""
    return np.arctan2(cam[1] - y, cam[0] - x) + np.pi / 2


def _sign_outline_px(scene, role="target_sign"):
    """Pixel polygon (8, 2) of the target sign's board and its depth, from the body pose (mesh re-framing aside)."""
    b = scene.bodies[role]
    world = scene.data.xpos[b] + stop_sign_face() @ scene.data.xmat[b].reshape(3, 3).T
    return scene.camera.world_to_pixel(scene.data, world)


def _mask_box(mask):
    """[xmin, ymin, xmax, ymax] (pixel edges) of a boolean mask, None when empty."""
    ys, xs = np.nonzero(mask)
    if not len(xs):
        return None
    return [int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1]


SMALL_SIGN = (0.05, 40)  # share of signs log-uniform in 22-40 px wide (the rest: 45-140 px)
SIGN_TURN = 0.6  # rad, a sign turns up to this far from facing the camera


def _sign_width(rng) -> float:
    """Sign width in pixels: SMALL_SIGN[0] of them log-uniform in 22-40 px, the rest log-uniform in 45-140 px
    (before turning and occlusion, which take some off)."""
    share, edge = SMALL_SIGN
    lo, hi = (SIGN_PX[0] + 2, edge) if rng.random() < share else (edge + 5, SIGN_PX[1] - 10)
    return _log_uniform(rng, lo, hi)


def _log_uniform(rng, lo: float, hi: float) -> float:
    return float(np.exp(rng.uniform(np.log(lo), np.log(hi))))


def room_reach(room, cam, angle: float) -> float:
    """Distance from the camera at `cam` along world direction `angle` to ROOM_MARGIN inside the walls of a
    room (x, y sizes, centred on the origin)."""
    direction = np.array([np.cos(angle), np.sin(angle)])
    half = np.array(room[:2]) / 2 - ROOM_MARGIN
    with np.errstate(divide="ignore"):
        reach = (half - np.sign(direction) * np.asarray(cam)) / np.abs(direction)
    return float(reach.min())


def _place_sign(scene, rng, cam, yaw, width_px, bearing, role="target_sign"):
    """A sign `width_px` wide at `bearing`, facing the camera give or take SIGN_TURN; None when it would stand
    outside the room."""
    d = FOCAL * 0.2 / width_px
    if d > room_reach(scene.world.info["spec"].room, cam, yaw + bearing):
        return None
    x, y = cam[0] + d * np.cos(yaw + bearing), cam[1] + d * np.sin(yaw + bearing)
    h = float(np.clip(0.2 + d * np.tan(rng.uniform(-0.35, 0.35)), 0.1, 0.5))
    _put(scene, role, x, y, _facing(x, y, cam) + rng.uniform(-SIGN_TURN, SIGN_TURN), h - 0.25)
    return d, 0.1, h


def _place_person(scene, rng, cam, yaw, distance, bearing):
    """The person at (bearing, a distance in the range `distance`, cut to stay in the room); None when the
    room is too small for it there."""
    reach = room_reach(scene.world.info["spec"].room, cam, yaw + bearing)
    if reach < distance[0]:
        return None
    d = rng.uniform(distance[0], min(distance[1], reach))
    x, y = cam[0] + d * np.cos(yaw + bearing), cam[1] + d * np.sin(yaw + bearing)
    _put(scene, "target_person", x, y, rng.uniform(-np.pi, np.pi))
    return d, 0.25, 0.9


def _place_occluder(scene, rng, cam, yaw, bearing, d, half, top):
    """A box between the camera and a target at (bearing, d) of half-width `half` m, offset to cover part of it."""
    t = rng.uniform(0.35, 0.75)
    alpha = half / d
    b = bearing + rng.choice([-1, 1]) * alpha * rng.uniform(0.5, 1.6)
    r = t * d
    x, y = cam[0] + r * np.cos(yaw + b), cam[1] + r * np.sin(yaw + b)
    hw = max(r * alpha * rng.uniform(0.5, 1.2), 0.01)
    hz = rng.uniform(0.3, 1.1) * top / 2
    g = scene.model.body_geomadr[scene.bodies["occluder"]]
    scene.model.geom_size[g] = [hw, rng.uniform(0.02, 0.08), hz]
    scene.model.geom_rbound[g] = np.linalg.norm(scene.model.geom_size[g])
    _put(scene, "occluder", x, y, yaw + b + np.pi / 2, hz)


def _visible(scene, seg, role):
    return np.isin(seg, scene.geoms[role]) if len(scene.geoms[role]) else np.zeros(seg.shape, bool)


def _sign_ok(scene, seg):
    """Whether the target sign shows 20-150 px wide with at least MIN_VISIBLE of its face visible."""
    uv, z = _sign_outline_px(scene)
    if (z <= 0).any():
        return False
    width = uv[:, 0].max() - uv[:, 0].min()
    if not SIGN_PX[0] <= width <= SIGN_PX[1]:
        return False
    full = np.zeros(seg.shape, np.uint8)
    cv2.fillPoly(full, [np.round(uv * 16).astype(np.int32)], 1, cv2.LINE_8, shift=4)
    return full.sum() > 0 and _visible(scene, seg, "target_sign").sum() >= MIN_VISIBLE * full.sum()


def _person_ok(scene, seg, seg_alone):
    """Whether the person shows at least 40 px tall and 400 px, with at least MIN_VISIBLE of its silhouette
    (drawn alone, so walls, furniture, signs and the occluder all count) left in view."""
    vis, alone = _visible(scene, seg, "target_person"), _visible(scene, seg_alone, "target_person")
    box = _mask_box(vis)
    return box is not None and vis.sum() >= 400 and box[3] - box[1] >= 40 and vis.sum() >= MIN_VISIBLE * alone.sum()


def _aim_at_something(scene, rng):
    """A robot yaw for a negative view: at a distractor or other sign half of the time, else anywhere."""
    spec = scene.world.info["spec"]
    spots = [(o.x, o.y) for o in spec.objects if o.role == "distractor"]
    spots += [tuple(scene.data.xpos[b][:2]) for b in range(scene.model.nbody)
              if (scene.model.body(b).name or "").startswith("other")]
    if spots and rng.random() < 0.6:
        x, y = spots[rng.integers(len(spots))]
        return float(np.arctan2(y, x) + rng.uniform(-0.5, 0.5))
    return float(rng.uniform(-np.pi, np.pi))


def _place_targets(scene, rng, label, cam, yaw) -> list | None:
    """Place the target sign and/or person and the close-up other sign for one view; the targets as
    (role, bearing, distance, half-width, top) for the occluder, None when one does not fit in the room."""
    targets = []
    side = rng.choice([-1, 1])
    if "target_sign" in scene.bodies:
        if label == "both":
            width, bearing = np.exp(rng.uniform(np.log(35), np.log(110))), side * rng.uniform(0.15, 0.5)
        else:
            width = _sign_width(rng)
            bearing = rng.uniform(-1, 1) * max(HALF_FOV - np.arctan(0.1 / (FOCAL * 0.2 / width)) - 0.05, 0.0)
        placed = _place_sign(scene, rng, cam, yaw, width, bearing)
        if placed is None:
            return None
        targets.append(("target_sign", bearing, *placed))
    if "target_person" in scene.bodies:
        if label == "both":
            distance, bearing = (1.5, 3.5), -side * rng.uniform(0.2, 0.5)
        else:
            distance, bearing = PERSON_DISTANCE, rng.uniform(-1, 1) * (HALF_FOV - 0.15)
        placed = _place_person(scene, rng, cam, yaw, distance, bearing)
        if placed is None:
            return None
        targets.append(("target_person", bearing, *placed))
    if "close_other" in scene.bodies:  # in view, on the side away from the target
        lo = LOOKALIKE_MIN_PX if scene.close_lookalike else None
        width = _log_uniform(rng, lo, SIGN_PX[1] - 10) if lo else _sign_width(rng)
        bearing = -side * rng.uniform(0.1, 0.6) if targets else rng.uniform(-0.6, 0.6)
        if _place_sign(scene, rng, cam, yaw, width, bearing, "close_other") is None:
            return None
    return targets


def _try_view(scene, rng, label):
    """One random placement of robot, target(s) and occluder; (image, `view_facts`) or None when it fails a check."""
    _park(scene)
    yaw = _aim_at_something(scene, rng) if label == "neg" else float(rng.uniform(-np.pi, np.pi))
    scene.data.qpos[:7] = [0, 0, 0.001, *_quat(yaw)]
    cam = (CAMERA_X * np.cos(yaw), CAMERA_X * np.sin(yaw))
    targets = _place_targets(scene, rng, label, cam, yaw)
    if targets is None:
        return None
    mujoco.mj_forward(scene.model, scene.data)
    seg_alone = scene.camera.segment(scene.data, groups=(TARGET_GROUP,)) if targets else None
    hidden_role, seg_open = None, None
    if targets and label != "both" and rng.random() < 0.25:
        hidden_role, bearing, d, half, top = targets[rng.integers(len(targets))]
        seg_open = scene.camera.segment(scene.data)  # before the box (no random draw: the images stay the same)
        _place_occluder(scene, rng, cam, yaw, bearing, d, half, top)
        mujoco.mj_forward(scene.model, scene.data)
    seg = scene.camera.segment(scene.data)
    if "target_sign" in scene.bodies and not _sign_ok(scene, seg):
        return None
    if "target_person" in scene.bodies and not _person_ok(scene, seg, seg_alone):
        return None
    boxes = {BOX_LABEL[role]: _mask_box(_visible(scene, seg, role)) for role in scene.geoms if role in scene.bodies}
    if label == "both":
        (a0, _, a1, _), (b0, _, b1, _) = boxes["stop_sign"], boxes["pedestrian"]
        if min(a1, b1) - max(a0, b0) > -10:  # boxes overlap horizontally or are nearly touching
            return None
    hidden = 0.0
    if hidden_role:
        before = _visible(scene, seg_open, hidden_role).sum()
        hidden = 1.0 - _visible(scene, seg, hidden_role).sum() / before if before else 0.0
    return scene.camera.render(scene.data), view_facts(scene, boxes, hidden)


def view_facts(scene, boxes: dict, occluder_hides: float) -> dict:
    """What a view shows (a views.json entry): the target boxes; the stop sign's width in pixels (its board's
    whole outline, turned, also where it runs out of the frame; None without a stop sign); another sign close
    up and whether it is a red-faced look-alike; the share of the target's visible pixels the occluder box
    hides (0 without one: a box placed beside the target often hides nothing)."""
    width = None
    if "target_sign" in scene.bodies:
        uv, _ = _sign_outline_px(scene)
        width = round(float(uv[:, 0].max() - uv[:, 0].min()), 1)
    close = "close_other" in scene.bodies
    return {"boxes": boxes, "sign_width_px": width, "close_other_sign": close,
            "close_lookalike": close and scene.close_lookalike, "occluder_hides": round(float(occluder_hides), 3)}


def render_view(scene, rng, label, tries: int = 40):
    """A view of `label` that passes the checks (size, visibility, apart), lights jittered; (image, facts)."""
    base = scene.model.light_diffuse.copy()
    try:
        for _ in range(tries):
            scene.model.light_diffuse[:] = base * rng.uniform(0.6, 1.4)
            result = _try_view(scene, rng, label)
            if result is not None:
                return result
    finally:
        scene.model.light_diffuse[:] = base
    return None


# Gamma, gain, white balance, blur, sensor noise; the JPEG quality is drawn here and used when the image is saved.
PHOTO = PhotoEffects(gamma=(0.7, 1.5), gain=(0.75, 1.25), blur_share=0.5, blur_sigma=(0.3, 1.2), noise=(0.0, 7.0),
                     noise_unit=255.0, jpeg_quality=(55, 96))


# ---------------------------------------------------------------- the dataset on disk
def _scene_images(task) -> list:
    """Worker: render the views of one scene; a list of (JPEG bytes, facts) in view order (failed views left out)."""
    label, scene_seed, n_views, renderer = task
    scene = build_scene(scene_seed, label, renderer)
    out = []
    try:
        for v in range(n_views):
            rng = np.random.default_rng(_seed(scene_seed, v))
            result = render_view(scene, rng, label, tries=80 if label == "both" else 40)
            if result is None:
                continue
            image, quality = photograph(result[0], rng, PHOTO)
            ok, jpg = cv2.imencode(".jpg", cv2.cvtColor(image, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, quality])
            out.append((jpg.tobytes(), result[1]))
    finally:
        scene.camera.close()
    return out


def _rendered(ordered_map, label, n, views, seed_of, renderer):
    """Yield (scene index, view index, JPEG, facts) until n images, scenes rendered in order (deterministic)."""
    written, s = 0, 0
    while written < n:
        batch = range(s, s + max(2, int(np.ceil((n - written) / views)) + 1))
        tasks = [(label, seed_of(k), views, renderer) for k in batch]
        for k, images in zip(batch, ordered_map(_scene_images, tasks), strict=True):
            for v, (jpg, facts) in enumerate(images):
                if written < n:
                    written += 1
                    yield k, v, jpg, facts
        s = batch.stop


def _render_class(root: Path, split: str, label: str, n: int, seed: int, renderer, bar, ordered_map,
                  views: dict) -> None:
    """n images of `label` into root/<split>/<label>/, VIEWS_PER_SCENE views per scene; their facts into views."""
    folder = root / split / label
    folder.mkdir(parents=True, exist_ok=True)
    seed_of = lambda k: _seed(seed, split, label, k)  # noqa: E731
    for k, v, jpg, facts in _rendered(ordered_map, label, n, VIEWS_PER_SCENE, seed_of, renderer):
        name = f"{label}_{k:04d}_nohash_{v}.jpg"  # one scene's views stay in one split
        (folder / name).write_bytes(jpg)
        views[f"{split}/{label}/{name}"] = {"label": label, "scene_seed": seed_of(k), **facts}
        bar.update(1)


def _render_both(root: Path, n: int, seed: int, renderer, bar, ordered_map, views: dict) -> None:
    """n scenes with a stop sign and a pedestrian apart: both/<k>.jpg and both/<k>.json (pixel boxes)."""
    folder = root / "both"
    folder.mkdir(parents=True, exist_ok=True)
    seed_of = lambda k: _seed(seed, "both", k)  # noqa: E731
    for written, (k, _, jpg, facts) in enumerate(_rendered(ordered_map, "both", n, 1, seed_of, renderer)):
        name = f"both_{written:03d}"
        (folder / f"{name}.jpg").write_bytes(jpg)
        views[f"both/{name}.jpg"] = {"label": "both", "scene_seed": seed_of(k), **facts}
        meta = {"image": f"{name}.jpg", "width": IMAGE_SIZE, "height": IMAGE_SIZE, "scene_seed": seed_of(k),
                "box_format": "[xmin, ymin, xmax, ymax] pixel edges of the visible pixels", "boxes": facts["boxes"]}
        (folder / f"{name}.json").write_text(json.dumps(meta, indent=1))
        bar.update(1)


VIEWS_FILE = "views.json"


def read_views(datasets_dir) -> dict:
    """{path under datasets/ ("test/stop_sign/<file>.jpg"): facts} of a rendered set (`view_facts`, plus its
    label and scene seed), read from the views.json beside datasets_dir."""
    path = Path(datasets_dir).parent / VIEWS_FILE
    if not path.exists():
        raise FileNotFoundError(f"{path}: no {VIEWS_FILE} (not a rendered sign set of version {VERSION}; "
                                f"render one with `hw2 data signs`)")
    return json.loads(path.read_text())["views"]


def write_signs(seed: int = 0, size: str | None = None, out: Path | None = None, force: bool = False,
                renderer: str | None = None, workers: int | None = None) -> dict:
    """Render the dataset (see the module docstring); cached by (seed, size, VERSION), written atomically.

    `workers` processes render scenes in parallel (default `workers.default_workers()`); the bytes do not
    depend on it.
    """
    size = size or default_size()
    if size not in SIZES:
        raise ValueError(f"dataset size {size!r}: expected one of {', '.join(SIZES)}")
    counts = SIZES[size]
    out = Path(out) if out else dataset_dir(size).parent
    manifest = {"version": VERSION, "seed": seed, "size": size, "train": counts.train, "test": counts.test,
                "both": counts.both, "labels": list(LABELS)}
    files = 3 * (counts.train + counts.test) + counts.both
    done = out / "manifest.json"
    if not force and done.exists() and json.loads(done.read_text()) == manifest and (out / VIEWS_FILE).exists():
        return {"files": files, "dir": str(out / "datasets"), "cached": True}
    with worker_pool(workers) as ordered_map, safe_io.atomic_dir(out, owned=("datasets", "manifest.json",
                                                                             VIEWS_FILE)) as tmp:
        root = tmp / "datasets"
        views = {}
        with tqdm(total=files, desc=f"signs ({size}, seed {seed})", unit="img") as bar:
            for split, n in (("train", counts.train), ("test", counts.test)):
                for label in LABELS:
                    _render_class(root, split, label, n, seed, renderer, bar, ordered_map, views)
            _render_both(root, counts.both, seed, renderer, bar, ordered_map, views)
        entries = ",\n".join(f"{json.dumps(k)}: {json.dumps(v)}" for k, v in views.items())  # a line per image
        (tmp / VIEWS_FILE).write_text('{"box_format": "[xmin, ymin, xmax, ymax] pixel edges of the visible pixels",\n'
                                      f'"views": {{\n{entries}\n}}}}\n')
        (tmp / "manifest.json").write_text(json.dumps(manifest, indent=1))
    return {"files": files, "dir": str(out / "datasets"), "cached": False}
