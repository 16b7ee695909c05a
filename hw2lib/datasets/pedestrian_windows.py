"""Rendered INRIA-style pedestrian windows (Problem 3's dataset) from the street scenes.

People (`hw2lib.datasets.people`) standing and walking in procedural street, plaza and indoor scenes
(`hw2lib.datasets.streets`), cropped the INRIA way: a 128 x 64 window, person upright and centred, 96 px
tall (a 16 px margin above and below), from a view rendered at 1.5 x the window's resolution and
reduced by area averaging. Negatives are windows of the same scenes with the people hidden, framed
like a person's: a third aimed at things shaped like a person to a gradient detector (poles, posts,
table and chair legs, trunks, door frames, fences, bollards, bicycles), half at empty spots where a
person could stand, the rest anywhere at any scale. Every window, positive or negative, gets the same
photographic post-processing: +-10 % scale, a shift of a few pixels and a rotation of a few degrees
(in the crop), gamma, contrast and colour balance, blur, sensor noise and JPEG compression.

`render_dataset(seed, counts)` returns {"train_pos": (N, 128, 64, 3) uint8, ...} for the counts
{split: (n_pos, n_neg)}; scenes are planned up front and seeded by (seed, split, k), so the same
seed gives the same arrays on any number of worker processes. The file format, cache and loaders
are `hw2lib.pedestrians.data`'s (`hw2 data pedestrians` joins the two).
"""


import cv2
import mujoco
import numpy as np
from tqdm.auto import tqdm

from hw2lib.datasets import people, streets
from hw2lib.datasets.workers import worker_pool
from hw2lib.pedestrians.data import SPLITS, WINDOW
from hw2lib.photo import PhotoEffects, photograph
from hw2lib.sim import textures

PERSON_HEIGHT = 96  # px of a 128 px window (INRIA: 16 px margin above and below)
VERSION = 2  # bump when the renderer or post-processing changes (invalidates the dataset caches)
POS_PER_SCENE, NEG_PER_SCENE = 12, 24
RENDER_SCALE = 1.5  # a window is rendered at 1.5 x its size (192 x 96 px), then reduced by area averaging
FRAME_MARGIN = 1.2  # frame height / window height (room for the crop's scale, shift and rotation)
FRAME = (int(WINDOW[0] * RENDER_SCALE * FRAME_MARGIN), int(WINDOW[1] * RENDER_SCALE * FRAME_MARGIN))  # 230 x 115
NEG_FRAME = (FRAME[0], FRAME[0])  # a negative view holds two windows side by side


# --- cropping and post-processing ----------------------------------------------------------------------

def crop_window(image: np.ndarray, centre_uv, height_px: float, angle: float = 0.0, out=WINDOW) -> np.ndarray:
    """An out[0] x out[1] window of `image` (aspect 2:1) centred at (u, v), `height_px` tall, rotated by `angle`.

    Sampled at twice the output resolution (bilinear, edge replication past the border) and then
    reduced by area averaging, as a photo's crop is resized.
    """
    rows, cols = 2 * out[0], 2 * out[1]
    s = height_px / rows
    c, si = np.cos(angle) * s, np.sin(angle) * s
    # output (x, y) -> input: centre + R(angle) S (x - cols/2, y - rows/2)
    M = np.array([[c, -si, 0.0], [si, c, 0.0]])
    M[:, 2] = np.asarray(centre_uv, float) - M[:, :2] @ [(cols - 1) / 2, (rows - 1) / 2]
    big = cv2.warpAffine(image, M, (cols, rows), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                         borderMode=cv2.BORDER_REPLICATE)
    return cv2.resize(big, (out[1], out[0]), interpolation=cv2.INTER_AREA)


# Gamma, contrast and brightness, colour balance, blur, sensor noise and JPEG compression (in 80 % of the windows).
PHOTO = PhotoEffects(gamma=(0.6, 1.3), contrast=(0.8, 1.4), offset=(-0.1, 0.1), balance_float32=True,
                     blur_share=0.7, blur_sigma=(0.3, 1.1), noise=(0.0, 0.025), noise_unit=1.0,
                     round_half_up=True, jpeg_share=0.8, jpeg_quality=(35, 96))


# --- rendering -------------------------------------------------------------------------------------------

def _jitter(rng):
    """Scale, shift (fractions of the window height) and rotation (rad) of a crop."""
    return rng.uniform(0.9, 1.1), rng.uniform(-0.02, 0.02, 2), rng.uniform(-0.05, 0.05)


def _eye_ok(scene, eye, margin=0.3):
    return all(np.hypot(eye[0] - x, eye[1] - y) > r + margin for x, y, r in scene.footprints) and \
        np.hypot(*eye[:2]) < scene.open_radius + 6


def _visible(model, data, eye, points, target_geoms, need: int) -> bool:
    """Whether at least `need` of the points are seen from `eye` on the target's own geoms."""
    hits = 0
    geomid = np.zeros(1, np.int32)
    for p in points:
        vec = np.asarray(p, float) - eye
        mujoco.mj_ray(model, data, eye, vec, None, 1, -1, geomid)
        hits += int(geomid[0] in target_geoms)
    return hits >= need


def _positive(scene, model, data, cam, parts, rng):
    """One window of person `parts` from a random viewpoint that sees it, or None."""
    px, py, _ = parts.pose
    H = parts.height
    geoms = set(people.person_geom_ids(model, parts.name).tolist())
    for _ in range(6):
        d, bearing = rng.uniform(2.5, 11.0), rng.uniform(-np.pi, np.pi)
        eye = np.array([px + d * np.cos(bearing), py + d * np.sin(bearing), rng.uniform(0.9, 2.1)])
        if not _eye_ok(scene, eye):
            continue
        body = [(px, py, f * H) for f in (0.92, 0.7, 0.5, 0.25)]  # head, chest, hips, knees: 3 of 4 in sight
        if not _visible(model, data, eye, body, geoms, need=3):
            continue
        fov = 2 * np.arctan(np.tan(np.arctan(H * WINDOW[0] / PERSON_HEIGHT / 2 / d)) * FRAME_MARGIN)
        cam.resize(FRAME[1], FRAME[0])
        cam.look_at(data, eye, (px, py, H * rng.uniform(0.45, 0.55)), fov)
        uv, z = cam.project(people.person_points(model, data, parts.name))
        if (z <= 0).any():
            continue
        (umin, vmin), (umax, vmax) = uv.min(axis=0), uv.max(axis=0)
        scale, shift, angle = _jitter(rng)
        h = (vmax - vmin) * WINDOW[0] / PERSON_HEIGHT * scale
        centre = np.array([(umin + umax) / 2, (vmin + vmax) / 2]) + shift * h
        return crop_window(cam.render(data, with_people=True), centre, h, angle)
    return None


def _negatives(scene, data, cam, rng):
    """Two person-free windows (the left and right half of one view), framed like a person's: a third
    aimed at a person-like object (pole, post, leg, trunk, door frame), half at an empty spot where a
    person could stand, the rest anywhere at any scale."""
    for _ in range(6):
        u = rng.random()
        if scene.hard_targets and u < 0.35:
            x, y, zb, zt = scene.hard_targets[rng.integers(len(scene.hard_targets))]
            target = np.array([x, y, np.clip(rng.uniform(zb, zt), 0.5, 1.4)])
            metres = rng.uniform(1.7, 2.8)
        elif u < 0.8:
            r, a = rng.uniform(0, scene.open_radius), rng.uniform(-np.pi, np.pi)
            target = np.array([r * np.cos(a), r * np.sin(a), rng.uniform(0.7, 1.1)])
            metres = rng.uniform(1.5, 2.8)
        else:
            target = None
            metres = rng.uniform(1.5, 6.0)
        if target is not None:
            d, bearing = rng.uniform(2.5, 11.0), rng.uniform(-np.pi, np.pi)
            eye = target + [d * np.cos(bearing), d * np.sin(bearing), 0.0]
            eye[2] = rng.uniform(0.9, 2.1)
        else:
            r, a = rng.uniform(0, scene.open_radius), rng.uniform(-np.pi, np.pi)
            eye = np.array([r * np.cos(a), r * np.sin(a), rng.uniform(0.9, 2.1)])
            yaw, d = rng.uniform(-np.pi, np.pi), rng.uniform(2.5, 25.0)
            target = eye + [d * np.cos(yaw), d * np.sin(yaw), 0.0]
            target[2] = rng.uniform(0.2, 3.0)
        if not _eye_ok(scene, eye):
            continue
        d = np.linalg.norm(target - eye)
        fov = 2 * np.arctan(metres / 2 / d * FRAME_MARGIN)
        cam.resize(NEG_FRAME[1], NEG_FRAME[0])
        cam.look_at(data, eye, target, min(fov, np.radians(120)))
        # Turn so that the target sits at the centre of the left window, then cut the left and right halves.
        side = cam.R[:, 0] * (NEG_FRAME[1] / 4) / cam.f * d
        cam.look_at(data, eye, target + side, min(fov, np.radians(120)))
        u_target = cam.project(target)[0][0, 0]
        image = cam.render(data, with_people=False)
        windows = []
        for u in (u_target, u_target + NEG_FRAME[1] / 2):
            scale, shift, angle = _jitter(rng)
            h = NEG_FRAME[0] / FRAME_MARGIN * scale
            centre = np.array([u - 0.5, (NEG_FRAME[0] - 1) / 2]) + shift * h
            windows.append(crop_window(image, centre, h, angle))
        return windows
    return []


def render_scene_windows(scene_seed, bank, n_pos: int, n_neg: int):
    """Positive and negative windows (lists of uint8 arrays, post-processed) of one seeded scene."""
    rng = np.random.default_rng(scene_seed)
    scene = streets.random_street(rng, bank, n_people=int(rng.integers(max(1, min(n_pos, 4)), 9)) if n_pos else 0)
    model = scene.model()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    cam = streets.ViewCamera(model, NEG_FRAME[1], NEG_FRAME[0])
    pos, neg = [], []
    try:
        for k in range(3 * n_pos):
            if len(pos) == n_pos or not scene.people:
                break
            window = _positive(scene, model, data, cam, scene.people[k % len(scene.people)], rng)
            if window is not None:
                pos.append(photograph(window, rng, PHOTO)[0])
        for _ in range(n_neg):
            if len(neg) >= n_neg:
                break
            neg += [photograph(window, rng, PHOTO)[0] for window in _negatives(scene, data, cam, rng)]
        neg = neg[:n_neg]
    finally:
        cam.close()
    return pos, neg


_BANKS: dict = {}


def _bank(bank_seed: int):
    """The texture bank of a split (one per process: drawing one takes about a second)."""
    if bank_seed not in _BANKS:
        _BANKS.clear()
        _BANKS[bank_seed] = textures.TextureBank(bank_seed)
    return _BANKS[bank_seed]


def _scene_job(job):
    """Worker entry: (scene seed, bank seed, n_pos, n_neg) -> (pos, neg) lists of one scene."""
    scene_seed, bank_seed, n_pos, n_neg = job
    return render_scene_windows(scene_seed, _bank(bank_seed), n_pos, n_neg)


def _plan(seed, split, n_pos, n_neg, first=0):
    """Scene jobs for n_pos / n_neg windows (POS_PER_SCENE, NEG_PER_SCENE each), scene k seeded by (seed, split, k)."""
    n_scenes = max(-(-n_pos // POS_PER_SCENE), -(-n_neg // NEG_PER_SCENE), 1)
    bank_seed = seed * 3 + SPLITS.index(split)
    return [([seed, SPLITS.index(split), first + k], bank_seed, min(POS_PER_SCENE, max(0, n_pos - k * POS_PER_SCENE)),
             min(NEG_PER_SCENE, max(0, n_neg - k * NEG_PER_SCENE))) for k in range(n_scenes)]


def render_split(seed: int, split: str, n_pos: int, n_neg: int, progress=None, ordered_map=map):
    """(pos, neg) uint8 arrays of one split, from scenes seeded by (seed, split, k).

    The scenes are planned up front (and topped up in order when views fail), so the arrays do not
    depend on how many processes render them.
    """
    pos, neg = [], []
    jobs, next_scene = _plan(seed, split, n_pos, n_neg), 0
    while jobs:
        next_scene += len(jobs)
        for p, n in ordered_map(_scene_job, jobs):
            pos += p
            neg += n
            if progress is not None:
                progress.update(len(p) + len(n))
        if next_scene > 10 * (n_pos + n_neg) + 10:
            raise RuntimeError(f"pedestrians: split {split} could not be filled after {next_scene} scenes")
        jobs = _plan(seed, split, max(0, n_pos - len(pos)), max(0, n_neg - len(neg)), next_scene) \
            if len(pos) < n_pos or len(neg) < n_neg else []
    return np.stack(pos[:n_pos]), np.stack(neg[:n_neg])


def render_dataset(seed: int, counts: dict, show_progress: bool = True, workers: int | None = None) -> dict:
    """The arrays (train_pos, ..., test_neg) of the splits in counts {split: (n_pos, n_neg)}; same seed, same arrays
    for any number of `workers` (rendering processes, default `workers.default_workers()`)."""
    total = sum(p + n for p, n in counts.values())
    arrays = {}
    with worker_pool(workers) as ordered_map, tqdm(total=total, desc=f"rendering pedestrians (seed {seed})",
                                                   unit="window", disable=not show_progress) as bar:
        for split in [s for s in SPLITS if s in counts]:  # (a subset of the splits, in their order)
            arrays[f"{split}_pos"], arrays[f"{split}_neg"] = render_split(seed, split, *counts[split], bar,
                                                                          ordered_map)
    return arrays
