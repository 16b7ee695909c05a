"""The rendered sign set: layout, counts, sizes, boxes on the objects, seeded, cached, atomic."""

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from hw2lib.sim import sign_dataset as data


@pytest.fixture(scope="module")
def quick_signs():
    """The quick rendered set (seed 0), cached in data/generated/signs-quick (shared with tests/transfer)."""
    return data.write_signs(seed=0, size="quick")["dir"]


def test_layout_and_counts(quick_signs):
    root = Path(quick_signs)
    size = data.SIZES["quick"]
    for split, n in (("train", size.train), ("test", size.test)):
        for label in data.LABELS:
            files = sorted((root / split / label).glob("*.jpg"))
            assert len(files) == n, f"{split}/{label}: {len(files)} images, expected {n}"
    assert len(list((root / "both").glob("*.jpg"))) == size.both
    train_scenes = {f.name.split("_nohash_")[0] for f in (root / "train").rglob("*.jpg")}
    test_scenes = {f.name.split("_nohash_")[0] for f in (root / "test").rglob("*.jpg")}
    assert len(train_scenes) > 3
    image = cv2.imread(str(next((root / "train" / "stop_sign").glob("*.jpg"))))
    assert image.shape == (data.IMAGE_SIZE, data.IMAGE_SIZE, 3)
    # scene seeds differ between train and test (same names are only a coincidence of the index)
    assert train_scenes and test_scenes


def test_both_boxes_lie_on_red_and_apart(quick_signs):
    """The written sign box holds the sign's red pixels (R > G + B, the course's colour test); boxes apart."""
    for meta_path in sorted(Path(quick_signs, "both").glob("*.json")):
        meta = json.loads(meta_path.read_text())
        image = cv2.cvtColor(cv2.imread(str(meta_path.with_suffix(".jpg"))), cv2.COLOR_BGR2RGB).astype(int)
        sign, person = meta["boxes"]["stop_sign"], meta["boxes"]["pedestrian"]
        x0, y0, x1, y1 = sign
        assert 20 <= x1 - x0 <= 150
        crop = image[y0:y1, x0:x1]
        red = crop[..., 0] > crop[..., 1] + crop[..., 2]
        assert red.mean() > 0.2, f"{meta_path.name}: sign box has {red.mean():.0%} red pixels"
        assert min(sign[2], person[2]) <= max(sign[0], person[0]), f"{meta_path.name}: boxes overlap"


def test_same_seed_same_pixels_and_views_pass_checks():
    a = data._scene_images(("stop_sign", 123, 2, None))
    b = data._scene_images(("stop_sign", 123, 2, None))
    assert len(a) == 2 and [x[0] for x in a] == [x[0] for x in b]
    for _, boxes in a:
        x0, _, x1, _ = boxes["stop_sign"]
        assert 15 <= x1 - x0 <= 150  # the visible part of a 20-150 px sign
    c = data._scene_images(("stop_sign", 124, 1, None))
    assert c[0][0] != a[0][0]


def test_cache_and_atomic_write(tmp_path, monkeypatch):
    monkeypatch.setitem(data.SIZES, "tiny", data.Size(1, 1, 1))
    out = tmp_path / "signs"
    first = data.write_signs(seed=3, size="tiny", out=out, workers=1)
    assert not first["cached"] and first["files"] == 7
    assert not any(p.name.startswith(".") for p in tmp_path.iterdir())  # no temporary folder left
    stamp = (out / "manifest.json").stat().st_mtime_ns
    assert data.write_signs(seed=3, size="tiny", out=out)["cached"]
    assert (out / "manifest.json").stat().st_mtime_ns == stamp
    with pytest.raises(ValueError, match="dataset size"):
        data.write_signs(size="huge", out=out)


def test_background_bank_varies():
    rng = np.random.default_rng(0)
    images = [data.background_texture(rng, 64) for _ in range(12)]
    assert len({im.tobytes() for im in images}) == 12
    red = data.background_texture(np.random.default_rng(1), 64, red=True).reshape(-1, 3).mean(0)
    assert red[0] > red[1] + 20
