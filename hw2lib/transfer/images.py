"""Image folders in the original layout (<label>/*.jpg) and robust image reading.

Any folder of `<label>/` subfolders works (the rendered signs, PASCAL-style cats and dogs): grey,
palette, RGBA, CMYK, 16-bit, tiny or huge images all come back as H x W x 3 uint8 RGB. Bad input is a
`DatasetError` naming the folder or file: no images, an unreadable file, a single label.
"""

import hashlib
from pathlib import Path

import numpy as np

IMAGE_EXTENSIONS = {".jpg", ".jpeg", ".png", ".bmp", ".gif", ".tif", ".tiff", ".webp", ".ppm", ".pgm"}
MAX_SIDE = 2048  # huge images are decoded/shrunk to at most this (the network sees 224 x 224)


class DatasetError(ValueError):
    """Bad input data (an empty folder, an unreadable image, one label only); the message names it."""


def _to_uint8_rgb(arr: np.ndarray, path) -> np.ndarray:
    if arr.dtype == np.uint16 or arr.dtype == np.int32 or arr.dtype == np.uint32:
        top = 65535.0 if arr.max() > 255 else 255.0
        arr = np.clip(arr.astype(np.float64) / top * 255, 0, 255).astype(np.uint8)
    elif arr.dtype == bool:
        arr = arr.astype(np.uint8) * 255
    elif arr.dtype.kind == "f":
        scale = 255.0 if np.nanmax(arr) <= 1.0 else 1.0
        arr = np.clip(np.nan_to_num(arr) * scale, 0, 255).astype(np.uint8)
    elif arr.dtype != np.uint8:
        raise DatasetError(f"{path}: unsupported pixel type {arr.dtype}")
    if arr.ndim == 2:
        arr = np.repeat(arr[..., None], 3, axis=2)
    if arr.ndim != 3 or arr.shape[0] < 1 or arr.shape[1] < 1:
        raise DatasetError(f"{path}: not an image (array of shape {arr.shape})")
    if arr.shape[2] == 2:  # grey + alpha
        arr = np.repeat(arr[..., :1], 3, axis=2)
    return np.ascontiguousarray(arr[..., :3])


def load_image(path) -> np.ndarray:
    """An image file as H x W x 3 uint8 RGB (alpha dropped, CMYK/palette/grey converted, 16-bit scaled)."""
    from PIL import Image, ImageOps, UnidentifiedImageError

    path = Path(path)
    try:
        with Image.open(path) as image:
            if image.format == "JPEG":
                image.draft("RGB", (MAX_SIDE, MAX_SIDE))  # decode huge JPEGs at a reduced scale
            image = ImageOps.exif_transpose(image)
            if max(image.size) > MAX_SIDE:
                image.thumbnail((MAX_SIDE, MAX_SIDE))
            if image.mode in ("I;16", "I;16B", "I;16L", "I", "F"):
                arr = np.asarray(image)
            elif image.mode in ("RGBA", "LA", "PA") or (image.mode == "P" and "transparency" in image.info):
                rgba = image.convert("RGBA")
                white = Image.new("RGBA", rgba.size, (255, 255, 255, 255))
                arr = np.asarray(Image.alpha_composite(white, rgba).convert("RGB"))
            else:
                arr = np.asarray(image.convert("RGB"))
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError) as err:
        raise DatasetError(f"{path}: unreadable image ({err})") from None
    return _to_uint8_rgb(np.array(arr), path)


def image_files(folder) -> list[Path]:
    """Image files directly in `folder`, sorted by name (other files are ignored)."""
    return sorted(p for p in Path(folder).iterdir() if p.is_file() and p.suffix.lower() in IMAGE_EXTENSIONS)


def label_folders(image_dir, min_labels: int = 2) -> dict[str, list[Path]]:
    """{label: sorted image files} of an image_dir laid out as <label>/*.jpg.

    A missing folder, a label folder with no images, or fewer than `min_labels` labels is a DatasetError.
    """
    image_dir = Path(image_dir)
    if not image_dir.is_dir():
        raise DatasetError(f"{image_dir}: no such folder")
    out = {}
    for sub in sorted(p for p in image_dir.iterdir() if p.is_dir() and not p.name.startswith(".")):
        files = image_files(sub)
        if not files:
            raise DatasetError(f"{sub}: no images in label folder {sub.name!r} "
                               f"(expected {', '.join(sorted(IMAGE_EXTENSIONS))})")
        out[sub.name] = files
    if not out:
        raise DatasetError(f"{image_dir}: no label folders with images (expected {image_dir}/<label>/*.jpg)")
    if len(out) < min_labels:
        raise DatasetError(f"{image_dir}: only {len(out)} label ({', '.join(out)}); "
                           f"need at least {min_labels} label folders to classify")
    return out


def file_digest(path) -> str:
    """SHA-1 of a file's bytes (the bottleneck cache key, with the model's)."""
    return hashlib.sha1(Path(path).read_bytes()).hexdigest()
