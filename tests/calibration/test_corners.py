"""corners.py: corner detection and ordering, against the generator's ground truth and the real
Astra set; bad input named."""

import cv2
import numpy as np
import pytest

from hw2lib.calibration import boards as cb
from hw2lib.calibration import corners as cn
from hw2lib.paths import CHESSBOARDS_DIR


def test_every_board_found_and_ordered_as_the_world_grid(truth, detections):
    assert not detections.skipped and len(detections.files) == len(truth["views"])
    assert set(detections.orientation) == {"marker"}
    by_name = {v["file"]: v for v in truth["views"]}
    errors = np.array([c - by_name[f.name]["corners_px"] for f, c in zip(detections.files, detections.corners,
                                                                         strict=True)])
    # a wrong order would put corners a square (10+ px) away; the render's blur, noise and compression make
    # the corners about as noisy as a real camera's: 0.15-0.3 px RMS
    assert np.abs(errors).max() < 1.5
    assert 0.15 < np.sqrt(np.mean(np.sum(errors ** 2, axis=2))) < 0.3


def test_order_holds_when_the_image_is_turned_round(truth):
    view = truth["views"][0]
    image = cn.read_grey(CHESSBOARDS_DIR / view["file"])
    turned = np.ascontiguousarray(image[::-1, ::-1])  # 180 degrees: (u, v) -> (w-1-u, h-1-v)
    corners, how = cn.find_corners(turned)
    expected = np.array([639, 479]) - view["corners_px"]
    assert how == "marker"
    assert np.abs(corners - expected).max() < 1.5


def test_opencv_order_is_reversed_to_right_handed(truth):
    view = truth["views"][1]
    image = cn.read_grey(CHESSBOARDS_DIR / view["file"])
    grid = view["corners_px"].reshape(9, 7, 2)
    for scrambled in (grid[:, ::-1], grid[::-1, :], grid[::-1, ::-1]):
        corners, how = cn.order_corners(scrambled.reshape(-1, 2), 7, 9, image)
        np.testing.assert_allclose(corners, view["corners_px"])


def test_square_board_any_rotation_is_put_right(tmp_path):
    cb.write_dataset(seed=5, out_dir=tmp_path, n_views=1, n_cols=7, n_rows=7, square=0.02)
    view = cb.load_ground_truth(tmp_path)["views"][0]
    image = cn.read_grey(tmp_path / view["file"])
    grid = view["corners_px"].reshape(7, 7, 2)
    for q in range(4):
        for g in (np.rot90(grid, q), np.rot90(grid, q)[:, ::-1]):
            corners, how = cn.order_corners(np.ascontiguousarray(g).reshape(-1, 2), 7, 7, image)
            assert how == "marker"
            np.testing.assert_allclose(corners, view["corners_px"])


def test_astra_boards_all_found_right_handed(shared_data):
    det = cn.detect_folder(shared_data("astra_23"))
    assert len(det.files) == 23 and not det.skipped
    assert set(det.orientation) == {"unmarked"}
    for c in det.corners:
        g = c.reshape(9, 7, 2)
        dX, dY = g[0, -1] - g[0, 0], g[-1, 0] - g[0, 0]
        assert dX[0] * dY[1] - dX[1] * dY[0] > 0


def test_bad_inputs_name_the_file(tmp_path):
    with pytest.raises(cb.ChessboardError, match="no images"):
        cn.detect_folder(tmp_path)
    with pytest.raises(cb.ChessboardError, match="not a folder"):
        cn.detect_folder(tmp_path / "missing")
    (tmp_path / "broken.png").write_bytes(b"not a png")
    with pytest.raises(cb.ChessboardError, match=r"none of the 1 image files is a readable image \(broken.png\)"):
        cn.detect_folder(tmp_path)
    (tmp_path / "broken.png").unlink()
    cv2.imwrite(str(tmp_path / "a.png"), np.full((480, 640), 128, np.uint8))
    cv2.imwrite(str(tmp_path / "b.png"), np.full((240, 320), 128, np.uint8))
    with pytest.raises(cb.ChessboardError, match=r"b.png: image is 320x240 but a.png is 640x480"):
        cn.detect_folder(tmp_path)
    (tmp_path / "b.png").unlink()
    det = cn.detect_folder(tmp_path)
    assert det.skipped == [{"file": "a.png", "reason": "chessboard not found (7x9 inner corners)"}]


def test_unreadable_file_is_skipped_not_fatal(tmp_path):
    import shutil

    for f in sorted(CHESSBOARDS_DIR.glob("board_*.png"))[:3]:
        shutil.copy(f, tmp_path)
    (tmp_path / "a.png").write_text("this is a text file, not an image\n")
    det = cn.detect_folder(tmp_path)
    assert det.n_images == 4 and [f.name for f in det.files] == ["board_01.png", "board_02.png", "board_03.png"]
    assert det.skipped == [{"file": "a.png", "reason": "not a readable image"}]
    assert det.image_size == (640, 480)


def test_misassembled_grid_falls_back_to_the_sector_based_detector(truth, monkeypatch):
    """findChessboardCorners sometimes returns a grid with a corner taken from the wrong square (seen on
    small, steeply tilted, noisy boards): `grid_misfit` notices, findChessboardCornersSB is tried."""
    view = truth["views"][4]
    image = cn.read_grey(CHESSBOARDS_DIR / view["file"])
    assert cn.grid_misfit(view["corners_px"], 7, 9) < 0.1
    wrong = view["corners_px"].copy()
    wrong[[10, 17]] = wrong[[17, 10]]  # two corners of neighbouring rows swapped
    assert cn.grid_misfit(wrong, 7, 9) > 0.5
    monkeypatch.setattr(cn.cv2, "findChessboardCorners",
                        lambda *a, **k: (True, wrong.astype(np.float32).reshape(-1, 1, 2)))
    corners, how = cn.find_corners(image)
    assert how == "marker" and np.abs(corners - view["corners_px"]).max() < 1.5
    monkeypatch.setattr(cn.cv2, "findChessboardCornersSB", lambda *a, **k: (False, None))
    assert cn.find_corners(image) == (None, "chessboard not found")
