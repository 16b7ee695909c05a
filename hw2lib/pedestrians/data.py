"""Problem 3's pedestrian dataset: rendered in MuJoCo, or loaded from the original npz or an INRIA folder.

The original `pedestrian_dataset.npz` (INRIA crops) cannot be had, so `render_dataset(seed)` renders
one in the same format: people (`hw2lib.sim.people`) standing and walking in procedural street,
plaza and indoor scenes (`hw2lib.sim.streets`), cropped the INRIA way: a 128 x 64 window, person
upright and centred, 96 px tall (a 16 px margin above and below), from a view rendered at about
twice the window's resolution and reduced with area averaging. Negatives are windows of the same
scenes with the people hidden, a third of them aimed at things shaped like a person to a gradient
detector (poles, posts, table and chair legs, trunks, door frames, fences, bollards). Then every
window, positive or negative, gets the same photographic post-processing: +-10 % scale, a shift of a
few pixels and a rotation of a few degrees (in the crop), gamma, contrast and colour balance, blur,
sensor noise and JPEG compression.

Keys and shapes are the original's: train_pos, train_neg, eval_pos, eval_neg, test_pos, test_neg,
each (N, 128, 64, 3) uint8 RGB. The seed and generator version are stored in the zip comment of the
npz (so the file still has exactly the six arrays); `write_pedestrians` skips the work when the file
on disk was made by the same seed, version and size. Same seed, same arrays.

Loaders: `load_npz(path)` (any npz with the six keys; extra keys ignored) and
`load_inria_folder(folder)` (pos/ of 64 x 128 crops, or 96 x 160 crops whose 16 px border is cut
off; neg/ of person-free photos, from which `windows_per_photo` random windows at random scales are
taken); `inria_to_npz(folder, out)` writes such a folder as the npz, split by source photo.
"""

import json
import os
import re
import tempfile
import time
import zipfile
from pathlib import Path

import cv2
import numpy as np

WINDOW = (128, 64)  # rows, columns
PERSON_HEIGHT = 96  # px of a 128 px window (INRIA: 16 px margin above and below)
KEYS = ("train_pos", "train_neg", "eval_pos", "eval_neg", "test_pos", "test_neg")
SPLITS = ("train", "eval", "test")
SIZES = {"train": (2000, 4000), "eval": (400, 800), "test": (400, 800)}  # (positives, negatives)
VERSION = 2  # bump when the renderer or post-processing changes (invalidates caches)
POS_PER_SCENE, NEG_PER_SCENE = 12, 24
RENDER_SCALE = 1.5  # a window is rendered at 1.5 x its size (192 x 96 px), then reduced by area averaging
FRAME_MARGIN = 1.2  # frame height / window height (room for the crop's scale, shift and rotation)
FRAME = (int(WINDOW[0] * RENDER_SCALE * FRAME_MARGIN), int(WINDOW[1] * RENDER_SCALE * FRAME_MARGIN))  # 230 x 115
NEG_FRAME = (FRAME[0], FRAME[0])  # a negative view holds two windows side by side
QUICK_SCALE = 0.05  # HW2_QUICK=1: 5 % of the sizes (100 / 200 train windows)


class DatasetError(ValueError):
    """A pedestrian dataset file or folder that is not what it should be (the message names it)."""


def default_path() -> Path:
    from hw2lib.paths import GENERATED_DIR

    return GENERATED_DIR / "pedestrian_dataset.npz"


def real_dev_path() -> Path:
    """Where the real Penn-Fudan windows are looked for (next to the course data; never in the repository)."""
    from hw2lib.paths import SHARED_DATA

    return SHARED_DATA.parent / "pedestrians_real_dev" / "pennfudan_pedestrians.npz"


def sizes(n_scale: float = 1.0) -> dict:
    """Window counts per split, scaled (at least 2 of each)."""
    if not (np.isfinite(n_scale) and n_scale > 0):
        raise ValueError(f"n_scale {n_scale!r}: expected a positive number")
    return {s: tuple(max(2, int(round(n * n_scale))) for n in SIZES[s]) for s in SPLITS}


def env_scale() -> float:
    """1.0, or QUICK_SCALE when HW2_QUICK is set to something other than 0 (tests and CI)."""
    return QUICK_SCALE if os.environ.get("HW2_QUICK", "0") not in ("", "0") else 1.0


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


def postprocess(window: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Photographic variation of one uint8 window: gamma, contrast, colour balance, blur, noise, JPEG."""
    x = window.astype(np.float32) / 255
    x = x ** rng.uniform(0.6, 1.3)
    x = (x - 0.5) * rng.uniform(0.8, 1.4) + 0.5 + rng.uniform(-0.1, 0.1)
    x = x * rng.uniform(0.88, 1.12, 3).astype(np.float32)
    if rng.random() < 0.7:
        x = cv2.GaussianBlur(x, (0, 0), rng.uniform(0.3, 1.1))
    x = x + rng.normal(0, rng.uniform(0, 0.025), x.shape).astype(np.float32)
    out = np.clip(x * 255 + 0.5, 0, 255).astype(np.uint8)
    if rng.random() < 0.8:
        ok, buf = cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, int(rng.integers(35, 96))])
        out = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)
    return out


# --- rendering -------------------------------------------------------------------------------------------

def _jitter(rng):
    """Scale, shift (fractions of the window height) and rotation (rad) of a crop."""
    return rng.uniform(0.9, 1.1), rng.uniform(-0.02, 0.02, 2), rng.uniform(-0.05, 0.05)


def _eye_ok(scene, eye, margin=0.3):
    return all(np.hypot(eye[0] - x, eye[1] - y) > r + margin for x, y, r in scene.footprints) and \
        np.hypot(*eye[:2]) < scene.open_radius + 6


def _visible(model, data, eye, points, target_geoms, need: int) -> bool:
    """Whether at least `need` of the points are seen from `eye` on the target's own geoms."""
    import mujoco

    hits = 0
    geomid = np.zeros(1, np.int32)
    for p in points:
        vec = np.asarray(p, float) - eye
        mujoco.mj_ray(model, data, eye, vec, None, 1, -1, geomid)
        hits += int(geomid[0] in target_geoms)
    return hits >= need


def _positive(scene, model, data, cam, parts, rng):
    """One window of person `parts` from a random viewpoint that sees it, or None."""
    from hw2lib.sim import people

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
    import mujoco

    from hw2lib.sim import streets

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
                pos.append(postprocess(window, rng))
        for _ in range(n_neg):
            if len(neg) >= n_neg:
                break
            neg += [postprocess(window, rng) for window in _negatives(scene, data, cam, rng)]
        neg = neg[:n_neg]
    finally:
        cam.close()
    return pos, neg


_BANKS: dict = {}


def _bank(bank_seed: int):
    """The texture bank of a split (one per process: drawing one takes about a second)."""
    from hw2lib.sim import streets

    if bank_seed not in _BANKS:
        _BANKS.clear()
        _BANKS[bank_seed] = streets.TextureBank(bank_seed)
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


def default_workers() -> int:
    """Rendering processes: HW2_WORKERS, else 2 when the machine has 2 or more cores."""
    value = os.environ.get("HW2_WORKERS", "")
    if value:
        if not value.isdigit() or int(value) < 1:
            raise ValueError(f"HW2_WORKERS={value!r}: expected a positive integer")
        return int(value)
    return min(2, os.cpu_count() or 1)


def render_split(seed: int, split: str, n_pos: int, n_neg: int, progress=None, pool=None):
    """(pos, neg) uint8 arrays of one split, from scenes seeded by (seed, split, k).

    The scenes are planned up front (and topped up in order when views fail), so the arrays do not
    depend on how many processes render them.
    """
    pos, neg = [], []
    jobs, next_scene = _plan(seed, split, n_pos, n_neg), 0
    while jobs:
        next_scene += len(jobs)
        results = pool.imap(_scene_job, jobs) if pool is not None else map(_scene_job, jobs)
        for p, n in results:
            pos += p
            neg += n
            if progress is not None:
                progress.update(len(p) + len(n))
        if next_scene > 10 * (n_pos + n_neg) + 10:
            raise RuntimeError(f"pedestrians: split {split} could not be filled after {next_scene} scenes")
        jobs = _plan(seed, split, max(0, n_pos - len(pos)), max(0, n_neg - len(neg)), next_scene) \
            if len(pos) < n_pos or len(neg) < n_neg else []
    return np.stack(pos[:n_pos]), np.stack(neg[:n_neg])


def render_dataset(seed: int = 0, n_scale: float = 1.0, show_progress: bool = True,
                   workers: int | None = None) -> dict:
    """The six arrays of the rendered pedestrian set for `seed` (same seed, same arrays, any `workers`)."""
    import multiprocessing

    from tqdm.auto import tqdm

    counts = sizes(n_scale)
    workers = default_workers() if workers is None else workers
    total = sum(p + n for p, n in counts.values())
    arrays = {}
    pool = multiprocessing.get_context("spawn").Pool(workers) if workers > 1 else None
    try:
        with tqdm(total=total, desc=f"rendering pedestrians (seed {seed})", unit="window",
                  disable=not show_progress) as bar:
            for split in SPLITS:
                arrays[f"{split}_pos"], arrays[f"{split}_neg"] = render_split(seed, split, *counts[split], bar, pool)
    finally:
        if pool is not None:
            pool.close()
            pool.join()
    return arrays


# --- files -------------------------------------------------------------------------------------------

def _meta(seed, n_scale) -> dict:
    return {"generator": "hw2lib.pedestrians.data", "version": VERSION, "seed": int(seed), "n_scale": float(n_scale)}


def read_meta(path) -> dict | None:
    """The generator's record (seed, version, n_scale) in an npz's zip comment, or None."""
    try:
        with zipfile.ZipFile(path) as z:
            return json.loads(z.comment.decode() or "null")
    except (OSError, zipfile.BadZipFile, ValueError):
        return None


def save_npz(arrays: dict, path, meta: dict | None = None) -> Path:
    """Write the six arrays to `path` atomically (a temp file in the same folder, then os.replace)."""
    path = Path(path)
    check_arrays(arrays, str(path))
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez_compressed(f, **{k: arrays[k] for k in KEYS})
        if meta is not None:
            with zipfile.ZipFile(tmp, "a") as z:
                z.comment = json.dumps(meta).encode()
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def check_arrays(arrays: dict, where: str) -> None:
    """DatasetError naming `where` and the key when a key is missing or not (N, 128, 64, 3) uint8."""
    missing = [k for k in KEYS if k not in arrays]
    if missing:
        raise DatasetError(f"{where}: missing key(s) {', '.join(missing)} (expected {', '.join(KEYS)})")
    for k in KEYS:
        a = arrays[k]
        if a.ndim != 4 or a.shape[1:] != (*WINDOW, 3):
            raise DatasetError(f"{where}: {k} has shape {a.shape}, expected (N, {WINDOW[0]}, {WINDOW[1]}, 3)")
        if a.dtype != np.uint8:
            raise DatasetError(f"{where}: {k} has dtype {a.dtype}, expected uint8")
        if len(a) == 0:
            raise DatasetError(f"{where}: {k} is empty")


def load_npz(path) -> dict:
    """The six arrays of a pedestrian_dataset.npz (extra keys ignored), checked."""
    path = Path(path)
    if not path.is_file():
        raise DatasetError(f"{path}: no such file")
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in KEYS if k in z.files}
    except (OSError, ValueError, zipfile.BadZipFile) as err:
        raise DatasetError(f"{path}: not a readable npz ({err})") from None
    check_arrays(arrays, str(path))
    return arrays


def write_pedestrians(seed: int = 0, out=None, n_scale: float | None = None, from_inria=None,
                      show_progress: bool = True, workers: int | None = None) -> dict:
    """`hw2 data pedestrians`: render (or convert an INRIA folder) to the npz; skip when up to date."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed {seed!r}: expected a non-negative integer")
    n_scale = env_scale() if n_scale is None else n_scale
    counts = sizes(n_scale)
    workers = default_workers() if workers is None else workers
    if workers < 1:
        raise ValueError(f"workers {workers!r}: expected at least 1")
    path = Path(out) if out is not None else default_path()
    if from_inria is not None:
        return inria_to_npz(from_inria, path, seed=seed)
    meta = _meta(seed, n_scale)
    if path.is_file() and read_meta(path) == meta:
        return {"files": 0, "dir": str(path.parent), "path": str(path), "cached": True, "seed": seed,
                "sizes": counts}
    start = time.perf_counter()
    arrays = render_dataset(seed, n_scale, show_progress, workers)
    save_npz(arrays, path, meta)
    return {"files": 1, "dir": str(path.parent), "path": str(path), "cached": False, "seed": seed,
            "sizes": counts, "render_seconds": round(time.perf_counter() - start, 1)}


# --- INRIA-style folders ---------------------------------------------------------------------------

IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg", ".bmp", ".ppm", ".pgm", ".tif", ".tiff"}


def _images(folder: Path) -> list[Path]:
    if not folder.is_dir():
        raise DatasetError(f"{folder}: no such folder (an INRIA-style folder has pos/ and neg/)")
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    if not files:
        raise DatasetError(f"{folder}: no images ({', '.join(sorted(IMAGE_SUFFIXES))})")
    return files


def _read_rgb(path: Path) -> np.ndarray:
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise DatasetError(f"{path}: not a readable image")
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


def source_photo(path) -> str:
    """An INRIA crop's source photo: its name without the trailing letter (crop001001a -> crop001001)."""
    stem = Path(path).stem
    return re.sub(r"(?<=\d)[a-zA-Z]$", "", stem)


def read_positive(path: Path) -> np.ndarray:
    """A 128 x 64 positive from a 64 x 128 crop, or a 96 x 160 one with its 16 px border cut off."""
    image = _read_rgb(path)
    if image.shape[:2] == WINDOW:
        return image
    if image.shape[:2] == (WINDOW[0] + 32, WINDOW[1] + 32):
        return image[16:-16, 16:-16].copy()
    raise DatasetError(f"{path}: positive crop is {image.shape[1]}x{image.shape[0]} px, expected 64x128 "
                       f"(or 96x160 with a 16 px border)")


def negative_windows(image: np.ndarray, rng, n: int, where: str = "image") -> np.ndarray:
    """`n` random 128 x 64 windows of a person-free photo, heights uniform in [128, min(H, 2 W)] px."""
    H, W = image.shape[:2]
    top = min(H, 2 * W)
    if top < WINDOW[0] or W < WINDOW[1]:
        raise DatasetError(f"{where}: {W}x{H} px is smaller than a {WINDOW[1]}x{WINDOW[0]} window")
    out = []
    for _ in range(n):
        h = int(rng.integers(WINDOW[0], top + 1))
        w = h // 2
        y, x = int(rng.integers(0, H - h + 1)), int(rng.integers(0, W - w + 1))
        out.append(cv2.resize(image[y:y + h, x:x + w], (WINDOW[1], WINDOW[0]), interpolation=cv2.INTER_AREA))
    return np.stack(out)


def load_inria_folder(folder, seed: int = 0, windows_per_photo: int = 10) -> dict:
    """Positives, negatives and their source photos of an INRIA-style folder (pos/, neg/).

    Returns {"pos": (N, 128, 64, 3), "pos_source": (N,), "neg": (M, 128, 64, 3), "neg_source": (M,)}
    with windows_per_photo (>= 10) seeded random windows per negative photo.
    """
    folder = Path(folder)
    if windows_per_photo < 10:
        raise ValueError(f"windows_per_photo {windows_per_photo}: at least 10 per photo")
    if not folder.is_dir():
        raise DatasetError(f"{folder}: no such folder")
    pos_files, neg_files = _images(folder / "pos"), _images(folder / "neg")
    rng = np.random.default_rng(seed)
    pos = np.stack([read_positive(p) for p in pos_files])
    neg = [negative_windows(_read_rgb(p), rng, windows_per_photo, str(p)) for p in neg_files]
    return {"pos": pos, "pos_source": np.array([source_photo(p) for p in pos_files]),
            "neg": np.concatenate(neg), "neg_source": np.repeat([p.stem for p in neg_files], windows_per_photo)}


def split_by_source(sources: np.ndarray, fractions, rng) -> list[np.ndarray]:
    """Index arrays per split such that no source photo is in two splits; photo counts follow `fractions`."""
    photos = np.unique(sources)
    order = rng.permutation(len(photos))
    bounds = np.round(np.cumsum(fractions) / np.sum(fractions) * len(photos)).astype(int)
    groups = np.split(photos[order], bounds[:-1])
    return [np.flatnonzero(np.isin(sources, g)) for g in groups]


def inria_arrays(folder, seed: int = 0, windows_per_photo: int = 10) -> dict:
    """The six arrays of an INRIA-style folder, split by source photo in the rendered set's proportions."""
    raw = load_inria_folder(folder, seed, windows_per_photo)
    rng = np.random.default_rng(seed)
    arrays = {}
    for kind, col in (("pos", 0), ("neg", 1)):
        fractions = [SIZES[s][col] for s in SPLITS]
        if len(np.unique(raw[f"{kind}_source"])) < 3:
            raise DatasetError(f"{folder}: {kind}/ needs images from at least 3 source photos to split 3 ways")
        for split, idx in zip(SPLITS, split_by_source(raw[f"{kind}_source"], fractions, rng), strict=True):
            arrays[f"{split}_{kind}"] = raw[kind][idx]
    check_arrays(arrays, str(folder))
    return arrays


def inria_to_npz(folder, out, seed: int = 0, windows_per_photo: int = 10) -> dict:
    """`hw2 data pedestrians --from-inria DIR --out NPZ`."""
    arrays = inria_arrays(folder, seed, windows_per_photo)
    path = save_npz(arrays, out, {"generator": "inria", "folder": str(folder), "seed": int(seed)})
    return {"files": 1, "dir": str(path.parent), "path": str(path), "seed": seed,
            "sizes": {s: (len(arrays[f"{s}_pos"]), len(arrays[f"{s}_neg"])) for s in SPLITS}}

