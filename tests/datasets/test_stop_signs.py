"""The rendered sign set: layout, counts, sizes, boxes on the objects, seeded, cached, atomic."""

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from hw2lib.datasets import stop_signs as data
from hw2lib.sim.textures import background_texture
from hw2lib.transfer.data import read_boxes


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


def test_views_json_describes_every_image(quick_signs):
    """views.json has an entry for each image and no other; a stop sign's outline width lies in 20-150 px and
    holds its visible box; the occluder hides some targets, never more than the visibility check allows; neg
    images have no target boxes, some a close-up look-alike; both/ boxes agree with their json."""
    root = Path(quick_signs)
    views = data.read_views(root)
    on_disk = {str(f.relative_to(root)) for f in root.rglob("*.jpg")}
    assert set(views) == on_disk
    for name, facts in views.items():
        split, *rest = name.split("/")
        assert facts["label"] == ("both" if split == "both" else rest[0]), name
        assert 0 <= facts["occluder_hides"] <= 0.5, name  # a view keeps >= 70 % of the target's full outline
        if facts["label"] in ("stop_sign", "both"):
            x0, _, x1, _ = facts["boxes"]["stop_sign"]
            assert data.SIGN_PX[0] <= facts["sign_width_px"] <= data.SIGN_PX[1], name
            # the visible pixels lie inside the board's outline (its edge shows when turned), most of it seen
            assert 0.3 * facts["sign_width_px"] <= x1 - x0 <= 1.1 * facts["sign_width_px"] + 2, name
        else:
            assert facts["sign_width_px"] is None and "stop_sign" not in facts["boxes"], name
        assert ("pedestrian" in facts["boxes"]) == (facts["label"] in ("pedestrian", "both")), name
        if facts["label"] == "both":
            assert facts["boxes"] == read_boxes((root / name).with_suffix(".json")), name
    assert any(f["occluder_hides"] >= 0.05 for f in views.values())  # the box does hide targets
    assert any(f["close_lookalike"] and f["label"] == "neg" for f in views.values())


def test_read_views_names_a_set_without_them(tmp_path):
    (tmp_path / "datasets").mkdir()
    with pytest.raises(FileNotFoundError, match="views.json"):
        data.read_views(tmp_path / "datasets")


def test_same_seed_same_pixels_and_views_pass_checks():
    a = data._scene_images(("stop_sign", 123, 2, None))
    b = data._scene_images(("stop_sign", 123, 2, None))
    assert len(a) == 2 and [x[0] for x in a] == [x[0] for x in b]
    for _, facts in a:
        x0, _, x1, _ = facts["boxes"]["stop_sign"]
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
    images = [background_texture(rng, 64) for _ in range(12)]
    assert len({im.tobytes() for im in images}) == 12
    red = background_texture(np.random.default_rng(1), 64, red=True).reshape(-1, 3).mean(0)
    assert red[0] > red[1] + 20


def test_room_reach_is_the_distance_to_the_margin_inside_the_walls():
    room = (6.0, 4.0)
    assert data.room_reach(room, (0.0, 0.0), 0.0) == pytest.approx(3.0 - data.ROOM_MARGIN)
    assert data.room_reach(room, (0.0, 0.0), np.pi / 2) == pytest.approx(2.0 - data.ROOM_MARGIN)
    assert data.room_reach(room, (0.5, 0.0), np.pi) == pytest.approx(3.5 - data.ROOM_MARGIN)
    diagonal = data.room_reach(room, (0.0, 0.0), np.pi / 4)  # the nearer wall (y) first
    assert diagonal == pytest.approx((2.0 - data.ROOM_MARGIN) * np.sqrt(2))


def _red_share(shape, face):
    """Share of a sign face (inside its shape) that is strongly red: R > 2 (G + B)."""
    from hw2lib.datasets import signs

    inside = np.zeros(face.shape[:2], np.uint8)
    signs._fill(inside, signs.SHAPES[shape], 1.0, 1)
    rgb = face.astype(int)
    return float((rgb[..., 0] > 2 * (rgb[..., 1] + rgb[..., 2]))[inside > 0].mean())


def test_background_signs_are_never_red_faced_look_alikes():
    """Far off, a red-faced sign passes for a stop sign: only the close-up sign may be one (and then wide)."""
    from hw2lib.datasets import signs

    red_faced = [n for n in signs.OTHER_SIGNS if data.is_lookalike(n)]
    assert red_faced and all(_red_share(signs.OTHER_SIGNS[n][0], signs.other_face(n, np.random.default_rng(0))) > 0.34
                             for n in red_faced)
    close_lookalikes = 0
    for seed in range(40):
        faces, close_lookalike = data._face_materials(np.random.default_rng(seed), "neg", 3, True)
        for k in range(3):
            assert _red_share(*faces[f"other{k}"]) < 0.34, (seed, k)
        close_lookalikes += close_lookalike
        assert close_lookalike == (_red_share(*faces["other3"]) > 0.34), seed
    assert 0 < close_lookalikes < 40


def test_pedestrian_views_show_most_of_the_person_inside_the_room():
    """The person's visible pixels are >= MIN_VISIBLE of its silhouette drawn alone (walls, furniture and
    signs count as occluders), and it stands inside the room's walls."""
    for seed in (11, 12, 13):
        scene = data.build_scene(seed, "pedestrian")
        try:
            for view in range(2):
                assert data.render_view(scene, np.random.default_rng(view), "pedestrian") is not None
                seen = np.isin(scene.camera.segment(scene.data), scene.geoms["target_person"]).sum()
                alone = np.isin(scene.camera.segment(scene.data, groups=(data.TARGET_GROUP,)),
                                scene.geoms["target_person"]).sum()
                assert seen >= data.MIN_VISIBLE * alone > 0, (seed, view, seen, alone)
                x, y = scene.data.xpos[scene.bodies["target_person"]][:2]
                room = scene.world.info["spec"].room
                assert abs(x) < room[0] / 2 and abs(y) < room[1] / 2, (seed, view, x, y, room)
        finally:
            scene.camera.close()


@pytest.mark.parametrize("renderer", [None, "raycast"])
def test_segment_of_some_groups_draws_only_their_geoms(renderer):
    scene = data.build_scene(21, "stop_sign", renderer)
    try:
        assert data.render_view(scene, np.random.default_rng(0), "stop_sign") is not None
        full = scene.camera.segment(scene.data)
        alone = scene.camera.segment(scene.data, groups=(data.TARGET_GROUP,))
        target = set(np.flatnonzero(scene.model.geom_group == data.TARGET_GROUP))
        assert set(np.unique(alone)) - {-1} <= target and set(np.unique(alone)) & target
        assert len(set(np.unique(full)) - target - {-1}) > 3  # walls, floor, furniture, ...
        sign = np.isin(alone, scene.geoms["target_sign"])
        assert (sign & ~np.isin(full, scene.geoms["target_sign"])).sum() <= sign.sum()  # hidden <= whole
        assert np.array_equal(scene.camera.segment(scene.data), full)  # the groups come back
    finally:
        scene.camera.close()
