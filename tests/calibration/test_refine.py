"""refine.py: k by linear least squares (Zhang Sec. 3.3), the rotation update, and the analytic Jacobian
of the maximum-likelihood refinement (Sec. 3.4), against ground truth, OpenCV and finite differences."""

import cv2
import numpy as np
import pytest

from hw2lib.calibration import refine


def test_radial_distortion_least_squares_is_exact_given_the_rest(truth, grid):
    X, Y = grid
    views = truth["views"]
    u = [v["corners_px"][:, 0] for v in views]
    w = [v["corners_px"][:, 1] for v in views]
    k = refine.estimate_radial_distortion(u, w, X, Y, truth["K"], [v["R"] for v in views], [v["t"] for v in views])
    np.testing.assert_allclose(k, truth["dist_k"], atol=1e-9)


def test_exp_so3_matches_cv2_rodrigues_up_to_pi(truth):
    """The LM's rotation update exp([w]x) against OpenCV's Rodrigues, at the board poses' own rotation
    vectors and at angles from 0 to pi about random axes."""
    board = [cv2.Rodrigues(v["R"])[0].ravel() for v in truth["views"]]
    rng = np.random.default_rng(0)
    axes = rng.normal(size=(7 * 20, 3))
    thetas = np.repeat([0.0, 1e-7, 0.5, 3.0, np.pi - 2e-3, np.pi - 1e-5, np.pi], 20)
    w = np.vstack([board, thetas[:, None] * axes / np.linalg.norm(axes, axis=1, keepdims=True)])
    expected = np.array([cv2.Rodrigues(v)[0] for v in w])
    np.testing.assert_allclose(refine.exp_so3(w), expected, atol=1e-12)


@pytest.mark.parametrize("zero_skew,fix_k", [(True, False), (False, False), (True, True)])
def test_analytic_jacobian_matches_finite_differences(truth, grid, zero_skew, fix_k):
    """d(u, v)/dc and d(u, v)/d(dw, dt) of the LM's camera model against central differences, with the
    rotation perturbed on the manifold as the solver updates it (R exp([dw]x))."""
    XY = np.column_stack(grid)
    model = refine.CameraModel(zero_skew=zero_skew, fix_k=fix_k, dist_k_fixed=tuple(truth["dist_k"]))
    A = truth["K"].copy()
    A[0, 1] = 0.0 if zero_skew else 0.8
    views = truth["views"][:4]
    c = model.pack(A, truth["dist_k"])
    R, t = np.array([v["R"] for v in views]), np.array([v["t"] for v in views]).reshape(-1, 3)
    _, Jc, Jp = model.project(c, R, t, XY, jacobian=True)
    h = 1e-6
    Jc_num = np.stack([(model.project(c + h * e, R, t, XY) - model.project(c - h * e, R, t, XY)) / (2 * h)
                       for e in np.eye(len(c))], axis=-1)
    Jp_num = []
    for e in np.eye(6):
        def f(s, e=e):
            return model.project(c, R @ refine.exp_so3(np.tile(s * h * e[:3], (len(R), 1))), t + s * h * e[3:], XY)
        Jp_num.append((f(1) - f(-1)) / (2 * h))
    Jp_num = np.stack(Jp_num, axis=-1)
    assert np.abs(Jc - Jc_num).max() < 1e-6 * np.abs(Jc_num).max(), "d(u, v)/d(camera) differs from finite differences"
    assert np.abs(Jp - Jp_num).max() < 1e-6 * np.abs(Jp_num).max(), "d(u, v)/d(pose) differs from finite differences"


def test_schur_lm_equals_opencv_on_the_synthetic_set(detections):
    """The Schur-complement LM reaches OpenCV's RMS, intrinsics and k on the same corners."""
    from hw2lib import calibration as cal

    ours = cal.calibrate(detections.corners, 7, 9, 0.0205, detections.image_size)
    rms_cv, K_cv, k_cv, _, _ = cal.calibrate_opencv(detections.corners, 7, 9, 0.0205, detections.image_size)
    assert abs(ours.rms_px - rms_cv) < 1e-6 * rms_cv, (ours.rms_px, rms_cv)
    np.testing.assert_allclose(ours.A, K_cv, rtol=1e-5, atol=1e-4, err_msg="A differs from OpenCV's")
    np.testing.assert_allclose(ours.dist_k, k_cv, rtol=1e-4, atol=1e-6, err_msg="k differs from OpenCV's")
