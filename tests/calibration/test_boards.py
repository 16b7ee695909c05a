"""boards.py: the synthetic chessboards, against the generator's ground truth (same seed, same bytes)."""

import filecmp

import numpy as np
import pytest

from hw2lib.calibration import boards as cb
from hw2lib.calibration import corners as cn
from hw2lib.paths import CHESSBOARDS_DIR


def test_committed_set_regenerates_byte_for_byte(tmp_path):
    result = cb.write_dataset(seed=0, out_dir=tmp_path)
    committed = sorted(p.name for p in CHESSBOARDS_DIR.iterdir())
    assert sorted(p.name for p in tmp_path.iterdir()) == committed
    different = [name for name in committed if not filecmp.cmp(tmp_path / name, CHESSBOARDS_DIR / name, shallow=False)]
    assert not different, f"regenerating with seed 0 changed {different}"
    assert result["files"] == len(committed) - 2 and result["dir"] == str(tmp_path)


def test_committed_set_is_as_specified(truth):
    files = sorted(CHESSBOARDS_DIR.glob("board_*.png"))
    assert 20 <= len(files) <= 25
    assert sum(f.stat().st_size for f in files) < 4 * 2**20
    image = cn.read_grey(files[0])
    assert image.shape == (480, 640)
    K = truth["K"]
    assert K[0, 0] != K[1, 1] and abs(K[0, 2] - 319.5) > 3 and abs(K[1, 2] - 239.5) > 3
    assert truth["corners"] == [7, 9] and truth["square"] == 0.0205


def test_other_seed_gives_other_images(tmp_path):
    cb.write_dataset(seed=1, out_dir=tmp_path, n_views=1)
    assert not filecmp.cmp(tmp_path / "board_01.png", CHESSBOARDS_DIR / "board_01.png", shallow=False)


def test_set_contains_upside_down_boards(truth):
    # in-plane angle of the world X axis in the image: beyond 90 degrees the board is upside down
    angles = [np.degrees(np.arctan2(*(v["corners_px"][6] - v["corners_px"][0])[::-1])) for v in truth["views"]]
    assert sum(abs(a) > 90 for a in angles) >= 4


@pytest.mark.parametrize("n_cols,n_rows,square,n_views", [(6, 5, 0.025, 3), (8, 6, 0.02, 3), (8, 8, 0.02, 4),
                                                           (6, 6, 0.025, 4)])
def test_any_board_size_renders_and_detects(tmp_path, n_cols, n_rows, square, n_views):
    """Square boards look the same turned by 90 degrees: the marker picks one of four rotations."""
    cb.write_dataset(seed=3, out_dir=tmp_path, n_views=n_views, n_cols=n_cols, n_rows=n_rows, square=square)
    truth = cb.load_ground_truth(tmp_path)
    det = cn.detect_folder(tmp_path, n_cols, n_rows)
    assert len(det.corners) == n_views and set(det.orientation) == {"marker"}
    for f, c in zip(det.files, det.corners, strict=True):
        view = next(v for v in truth["views"] if v["file"] == f.name)
        assert np.abs(c - view["corners_px"]).max() < 1.5, f.name
