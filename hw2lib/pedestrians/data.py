"""Problem 3's pedestrian dataset file: the original npz format, its cache, and the loaders.

Keys and shapes are the original's: train_pos, train_neg, eval_pos, eval_neg, test_pos, test_neg,
each (N, 128, 64, 3) uint8 RGB. The original file (INRIA crops) cannot be had, so the workbook renders
one (`hw2lib.datasets.pedestrian_windows`; `hw2 data pedestrians` joins renderer and writer, as this
package does not import the simulator). The seed and renderer version are stored in the npz's zip
comment (so the file still has exactly the six arrays); `write_pedestrians` skips the work when the
file on disk was made by the same seed, version and size, and writes atomically. Beside it,
`pedestrian_dataset_selection.npz` holds the eval split of render seed + 1 (eval_pos, eval_neg): the
split on which `hw2 svm` chooses lambda and the decision threshold of a rendered-trained SVM, so that
no choice is made on the scenes of the training seed or on the test windows.

Loaders: `load_npz(path)` (any npz with the six keys; extra keys ignored) and
`load_inria_folder(folder)` (pos/ of 64 x 128 crops, or 96 x 160 crops whose 16 px border is cut
off; neg/ of person-free photos, from which `windows_per_photo` random windows at random scales are
taken); `inria_to_npz(folder, out)` writes such a folder as the npz, split by source photo in the
rendered set's train / eval / test proportions.
"""

import json
import os
import re
import time
import zipfile
import zlib
from pathlib import Path

import cv2
import numpy as np

from hw2lib import safe_io

WINDOW = (128, 64)  # rows, columns
KEYS = ("train_pos", "train_neg", "eval_pos", "eval_neg", "test_pos", "test_neg")
SPLITS = ("train", "eval", "test")
SIZES = {"train": (2000, 4000), "eval": (400, 800), "test": (400, 800)}  # (positives, negatives)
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


# --- files -------------------------------------------------------------------------------------------

def _meta(seed, n_scale, version) -> dict:
    return {"generator": "hw2lib.datasets.pedestrian_windows", "version": version, "seed": int(seed),
            "n_scale": float(n_scale)}


def read_meta(path) -> dict | None:
    """The generator's record (seed, version, n_scale) in an npz's zip comment, or None."""
    try:
        with zipfile.ZipFile(path) as z:
            return json.loads(z.comment.decode() or "null")
    except (OSError, zipfile.BadZipFile, ValueError):
        return None


def save_npz(arrays: dict, path, meta: dict | None = None) -> Path:
    """Write the six arrays to `path` atomically (`hw2lib.safe_io.atomic_path`)."""
    path = Path(path)
    check_arrays(arrays, str(path))
    path.parent.mkdir(parents=True, exist_ok=True)
    with safe_io.atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            np.savez_compressed(f, **{k: arrays[k] for k in KEYS})
        if meta is not None:
            with zipfile.ZipFile(tmp, "a") as z:
                z.comment = json.dumps(meta).encode()
    return path


def check_arrays(arrays: dict, where: str, keys=KEYS) -> None:
    """DatasetError naming `where` and the key when a key is missing or not (N, 128, 64, 3) uint8."""
    missing = [k for k in keys if k not in arrays]
    if missing:
        raise DatasetError(f"{where}: missing key(s) {', '.join(missing)} (expected {', '.join(keys)})")
    for k in keys:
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
        if path.stat().st_size == 0:
            raise DatasetError(f"{path}: not a readable npz (an empty file, 0 bytes)")
        if not zipfile.is_zipfile(path):
            raise DatasetError(f"{path}: not a readable npz (not a zip of .npy arrays, as numpy.savez writes)")
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in KEYS if k in z.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error) as err:  # truncated, corrupt, unreadable
        if isinstance(err, DatasetError):
            raise
        first = str(err).splitlines()[0][:120] if str(err) else ""
        raise DatasetError(f"{path}: not a readable npz ({type(err).__name__}: {first})") from None
    check_arrays(arrays, str(path))
    return arrays


def write_pedestrians(seed: int = 0, out=None, n_scale: float | None = None, from_inria=None, render=None,
                      version=None, **render_options) -> dict:
    """`hw2 data pedestrians`: the npz at `out` (default `default_path()`), skipped when up to date.

    Rendered by `render(seed, counts, **render_options)` (`hw2lib.datasets.pedestrian_windows.render_dataset`,
    whose VERSION goes in `version`) at sizes(n_scale) (default: `env_scale()`), or converted from the
    INRIA-style folder `from_inria`. Every argument is checked before anything is written.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed {seed!r}: expected a non-negative integer")
    n_scale = env_scale() if n_scale is None else n_scale
    counts = sizes(n_scale)
    path = Path(out) if out is not None else default_path()
    if path.is_dir():
        raise ValueError(f"{path}: is a folder; --out names the npz file to write")
    if from_inria is not None:
        return inria_to_npz(from_inria, path, seed=seed)
    if render is None:
        raise ValueError("rendering the pedestrian set needs a renderer: run `hw2 data pedestrians`, or pass "
                         "render=hw2lib.datasets.pedestrian_windows.render_dataset")
    workers = render_options.get("workers")
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise ValueError(f"workers {workers!r}: expected at least 1")
    meta, start, files = _meta(seed, n_scale, version), time.perf_counter(), 0
    if not (path.is_file() and read_meta(path) == meta):
        save_npz(render(seed, counts, **render_options), path, meta)
        files += 1
    select, select_meta = selection_path(path), selection_meta(seed, n_scale, version)
    if not (select.is_file() and read_meta(select) == select_meta):
        arrays = render(select_meta["seed"], {"eval": counts["eval"]}, **render_options)
        save_selection(arrays["eval_pos"], arrays["eval_neg"], select, select_meta)
        files += 1
    figures = {"files": files, "dir": str(path.parent), "path": str(path), "selection_path": str(select),
               "cached": files == 0, "seed": seed, "selection_seed": select_meta["seed"], "sizes": counts}
    if files:
        figures["render_seconds"] = round(time.perf_counter() - start, 1)
    return figures


# --- the selection split: lambda and the decision threshold of a rendered-trained SVM ----------------

SELECTION_SEED_OFFSET = 1  # the selection split of seed s is the eval split rendered with seed s + 1


def selection_path(path) -> Path:
    """The selection file beside a rendered set: pedestrian_dataset.npz -> pedestrian_dataset_selection.npz."""
    path = Path(path)
    return path.with_name(f"{path.stem}_selection.npz")


def selection_meta(seed, n_scale, version) -> dict:
    """The record a rendered set of `seed` expects in its selection file's zip comment."""
    return {**_meta(seed + SELECTION_SEED_OFFSET, n_scale, version), "split": "eval", "selects_for_seed": int(seed)}


def save_selection(pos: np.ndarray, neg: np.ndarray, path, meta: dict) -> Path:
    """Write the selection split (eval_pos, eval_neg) atomically, `meta` in the zip comment."""
    path = Path(path)
    arrays = {"eval_pos": pos, "eval_neg": neg}
    check_arrays(arrays, str(path), keys=("eval_pos", "eval_neg"))
    with safe_io.atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            np.savez_compressed(f, **arrays)
        with zipfile.ZipFile(tmp, "a") as z:
            z.comment = json.dumps(meta).encode()
    return path


def load_selection(dataset_path) -> dict:
    """{"pos", "neg"} of the selection split that belongs to the rendered set at `dataset_path`.

    DatasetError when the file is missing, malformed, or was rendered for another seed, size or
    renderer version than the set beside it (run `hw2 data pedestrians` again).
    """
    dataset_path = Path(dataset_path)
    path = selection_path(dataset_path)
    if not path.is_file():
        raise DatasetError(f"{path}: no such file (the selection split beside {dataset_path.name}; "
                           "`hw2 data pedestrians` writes both)")
    owner = read_meta(dataset_path) or {}
    expected = selection_meta(owner.get("seed", -1), owner.get("n_scale"), owner.get("version"))
    if read_meta(path) != expected:
        raise DatasetError(f"{path}: was not rendered for {dataset_path.name} (seed {owner.get('seed')}); "
                           "run `hw2 data pedestrians` again")
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in ("eval_pos", "eval_neg") if k in z.files}
    except (OSError, ValueError, zipfile.BadZipFile) as err:
        raise DatasetError(f"{path}: not a readable npz ({err})") from None
    check_arrays(arrays, str(path), keys=("eval_pos", "eval_neg"))
    return {"pos": arrays["eval_pos"], "neg": arrays["eval_neg"]}


# --- INRIA-style folders ---------------------------------------------------------------------------

IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg", ".bmp", ".ppm", ".pgm", ".tif", ".tiff"}


def _images(folder: Path) -> list[Path]:
    if not folder.is_dir():
        raise DatasetError(f"{folder}: no such folder (an INRIA-style folder has pos/ and neg/)")
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    if not files:
        raise DatasetError(f"{folder}: no images ({', '.join(sorted(IMAGE_SUFFIXES))})")
    return files


MAX_PIXELS = 50_000_000  # larger photos are refused with their size (OpenCV would decode them whole)


def _header_size(path: Path):
    """(W, H) from the file's header (nothing decoded), or None when PIL cannot tell."""
    from PIL import Image

    old = Image.MAX_IMAGE_PIXELS
    Image.MAX_IMAGE_PIXELS = None  # the size is checked here, with the file named
    try:
        with Image.open(path) as image:
            return image.size
    except Exception:  # noqa: BLE001 - not an image PIL reads: cv2.imread below says so
        return None
    finally:
        Image.MAX_IMAGE_PIXELS = old


def _read_rgb(path: Path) -> np.ndarray:
    size = _header_size(path)
    if size is not None and size[0] * size[1] > MAX_PIXELS:
        raise DatasetError(f"{path}: {size[0]}x{size[1]} px ({size[0] * size[1] / 1e6:.0f} MP) is larger than the "
                           f"{MAX_PIXELS / 1e6:.0f} MP a photo may have; shrink it")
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

