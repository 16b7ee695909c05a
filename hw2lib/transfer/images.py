"""Image folders in the original layout (<label>/*.jpg) and robust image reading.

Any folder of `<label>/` subfolders works (the rendered signs, PASCAL-style cats and dogs): grey,
palette, RGBA, CMYK, 16-bit, tiny or huge images all come back as H x W x 3 uint8 RGB. Bad input is a
`DatasetError` naming the folder or file: no images, an unreadable file, a single label.
"""

import contextlib
import hashlib
import struct
import zlib
from pathlib import Path

import numpy as np

IMAGE_EXTENSIONS = {".jpg", ".jpeg", ".png", ".bmp", ".gif", ".tif", ".tiff", ".webp", ".ppm", ".pgm"}
MAX_SIDE = 2048  # huge images are decoded/shrunk to at most this (the network sees 224 x 224)
# Decoded pixels we accept. A JPEG is decoded at a reduced scale (1/2 .. 1/8, PIL's draft mode), so any
# JPEG reads; any other format larger than this (a PNG, TIFF, BMP must be decoded whole) is refused
# with its size, instead of PIL's decompression-bomb error or gigabytes of memory.
MAX_PIXELS = 50_000_000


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


@contextlib.contextmanager
def _size_checked_here():
    """PIL's own decompression-bomb check off (load_image checks the size itself, after a JPEG's draft)."""
    from PIL import Image

    old = Image.MAX_IMAGE_PIXELS
    Image.MAX_IMAGE_PIXELS = None
    try:
        yield
    finally:
        Image.MAX_IMAGE_PIXELS = old


def check_image_size(path, size, reduced: bool = False) -> None:
    """DatasetError naming the file and its size when `size` (W, H) is more than MAX_PIXELS."""
    w, h = size
    if w * h > MAX_PIXELS:
        how = " even decoded at 1/8 scale" if reduced else ""
        raise DatasetError(f"{path}: {w}x{h} px ({w * h / 1e6:.0f} MP) is larger than the {MAX_PIXELS / 1e6:.0f} MP "
                           f"an image may have{how}; shrink it (or save it as JPEG, which is read reduced)")


def image_size(path) -> tuple[int, int]:
    """(W, H) of an image file from its header (nothing decoded); DatasetError when unreadable."""
    from PIL import Image, UnidentifiedImageError

    try:
        with _size_checked_here(), Image.open(path) as image:
            return image.size
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError, EOFError, struct.error) as err:
        raise DatasetError(f"{path}: unreadable image ({err})") from None


def load_image(path) -> np.ndarray:
    """An image file as H x W x 3 uint8 RGB (alpha dropped, CMYK/palette/grey converted, 16-bit scaled).

    Huge images: a JPEG is decoded reduced and shrunk to MAX_SIDE; another format over MAX_PIXELS is
    refused with its size (DatasetError)."""
    from PIL import Image, ImageOps, UnidentifiedImageError

    path = Path(path)
    try:
        with _size_checked_here(), Image.open(path) as image:
            if image.format == "JPEG":
                image.draft("RGB", (MAX_SIDE, MAX_SIDE))  # decode huge JPEGs at a reduced scale
            check_image_size(path, image.size, reduced=image.format == "JPEG")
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
    except DatasetError:
        raise
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError, EOFError, struct.error, zlib.error,
            Image.DecompressionBombError) as err:  # truncated, corrupt, not an image, unreadable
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
    try:
        return hashlib.sha1(Path(path).read_bytes()).hexdigest()
    except OSError as err:
        raise DatasetError(f"{path}: unreadable ({err.strerror or err})") from None
