"""Bottleneck features of image files, computed once and cached on disk (as TF's retrain.py did).

The cache key of an image is the SHA-1 of its bytes plus the model key (weights file, input size,
scaling), so renaming a file keeps its entry and a changed file or model gets a new one. Entries
live in data/generated/bottlenecks/<model key>/<sha1>.npy (override with HW2_BOTTLENECK_CACHE).
"""

import hashlib
import os
from functools import lru_cache
from pathlib import Path

import numpy as np
import torch

from hw2lib.paths import GENERATED_DIR
from hw2lib.transfer import backbone
from hw2lib.transfer.images import file_digest, load_image

BATCH = 16
PREPROCESS = "lite0-224-area-(x-0.5)/0.5-v1"


@lru_cache(maxsize=1)
def model_key() -> str:
    """12 hex digits identifying the backbone: its weights file's bytes and the preprocessing."""
    digest = hashlib.sha1(Path(backbone.weights_path()).read_bytes())
    digest.update(PREPROCESS.encode())
    return digest.hexdigest()[:12]


def cache_dir() -> Path:
    root = Path(os.environ.get("HW2_BOTTLENECK_CACHE", GENERATED_DIR / "bottlenecks"))
    return root / model_key()


def compute(images, batch_size: int = BATCH) -> np.ndarray:
    """(N, 1280) bottlenecks of RGB uint8 images (no cache)."""
    net = backbone.load_backbone()
    out = []
    with torch.inference_mode():
        for i in range(0, len(images), batch_size):
            out.append(net.bottleneck(backbone.to_input(images[i:i + batch_size])).numpy())
    return np.concatenate(out) if out else np.zeros((0, backbone.BOTTLENECK_DIM), np.float32)


def _cached(entry: Path):
    """A cache entry's (1280,) bottleneck, or None when it is missing or unreadable (then it is recomputed)."""
    if not entry.exists():
        return None
    try:
        value = np.load(entry, allow_pickle=False)
    except (OSError, ValueError, EOFError):  # a damaged entry: computed again and replaced
        return None
    return value if value.shape == (backbone.BOTTLENECK_DIM,) and np.all(np.isfinite(value)) else None


def bottlenecks(paths, progress: bool = True, batch_size: int = BATCH, desc: str = "bottlenecks") -> np.ndarray:
    """(N, 1280) float32 bottlenecks of image files, read from / written to the on-disk cache."""
    from tqdm.auto import tqdm

    paths = [Path(p) for p in paths]
    folder = cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    keys = [file_digest(p) for p in paths]
    out = np.zeros((len(paths), backbone.BOTTLENECK_DIM), np.float32)
    missing = []
    for i, key in enumerate(keys):
        entry = folder / f"{key}.npy"
        value = _cached(entry)
        if value is not None:
            out[i] = value
        else:
            missing.append(i)
    with tqdm(total=len(missing), desc=desc, unit="img", disable=not progress or not missing) as bar:
        for start in range(0, len(missing), batch_size):
            chunk = missing[start:start + batch_size]
            values = compute([load_image(paths[i]) for i in chunk], batch_size)
            for i, value in zip(chunk, values, strict=True):
                out[i] = value
                tmp = folder / f".{keys[i]}.{os.getpid()}.npy"
                np.save(tmp, value)
                os.replace(tmp, folder / f"{keys[i]}.npy")
            bar.update(len(chunk))
    return out
