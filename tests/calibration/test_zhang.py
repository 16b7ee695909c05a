"""The handout's functions of Problem 1 (zhang.py, the student file) against the generator's ground
truth, OpenCV and hw2lib.camera."""

import cv2
import numpy as np
import pytest
import yaml

from hw2lib import calibration as cal
from hw2lib import camera
from hw2lib.calibration import corners as cn
from hw2lib.calibration import undistort as und
from hw2lib.paths import CHESSBOARDS_DIR


def _cv_project(X, Y, R, t, K, dist_k):
    rvec, _ = cv2.Rodrigues(R)
    P = np.column_stack([X, Y, np.zeros_like(X)])
    uv, _ = cv2.projectPoints(P, rvec, t, K, np.r_[dist_k, 0, 0, 0])
    return uv.reshape(-1, 2)


def test_forward_model_matches_opencv(truth, grid):
    X, Y = grid
    for view in truth["views"]:
        u, v = cal.transformWorld2PixImageDist(X, Y, 0.0, view["R"], view["t"], truth["K"], truth["dist_k"])
        np.testing.assert_allclose(np.column_stack([u, v]), view["corners_px"], atol=1e-8)
        u0, v0 = cal.transformWorld2PixImageUndist(X, Y, 0.0, view["R"], view["t"], truth["K"])
        ref = _cv_project(X, Y, view["R"], view["t"], truth["K"], [0, 0])
        np.testing.assert_allclose(np.column_stack([u0, v0]), ref, atol=1e-8)


def test_closed_form_is_exact_on_noiseless_pinhole_corners(truth, grid):
    """Without noise and distortion, App. A-C recover A, R and t exactly; a skew is recovered too."""
    X, Y = grid
    K = truth["K"].copy()
    K[0, 1] = 1.5
    views = truth["views"]
    M = np.column_stack([X, Y, np.ones_like(X)])
    pix = []
    for v in views:  # m ~ A [r1 r2 t] M (cv2.projectPoints ignores a skew)
        m = M @ (K @ np.column_stack([v["R"][:, 0], v["R"][:, 1], v["t"]])).T
        pix.append(m[:, :2] / m[:, 2:])
    H = [cal.estimateHomography(p[:, 0], p[:, 1], X, Y) for p in pix]
    for h, v in zip(H, views, strict=True):
        H_true = K @ np.column_stack([v["R"][:, 0], v["R"][:, 1], v["t"]])
        np.testing.assert_allclose(h, H_true / H_true[2, 2], rtol=1e-7, atol=1e-9)
    A = cal.getCameraIntrinsics(H, (640, 480))
    np.testing.assert_allclose(A, K, atol=1e-6)
    for h, v in zip(H, views, strict=True):
        R, t = cal.getExtrinsics(h, A)
        np.testing.assert_allclose(R, v["R"], atol=1e-8)
        np.testing.assert_allclose(t, v["t"], atol=1e-9)


def test_extrinsics_project_a_noisy_homography_onto_a_rotation(truth):
    rng = np.random.default_rng(5)
    v = truth["views"][0]
    H = truth["K"] @ np.column_stack([v["R"][:, 0], v["R"][:, 1], v["t"]])
    H_noisy = H * (1 + 0.01 * rng.normal(size=(3, 3)))  # [r1 r2 r1 x r2] is then not a rotation
    Rq, _ = cal.getExtrinsics(H_noisy, truth["K"])
    np.testing.assert_allclose(Rq.T @ Rq, np.eye(3), atol=1e-12)
    assert np.linalg.det(Rq) > 0 and np.linalg.norm(Rq - v["R"]) < 0.05


@pytest.mark.parametrize("dist_k", [(0.0, 0.0), (0.12, -0.03)])
def test_the_handouts_projections_agree_with_the_camera_model(truth, grid, dist_k):
    """The student's transformWorld2... against hw2lib.camera (itself checked against cv2.projectPoints)."""
    X, Y = grid
    A = np.array([[505.0, 1.2, 322.0], [0.0, 470.0, 241.0], [0.0, 0.0, 1.0]])  # with a skew
    P = np.column_stack([X, Y, np.zeros_like(X)])
    for v in truth["views"][:5]:
        R, t = v["R"], v["t"]
        Pc = camera.to_camera(P, R, t)
        x, y = cal.transformWorld2NormImageUndist(X, Y, 0.0, R, t)
        np.testing.assert_allclose(np.column_stack([x, y]), Pc[:, :2] / Pc[:, 2:], atol=1e-12)
        np.testing.assert_allclose(np.column_stack(cal.transformWorld2NormImageDist(X, Y, 0.0, R, t, dist_k)),
                                   np.column_stack(camera.distort(x, y, dist_k)), atol=1e-12)
        np.testing.assert_allclose(np.column_stack(cal.transformWorld2PixImageUndist(X, Y, 0.0, R, t, A)),
                                   camera.project(P, R, t, A), atol=1e-9)
        np.testing.assert_allclose(np.column_stack(cal.transformWorld2PixImageDist(X, Y, 0.0, R, t, A, dist_k)),
                                   camera.project(P, R, t, A, dist_k), atol=1e-9)


def test_figure_4_triple_is_original_a_only_and_cv2_undistort(truth, calibration):
    """The handout's Figure 4 resamples into the same camera A (cv2.undistort's default): with k = 0
    that is the original image, pixel for pixel; with k it is cv2.undistort(image, A, k)."""
    image = cn.read_grey(CHESSBOARDS_DIR / truth["views"][14]["file"])
    A, k = calibration.A, calibration.dist_k
    original, a_only, a_and_k = cal.undistortImages([image], A, k)[0]
    assert original is image
    np.testing.assert_array_equal(a_only, image)
    ref = cv2.undistort(image, A, np.r_[k, 0, 0, 0]).astype(float)
    map_u, map_v = und.undistortion_map(A, k, (640, 480))
    inner = (map_u > 2) & (map_v > 2) & (map_u < 637) & (map_v < 477)
    assert inner.mean() > 0.8
    assert np.abs(a_and_k.astype(float) - ref)[inner].mean() < 1.0


def test_yaml_round_trips(tmp_path, calibration):
    path = tmp_path / "camera.yaml"
    text = cal.writeCalibrationYaml(calibration.A, calibration.dist_k, (640, 480), path, camera_name="astra")
    d = yaml.safe_load(path.read_text())
    assert text == path.read_text()
    assert d["image_width"] == 640 and d["image_height"] == 480 and d["camera_name"] == "astra"
    assert d["distortion_model"] == "plumb_bob"
    assert d["camera_matrix"]["rows"] == 3 and d["camera_matrix"]["cols"] == 3
    np.testing.assert_array_equal(np.reshape(d["camera_matrix"]["data"], (3, 3)), calibration.A)
    assert d["distortion_coefficients"]["data"] == [*calibration.dist_k.tolist(), 0.0, 0.0, 0.0]
    assert d["rectification_matrix"]["data"] == np.eye(3).ravel().tolist()
    np.testing.assert_array_equal(np.reshape(d["projection_matrix"]["data"], (3, 4))[:, :3], calibration.A)
    A, k, size, name = und.read_calibration_yaml(path)
    np.testing.assert_array_equal(A, calibration.A)
    np.testing.assert_array_equal(k, calibration.dist_k)
    assert size == (640, 480) and name == "astra"
