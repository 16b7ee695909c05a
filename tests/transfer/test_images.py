"""Image reading: every common pixel format comes back as H x W x 3 uint8 RGB; bad files are clear errors."""

import numpy as np
import pytest
from PIL import Image

from hw2lib.transfer.images import DatasetError, label_folders, load_image


def _save(path, array, mode=None, **kw):
    image = Image.fromarray(array)
    if mode:
        image = image.convert(mode)
    image.save(path, **kw)
    return path


@pytest.fixture
def rgb():
    y, x = np.mgrid[0:40, 0:60]
    return np.stack([x * 4, y * 6, (x + y) * 2], -1).astype(np.uint8)


def test_formats(tmp_path, rgb):
    cases = {
        "rgb.jpg": _save(tmp_path / "rgb.jpg", rgb, quality=95),
        "grey.png": _save(tmp_path / "grey.png", rgb, "L"),
        "rgba.png": _save(tmp_path / "rgba.png", rgb, "RGBA"),
        "palette.gif": _save(tmp_path / "palette.gif", rgb, "P"),
        "cmyk.jpg": _save(tmp_path / "cmyk.jpg", rgb, "CMYK"),
        "cmyk.tif": _save(tmp_path / "cmyk.tif", rgb, "CMYK"),
    }
    grey16 = (rgb[..., 0].astype(np.uint16) * 257)
    Image.fromarray(grey16).save(tmp_path / "grey16.png")
    cases["grey16.png"] = tmp_path / "grey16.png"
    for name, path in cases.items():
        image = load_image(path)
        assert image.dtype == np.uint8 and image.shape == (40, 60, 3), name
        expected = rgb if name in ("rgb.jpg", "rgba.png", "cmyk.jpg", "cmyk.tif", "palette.gif") else \
            np.repeat(np.asarray(Image.fromarray(rgb).convert("L"))[..., None], 3, 2)
        if name == "grey16.png":
            expected = np.repeat(rgb[..., :1], 3, 2)
        tol = 40 if name == "palette.gif" else 12
        assert np.abs(image.astype(int) - expected).mean() < tol, name


def test_rgb16_png_through_opencv(tmp_path, rgb):
    import cv2

    cv2.imwrite(str(tmp_path / "rgb16.png"), cv2.cvtColor(rgb.astype(np.uint16) * 257, cv2.COLOR_RGB2BGR))
    image = load_image(tmp_path / "rgb16.png")
    assert image.shape == (40, 60, 3) and np.abs(image.astype(int) - rgb).max() <= 1


def test_tiny_and_huge(tmp_path):
    Image.new("RGB", (1, 1), (200, 10, 10)).save(tmp_path / "tiny.png")
    assert load_image(tmp_path / "tiny.png").shape == (1, 1, 3)
    Image.new("RGB", (6000, 4000), (10, 200, 10)).save(tmp_path / "huge.jpg", quality=50)
    image = load_image(tmp_path / "huge.jpg")
    assert max(image.shape[:2]) <= 2048 and image[0, 0, 1] > 150


def test_unreadable_and_empty(tmp_path):
    (tmp_path / "bad.jpg").write_bytes(b"not a jpeg")
    with pytest.raises(DatasetError, match="bad.jpg: unreadable image"):
        load_image(tmp_path / "bad.jpg")
    (tmp_path / "set" / "a").mkdir(parents=True)
    with pytest.raises(DatasetError, match="no images in label folder 'a'"):
        label_folders(tmp_path / "set")
    Image.new("RGB", (4, 4)).save(tmp_path / "set" / "a" / "x.png")
    with pytest.raises(DatasetError, match="only 1 label"):
        label_folders(tmp_path / "set")
    with pytest.raises(DatasetError, match="no such folder"):
        label_folders(tmp_path / "missing")
    (tmp_path / "set" / "a" / "notes.txt").write_text("ignored")
    (tmp_path / "set" / "b").mkdir()
    Image.new("RGB", (4, 4)).save(tmp_path / "set" / "b" / "y.PNG")
    assert {k: [p.name for p in v] for k, v in label_folders(tmp_path / "set").items()} == {"a": ["x.png"],
                                                                                             "b": ["y.PNG"]}
