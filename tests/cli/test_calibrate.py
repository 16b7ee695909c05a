"""`hw2 calibrate`: the JSON it prints, the YAML it writes, and its messages for bad input."""

import json
import shutil
import subprocess
import sys

import cv2
import numpy as np
import pytest
import yaml

from hw2lib.calibration import boards as cb
from hw2lib.cli import main
from hw2lib.paths import CHESSBOARDS_DIR

KEYS = {"n_images", "n_used", "skipped", "image_size", "K", "k", "rms_px", "rms_px_closed_form", "per_image_rms",
        "seconds"}


def run_json(capsys, *argv):
    status = main(["calibrate", *argv, "--json"])
    out = capsys.readouterr()
    return status, json.loads(out.out), out.err


@pytest.fixture(scope="module")
def truth():
    return cb.load_ground_truth(CHESSBOARDS_DIR)


def test_default_run_on_the_committed_set(capsys, truth, tmp_path):
    status, result, _ = run_json(capsys, "--yaml", str(tmp_path / "cam.yaml"))
    assert status == 0 and KEYS <= set(result)
    assert result["n_images"] == result["n_used"] == len(truth["views"]) and result["skipped"] == []
    assert result["image_size"] == [640, 480]
    K, K_true = np.array(result["K"]), truth["K"]
    assert abs(K[0, 0] / K_true[0, 0] - 1) < 0.005 and abs(K[1, 1] / K_true[1, 1] - 1) < 0.005
    assert np.hypot(*(K[:2, 2] - K_true[:2, 2])) < 2
    assert abs(result["k"][0] - truth["dist_k"][0]) < 0.01
    assert len(result["per_image_rms"]) == len(result["files"]) == result["n_used"]
    assert result["rms_px"] < result["rms_px_closed_form"]
    assert np.sqrt(np.mean(np.square(result["per_image_rms"]))) == pytest.approx(result["rms_px"], rel=1e-9)
    d = yaml.safe_load((tmp_path / "cam.yaml").read_text())
    assert d["camera_matrix"]["data"] == [x for row in result["K"] for x in row]
    assert d["distortion_coefficients"]["data"][:2] == result["k"]


def test_given_k_and_human_output(capsys):
    status, result, _ = run_json(capsys, "--k", "0.15,0.01")
    assert status == 0 and result["k"] == [0.15, 0.01] and result["k_estimated"] is False
    assert main(["calibrate", "--estimate-k"]) == 0
    text = capsys.readouterr().out
    assert "20 of 20 views used" in text and "RMS reprojection error" in text


def test_console_script_prints_one_json_object():
    hw2 = shutil.which("hw2") or str(__import__("pathlib").Path(sys.executable).parent / "hw2")
    proc = subprocess.run([hw2, "calibrate", "--json"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert KEYS <= set(json.loads(proc.stdout))


def test_other_board_and_square_size(capsys, tmp_path):
    cb.write_dataset(seed=4, out_dir=tmp_path, n_views=6, n_cols=6, n_rows=5, square=0.025)
    truth = cb.load_ground_truth(tmp_path)
    status, result, _ = run_json(capsys, "--images", str(tmp_path), "--corners", "6x5", "--square", "0.025")
    assert status == 0 and result["n_used"] == 6
    assert abs(result["K"][0][0] / truth["K"][0, 0] - 1) < 0.01
    assert abs(result["K"][1][1] / truth["K"][1, 1] - 1) < 0.01


def test_boards_not_found_are_skipped_and_named(capsys, tmp_path):
    for f in sorted(CHESSBOARDS_DIR.glob("board_*.png"))[:5]:
        shutil.copy(f, tmp_path)
    cv2.imwrite(str(tmp_path / "wall.png"), np.full((480, 640), 90, np.uint8))
    status, result, _ = run_json(capsys, "--images", str(tmp_path))
    assert status == 0 and result["n_images"] == 6 and result["n_used"] == 5
    assert result["skipped"] == [{"file": "wall.png", "reason": "chessboard not found (7x9 inner corners)"}]
    status, result, _ = run_json(capsys, "--images", str(tmp_path), "--corners", "6x8")
    assert status == 2 and "at least 3" in result["error"] and "board_01.png" in result["error"]


def test_bad_folders_give_one_clear_line(capsys, tmp_path):
    cases = []
    cases.append((tmp_path / "missing", "not a folder"))
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "notes.txt").write_text("no images here")
    cases.append((empty, "no images found"))
    broken = tmp_path / "broken"
    broken.mkdir()
    shutil.copy(CHESSBOARDS_DIR / "board_01.png", broken)
    (broken / "board_02.png").write_bytes(b"\x89PNG not really")
    cases.append((broken, "only 1 of 2 images have a usable 7x9 board; at least 3 are needed. "
                          "Skipped: board_02.png (not a readable image)"))
    sizes = tmp_path / "sizes"
    sizes.mkdir()
    shutil.copy(CHESSBOARDS_DIR / "board_01.png", sizes)
    cv2.imwrite(str(sizes / "board_02.png"), np.zeros((240, 320), np.uint8))
    cases.append((sizes, "board_02.png: image is 320x240 but board_01.png is 640x480"))
    for folder, message in cases:
        assert main(["calibrate", "--images", str(folder)]) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and err.startswith("hw2 calibrate: error:") and message in err, err


def test_bad_flags(capsys):
    for argv, message in [(["--corners", "7by9"], "--corners '7by9'"), (["--k", "0.1"], "--k '0.1'"),
                          (["--square", "-1"], "--square -1"),
                          (["--square", "inf"], "--square inf: the square side must be a finite positive"),
                          (["--square", "nan"], "--square nan: the square side must be a finite positive"),
                          (["--k", "nan,0"], "--k 'nan,0': k1 and k2 must be finite numbers"),
                          (["--k", "inf,0"], "--k 'inf,0': k1 and k2 must be finite numbers"),
                          (["--k", "0,-inf"], "--k '0,-inf': k1 and k2 must be finite numbers")]:
        assert main(["calibrate", *argv]) == 2
        err = capsys.readouterr().err.strip()
        assert message in err and err.count("\n") == 0 and "Traceback" not in err, err


def test_unreadable_file_among_good_boards_is_skipped(capsys, tmp_path):
    for f in sorted(CHESSBOARDS_DIR.glob("board_*.png"))[:4]:
        shutil.copy(f, tmp_path)
    (tmp_path / "a.png").write_text("not an image\n")
    status, result, _ = run_json(capsys, "--images", str(tmp_path))
    assert status == 0 and result["n_images"] == 5 and result["n_used"] == 4
    assert result["skipped"] == [{"file": "a.png", "reason": "not a readable image"}]
    for f in sorted(tmp_path.glob("board_*.png"))[2:]:
        f.unlink()
    status, result, _ = run_json(capsys, "--images", str(tmp_path))
    assert status == 2 and "only 2 of 3 images" in result["error"] and "at least 3" in result["error"]
    assert "a.png (not a readable image)" in result["error"]


def test_parallel_boards_are_degenerate(capsys, tmp_path):
    rng = np.random.default_rng(0)
    rays = cb._subsample_rays(cb.K_TRUE, cb.DIST_K_TRUE, cb.IMAGE_SIZE, 1)
    centre = np.array([3 * cb.SQUARE, 4 * cb.SQUARE, 0])
    for i, psi in enumerate([0.2, 1.4, 2.9, -2.0]):
        R = cv2.Rodrigues(np.array([0.0, 0.0, psi]))[0]
        t = np.array([0.02 * (i - 1.5), 0.01 * (-1) ** i, 0.32]) - R @ centre
        cv2.imwrite(str(tmp_path / f"flat_{i}.png"), cb.render_view(R, t, rays, rng))
    status, result, _ = run_json(capsys, "--images", str(tmp_path))
    assert status == 2 and "parallel to the image plane" in result["error"]


def test_astra_set_through_the_cli(capsys, shared_data):
    status, result, _ = run_json(capsys, "--images", str(shared_data("astra_23")))
    assert status == 0 and result["n_used"] == 23 and result["skipped"] == []
    assert abs(result["K"][0][0] - 502) < 5 and abs(result["K"][1][1] - 468) < 5
