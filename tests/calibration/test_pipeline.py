"""pipeline.py: `calibrate` end to end (closed form, refinement, outliers, refusals) against the
generator's ground truth, injected noise, and OpenCV on the real Astra set."""

import cv2
import numpy as np
import pytest

from hw2lib import calibration as cal
from hw2lib.calibration import corners as cn

N_COLS, N_ROWS, SQUARE = 7, 9, 0.0205


def test_synthetic_set_meets_the_accuracy_bar(truth, detections, calibration):
    K, A = truth["K"], calibration.A
    assert abs(A[0, 0] / K[0, 0] - 1) < 0.005 and abs(A[1, 1] / K[1, 1] - 1) < 0.005
    assert np.hypot(*(A[:2, 2] - K[:2, 2])) < 2.0
    assert abs(calibration.dist_k[0] - truth["dist_k"][0]) < 0.01
    assert not calibration.outliers and len(calibration.used) == len(truth["views"])
    # the refined RMS is the corner noise actually present (detected minus true corners)
    by_name = {v["file"]: v["corners_px"] for v in truth["views"]}
    noise = cal.rms(np.array([c - by_name[f.name] for f, c in zip(detections.files, detections.corners,
                                                                  strict=True)]))
    assert abs(calibration.rms_px / noise - 1) < 0.10, (calibration.rms_px, noise)
    assert calibration.rms_px < calibration.rms_px_closed_form
    # the handout's sanity checks on the closed form: |gamma| << alpha, principal point near the centre
    assert abs(calibration.A_closed[0, 1]) < 0.02 * calibration.A_closed[0, 0]
    assert np.hypot(calibration.A_closed[0, 2] - 320, calibration.A_closed[1, 2] - 240) < 40


@pytest.mark.parametrize("sigma", [0.2, 0.5])
def test_refined_rms_equals_injected_corner_noise(truth, sigma):
    """Exact corners plus N(0, sigma^2) per coordinate: maximum likelihood leaves residuals of the
    noise's size (slightly less: sqrt(1 - parameters / measurements))."""
    rng = np.random.default_rng(11)
    noise = [rng.normal(0, sigma, size=v["corners_px"].shape) for v in truth["views"]]
    corners = [v["corners_px"] + e for v, e in zip(truth["views"], noise, strict=True)]
    c = cal.calibrate(corners, N_COLS, N_ROWS, SQUARE, (640, 480))
    assert abs(c.rms_px / cal.rms(np.array(noise)) - 1) < 0.10
    assert abs(c.A[0, 0] / truth["K"][0, 0] - 1) < 0.005 and abs(c.A[1, 1] / truth["K"][1, 1] - 1) < 0.005
    assert abs(c.dist_k[0] - truth["dist_k"][0]) < 0.01 + 0.03 * sigma


def test_given_k_is_held(detections):
    c = cal.calibrate(detections.corners, N_COLS, N_ROWS, SQUARE, detections.image_size,
                      dist_k=cal.HANDOUT_DIST_K)
    np.testing.assert_array_equal(c.dist_k, cal.HANDOUT_DIST_K)
    assert not c.estimated_k


def test_misdetected_board_is_flagged_and_left_out(truth, detections):
    corners = [c.copy() for c in detections.corners]
    bad = 5
    grid = corners[bad].reshape(N_ROWS, N_COLS, 2)
    corners[bad] = grid[[0, 1, 2, 3, 5, 4, 6, 7, 8]].reshape(-1, 2)  # two rows swapped
    c = cal.calibrate(corners, N_COLS, N_ROWS, SQUARE, detections.image_size)
    assert [o["index"] for o in c.outliers] == [bad] and bad not in c.used
    assert "outlier" in c.outliers[0]["reason"]
    assert c.per_image_rms[bad] > 5 * np.median(c.per_image_rms)
    assert abs(c.A[0, 0] / truth["K"][0, 0] - 1) < 0.005
    kept = cal.calibrate(corners, N_COLS, N_ROWS, SQUARE, detections.image_size, outliers=None)
    assert kept.rms_px > 3 * c.rms_px  # what using it silently would have cost


def test_degenerate_views_are_refused(truth, grid):
    P = np.column_stack([*grid, np.zeros(len(grid[0]))])
    rng = np.random.default_rng(2)
    corners = []
    for psi in np.linspace(0, 3, 6):  # boards parallel to the image plane, turned and moved
        t = np.array([rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), rng.uniform(0.3, 0.5)])
        uv, _ = cv2.projectPoints(P, np.array([0.0, 0.0, psi]), t, truth["K"], np.r_[truth["dist_k"], 0, 0, 0])
        corners.append(uv.reshape(-1, 2) + rng.normal(0, 0.05, (63, 2)))
    with pytest.raises(cal.CalibrationError, match="parallel to the image plane"):
        cal.calibrate(corners, N_COLS, N_ROWS, SQUARE, (640, 480))
    with pytest.raises(cal.CalibrationError, match="at least 3"):
        cal.calibrate([v["corners_px"] for v in truth["views"][:2]], N_COLS, N_ROWS, SQUARE, (640, 480))
    with pytest.raises(cal.CalibrationError, match="expected 7x9"):
        cal.calibrate([c[:60] for c in corners], N_COLS, N_ROWS, SQUARE, (640, 480))


def test_astra_set_matches_opencv(shared_data):
    det = cn.detect_folder(shared_data("astra_23"))
    ours = cal.calibrate(det.corners, N_COLS, N_ROWS, SQUARE, det.image_size)
    obj = np.zeros((63, 3), np.float32)
    obj[:, :2] = np.mgrid[0:7, 0:9].T.reshape(-1, 2) * SQUARE
    rms_cv, K_cv, dist_cv, _, _ = cv2.calibrateCamera(
        [obj] * len(det.corners), [c.astype(np.float32).reshape(-1, 1, 2) for c in det.corners], (640, 480),
        None, None, flags=cv2.CALIB_FIX_K3 | cv2.CALIB_ZERO_TANGENT_DIST)
    assert len(ours.used) == 23 and not ours.outliers
    assert ours.rms_px <= 1.01 * rms_cv
    for (i, j) in [(0, 0), (1, 1), (0, 2), (1, 2)]:
        assert abs(ours.A[i, j] / K_cv[i, j] - 1) < 0.01
    # the original course's calibration of this camera: fx ~ 502, fy ~ 468, cx ~ 311, cy ~ 243
    assert abs(ours.A[0, 0] - 502) < 5 and abs(ours.A[1, 1] - 468) < 5
    # the handout's sanity checks on the closed form (the refined A has zero skew by construction)
    assert abs(ours.A_closed[0, 1]) < 0.02 * ours.A_closed[0, 0]
    assert np.hypot(ours.A_closed[0, 2] - 319.5, ours.A_closed[1, 2] - 239.5) < 40


def _handout_functions_called(run) -> set:
    """The names of zhang.py's functions (the student file) that `run()` calls, recognised by their
    code objects, so whichever way a module imported them counts."""
    import sys

    from hw2lib.calibration import zhang

    codes = {f.__code__: name for name, f in vars(zhang).items()
             if getattr(f, "__module__", None) == zhang.__name__ and hasattr(f, "__code__")}
    seen = set()

    def profile(frame, event, arg):
        if event == "call" and frame.f_code in codes:
            seen.add(codes[frame.f_code])

    sys.setprofile(profile)
    try:
        run()
    finally:
        sys.setprofile(None)
    return seen


def test_the_cli_pipeline_and_figures_go_through_the_handouts_functions(tmp_path, capsys, truth):
    """`hw2 calibrate` (detection, `calibrate`, the YAML) and Figures 2-3 call the student's functions,
    so a student's solution changes them all (and the handout's stubs stop them)."""
    import shutil

    import matplotlib.pyplot as plt

    from hw2lib.calibration import plots as cp
    from hw2lib.cli import main
    from hw2lib.paths import CHESSBOARDS_DIR

    for view in truth["views"][:5]:
        shutil.copy(CHESSBOARDS_DIR / view["file"], tmp_path)
    cli = _handout_functions_called(lambda: main(["calibrate", "--images", str(tmp_path), "--json",
                                                  "--yaml", str(tmp_path / "cam.yaml")]))
    capsys.readouterr()
    assert (tmp_path / "cam.yaml").exists()
    assert cli >= {"genCornerCoordinates", "estimateHomography", "getCameraIntrinsics", "getExtrinsics",
                   "transformWorld2NormImageUndist", "transformWorld2PixImageDist", "writeCalibrationYaml"}, cli
    X, Y = cal.genCornerCoordinates(N_COLS, N_ROWS, SQUARE)
    v = truth["views"][0]
    uv = v["corners_px"]

    def figures():
        plt.close(cp.plotBoardPixImages([uv[:, 0]], [uv[:, 1]], X, Y, [v["R"]], [v["t"]], truth["K"], truth["dist_k"]))
        plt.close(cp.plotBoardLocations([v["R"]], [v["t"]], N_COLS, N_ROWS, SQUARE))

    assert _handout_functions_called(figures) >= {"transformWorld2PixImageUndist", "transformWorld2PixImageDist",
                                                  "genCornerCoordinates"}
