"""undistort.py: image resampling, undistort_points and line_fit against cv2.undistort,
cv2.undistortPoints and the forward model."""

import cv2
import numpy as np

from hw2lib import calibration as cal
from hw2lib import camera
from hw2lib.calibration import corners as cn
from hw2lib.calibration import undistort as und
from hw2lib.paths import CHESSBOARDS_DIR

N_COLS, N_ROWS, SQUARE = 7, 9, 0.0205


def test_undistortion_matches_cv2(truth, calibration):
    image = cn.read_grey(CHESSBOARDS_DIR / truth["views"][2]["file"])
    A, k = calibration.A, calibration.dist_k
    for A_new in (None, und.ideal_camera(A, (640, 480))):
        ours = und.undistort_image(image, A, k, A_new).astype(float)
        ref = cv2.undistort(image, A, np.r_[k, 0, 0, 0], None, A if A_new is None else A_new).astype(float)
        map_u, map_v = und.undistortion_map(A, k, (640, 480), A_new)
        inner = (map_u > 2) & (map_v > 2) & (map_u < 637) & (map_v < 477)
        assert inner.mean() > 0.8
        assert np.abs(ours - ref)[inner].mean() < 1.0


def test_undistort_with_k_zero_and_the_same_a_is_the_identity(calibration):
    rng = np.random.default_rng(3)
    A = calibration.A
    grey = rng.integers(0, 256, size=(480, 640), dtype=np.uint8)
    np.testing.assert_array_equal(und.undistort_image(grey, A, [0.0, 0.0]), grey)  # last row, column too
    colour = rng.integers(0, 256, size=(480, 640, 3), dtype=np.uint8)
    np.testing.assert_array_equal(und.undistort_image(colour, A, [0.0, 0.0]), colour)
    real = rng.uniform(0, 1, size=(48, 64))
    A_small = np.array([[60.0, 0.0, 31.2], [0.0, 55.0, 24.7], [0.0, 0.0, 1.0]])
    np.testing.assert_array_equal(und.undistort_image(real, A_small, [0.0, 0.0]), real)


def test_undistort_points_inverts_the_map_and_matches_cv2(truth, calibration):
    A, k = calibration.A, calibration.dist_k
    corners = truth["views"][3]["corners_px"]
    ours = und.undistort_points(corners, A, k)
    ref = cv2.undistortPoints(corners.reshape(-1, 1, 2), A, np.r_[k, 0, 0, 0], P=A).reshape(-1, 2)
    np.testing.assert_allclose(ours, ref, atol=1e-6)
    # sending the undistorted point back through the forward model gives the original pixel
    y = (ours[:, 1] - A[1, 2]) / A[1, 1]
    x = (ours[:, 0] - A[0, 2]) / A[0, 0]
    xd, yd = camera.distort(x, y, k)
    np.testing.assert_allclose(np.column_stack([A[0, 0] * xd + A[0, 2], A[1, 1] * yd + A[1, 2]]), corners,
                               atol=1e-8)


def test_undistortion_straightens_the_board(truth, calibration):
    """Lines are straight again after undistortion with A and k: the corners found in the undistorted
    image fit one homography (a pinhole view of a plane), those of the original do not."""
    X, Y = cal.genCornerCoordinates(N_COLS, N_ROWS, SQUARE)

    def homography_misfit(image):
        corners, _ = cn.find_corners(image)
        H = cal.estimateHomography(corners[:, 0], corners[:, 1], X, Y)
        p = np.column_stack([X, Y, np.ones_like(X)]) @ H.T
        return cal.rms(p[:, :2] / p[:, 2:] - corners)

    image = cn.read_grey(CHESSBOARDS_DIR / truth["views"][14]["file"])  # a large board, much distorted
    straight = und.undistort_image(image, calibration.A, calibration.dist_k)
    before, after = homography_misfit(image), homography_misfit(straight)
    # after: only the corner noise is left (about 0.2 px RMS on this set, a little less after the fit)
    assert before > 0.25 and after < 0.2 and after < before / 2.5
