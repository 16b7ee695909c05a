"""Problem 3's pedestrian dataset: rendered windows, the npz cache, and the npz / INRIA-folder loaders."""

import json

import cv2
import numpy as np
import pytest

from hw2lib.cli import main
from hw2lib.cli.data import write_pedestrians
from hw2lib.datasets import pedestrian_windows
from hw2lib.pedestrians import data

TINY = 0.01  # 20 / 40 train, 4 / 8 eval and test windows


@pytest.fixture(scope="module", autouse=True)
def _needs_opengl():
    from hw2lib.sim import render

    if render.choose_backend() == "raycast":
        pytest.skip("the pedestrian scenes render with OpenGL (EGL or OSMesa), and none is available here")


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    path = tmp_path_factory.mktemp("ped") / "pedestrian_dataset.npz"
    figures = write_pedestrians(seed=3, out=path, n_scale=TINY, show_progress=False, workers=1)
    return path, figures


def test_rendered_set_has_the_original_keys_shapes_and_sizes(tiny):
    path, figures = tiny
    with np.load(path) as z:
        assert sorted(z.files) == sorted(data.KEYS)  # exactly the six arrays
        for split, (n_pos, n_neg) in data.sizes(TINY).items():
            assert z[f"{split}_pos"].shape == (n_pos, 128, 64, 3) and z[f"{split}_neg"].shape == (n_neg, 128, 64, 3)
            assert z[f"{split}_pos"].dtype == np.uint8
    assert data.read_meta(path) == {"generator": "hw2lib.datasets.pedestrian_windows", "seed": 3, "n_scale": TINY,
                                    "version": pedestrian_windows.VERSION}
    assert not figures["cached"] and not list(path.parent.glob("*.tmp"))
    assert data.sizes(1.0) == {"train": (2000, 4000), "eval": (400, 800), "test": (400, 800)}


def test_the_selection_split_is_another_seeds_eval_split_beside_the_set(tiny):
    path, figures = tiny
    select = data.selection_path(path)
    assert figures["selection_path"] == str(select) == str(path.with_name("pedestrian_dataset_selection.npz"))
    assert figures["selection_seed"] == 4 and figures["files"] == 2
    assert data.read_meta(select) == {**data._meta(4, TINY, pedestrian_windows.VERSION), "split": "eval",
                                      "selects_for_seed": 3}
    chosen = data.load_selection(path)
    n_pos, n_neg = data.sizes(TINY)["eval"]
    assert chosen["pos"].shape == (n_pos, 128, 64, 3) and chosen["neg"].shape == (n_neg, 128, 64, 3)
    own = data.load_npz(path)
    assert not np.array_equal(chosen["pos"], own["eval_pos"])  # other scenes than the set's own eval split
    # the same windows as rendering seed 4's eval split directly
    pos, neg = pedestrian_windows.render_split(4, "eval", n_pos, n_neg)
    assert np.array_equal(pos, chosen["pos"]) and np.array_equal(neg, chosen["neg"])


def test_same_seed_same_arrays_on_two_workers_and_the_cache_is_reused(tiny, tmp_path):
    path, _ = tiny
    again = tmp_path / "again.npz"
    write_pedestrians(seed=3, out=again, n_scale=TINY, show_progress=False, workers=2)
    a, b = data.load_npz(path), data.load_npz(again)
    assert all(np.array_equal(a[k], b[k]) for k in data.KEYS)
    stamp = again.stat().st_mtime_ns, data.selection_path(again).stat().st_mtime_ns
    assert write_pedestrians(seed=3, out=again, n_scale=TINY, show_progress=False)["cached"]
    assert (again.stat().st_mtime_ns, data.selection_path(again).stat().st_mtime_ns) == stamp
    other = pedestrian_windows.render_split(4, "eval", 4, 8)
    assert not np.array_equal(other[0], a["eval_pos"])


def test_windows_differ_and_look_like_photos(tiny):
    arrays = data.load_npz(tiny[0])
    pos, neg = arrays["train_pos"].astype(float), arrays["train_neg"].astype(float)
    assert len({w.tobytes() for w in arrays["train_neg"]}) == len(neg)  # no duplicates
    assert 40 < pos.mean() < 215 and 40 < neg.mean() < 215
    assert pos.std(axis=(1, 2, 3)).min() > 5  # never a blank window


def test_arguments_are_checked_before_anything_is_written(tmp_path):
    out = tmp_path / "sub" / "x.npz"
    with pytest.raises(ValueError, match="seed"):
        data.write_pedestrians(seed=-1, out=out)
    with pytest.raises(ValueError, match="n_scale"):
        data.write_pedestrians(seed=0, out=out, n_scale=0)
    with pytest.raises(ValueError, match="needs a renderer"):
        data.write_pedestrians(seed=0, out=out, n_scale=TINY)
    with pytest.raises(ValueError, match="workers"):
        write_pedestrians(seed=0, out=out, n_scale=TINY, workers=0)
    assert main(["data", "pedestrians", "--seed", "-2"]) == 2
    assert not (tmp_path / "sub").exists()


def test_npz_loader_ignores_extra_keys_and_names_what_is_wrong(tiny, tmp_path):
    arrays = data.load_npz(tiny[0])
    extra = tmp_path / "extra.npz"
    np.savez(extra, **arrays, train_pos_source=np.array(["a"] * len(arrays["train_pos"])))
    loaded = data.load_npz(extra)
    assert sorted(loaded) == sorted(data.KEYS) and np.array_equal(loaded["test_neg"], arrays["test_neg"])
    for change, message in [(lambda a: a.pop("eval_neg"), "missing key.*eval_neg"),
                            (lambda a: a.__setitem__("test_pos", a["test_pos"][:, :64]), "test_pos has shape"),
                            (lambda a: a.__setitem__("train_neg", a["train_neg"].astype(np.float32)),
                             "train_neg has dtype float32")]:
        bad = dict(arrays)
        change(bad)
        path = tmp_path / "bad.npz"
        np.savez(path, **bad)
        with pytest.raises(data.DatasetError, match=message):
            data.load_npz(path)
    (tmp_path / "junk.npz").write_text("not a zip")
    with pytest.raises(data.DatasetError, match="junk.npz: not a readable npz"):
        data.load_npz(tmp_path / "junk.npz")


def _inria_folder(root, arrays, n_photos=9, border=False):
    """pos/ crops (two per source photo: crop00000Na/b), neg/ photos (tiled rendered negatives, 256 x 192)."""
    (root / "pos").mkdir(parents=True)
    (root / "neg").mkdir()
    pos = arrays["train_pos"]
    for i in range(2 * n_photos):
        image = pos[i % len(pos)]
        if border:
            image = cv2.copyMakeBorder(image, 16, 16, 16, 16, cv2.BORDER_REFLECT)
        cv2.imwrite(str(root / "pos" / f"crop{i // 2:06d}{'ab'[i % 2]}.png"), image[..., ::-1])
    neg = arrays["train_neg"]
    for i in range(n_photos):
        tiles = [cv2.resize(neg[(4 * i + k) % len(neg)], (64, 96)) for k in range(4)]
        photo = np.hstack(tiles)[:, :, ::-1]
        cv2.imwrite(str(root / "neg" / f"photo{i:03d}.jpg"), cv2.resize(photo, (256, 192)))
    return root


@pytest.mark.parametrize("border", [False, True])
def test_inria_folder_round_trip_split_by_source_photo(tiny, tmp_path, border):
    arrays = data.load_npz(tiny[0])
    folder = _inria_folder(tmp_path / "inria", arrays, border=border)
    raw = data.load_inria_folder(folder, seed=5)
    assert raw["pos"].shape == (18, 128, 64, 3) and raw["neg"].shape == (90, 128, 64, 3)
    assert np.array_equal(raw["pos"][0], arrays["train_pos"][0])  # PNG is lossless; the border is cut off
    assert set(raw["pos_source"]) == {f"crop{i:06d}" for i in range(9)}
    out = tmp_path / "inria.npz"
    assert main(["data", "pedestrians", "--from-inria", str(folder), "--out", str(out), "--seed", "5", "--json"]) == 0
    loaded, direct = data.load_npz(out), data.inria_arrays(folder, seed=5)
    assert all(np.array_equal(loaded[k], direct[k]) for k in data.KEYS)
    for kind in ("pos", "neg"):  # no source photo in two splits; sizes in the rendered set's proportions
        source_of = {w.tobytes(): s for w, s in zip(raw[kind], raw[f"{kind}_source"], strict=True)}
        found = [{source_of[w.tobytes()] for w in loaded[f"{split}_{kind}"]} for split in data.SPLITS]
        assert sum(map(len, found)) == len(set(raw[f"{kind}_source"]))  # each photo in exactly one split
    n = [len(loaded[f"{s}_neg"]) for s in data.SPLITS]
    assert n[0] > n[1] and n[0] > n[2] and sum(n) == 90


def test_inria_folder_errors_name_the_problem(tiny, tmp_path, capsys):
    arrays = data.load_npz(tiny[0])
    with pytest.raises(data.DatasetError, match="no such folder"):
        data.load_inria_folder(tmp_path / "missing")
    (tmp_path / "empty" / "pos").mkdir(parents=True)
    (tmp_path / "empty" / "neg").mkdir()
    with pytest.raises(data.DatasetError, match="pos: no images"):
        data.load_inria_folder(tmp_path / "empty")
    folder = _inria_folder(tmp_path / "a", arrays)
    cv2.imwrite(str(folder / "neg" / "tiny.png"), np.zeros((100, 50, 3), np.uint8))
    with pytest.raises(data.DatasetError, match=r"tiny.png: 50x100 px is smaller than a 64x128 window"):
        data.load_inria_folder(folder)
    folder = _inria_folder(tmp_path / "b", arrays)
    (folder / "pos" / "crop999999a.png").write_bytes(b"not a png")
    with pytest.raises(data.DatasetError, match="crop999999a.png: not a readable image"):
        data.load_inria_folder(folder)
    folder = _inria_folder(tmp_path / "c", arrays)
    cv2.imwrite(str(folder / "pos" / "crop999999a.png"), np.zeros((120, 60, 3), np.uint8))
    assert main(["data", "pedestrians", "--from-inria", str(folder), "--out", str(tmp_path / "c.npz")]) == 2
    err = capsys.readouterr().err
    assert "crop999999a.png: positive crop is 60x120 px, expected 64x128" in err and "Traceback" not in err
    assert not (tmp_path / "c.npz").exists()


def test_source_photo_drops_the_trailing_letter():
    assert data.source_photo("pos/crop001001a.png") == data.source_photo("crop001001b.png") == "crop001001"
    assert data.source_photo("person_and_bike_026a.png") == "person_and_bike_026"
    assert json.loads(json.dumps(data.sizes(0.5)))["train"] == [1000, 2000]
