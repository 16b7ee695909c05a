"""refine.py: k by linear least squares (Zhang Sec. 3.3), Rodrigues vectors, and the analytic Jacobian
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


def test_rotation_vector_matches_cv2_rodrigues_on_the_board_poses(truth):
    for v in truth["views"]:
        w = refine.rotation_vector(v["R"])
        np.testing.assert_allclose(w, cv2.Rodrigues(v["R"])[0].ravel(), atol=1e-9)
        np.testing.assert_allclose(refine.rodrigues(w)[0], v["R"], atol=1e-12)


def test_rotation_vector_inverts_rodrigues_up_to_pi():
    rng = np.random.default_rng(0)
    for theta in [0.0, 1e-7, 0.5, 3.0, np.pi - 2e-3, np.pi - 1e-5, np.pi]:
        for _ in range(20):
            axis = rng.normal(size=3)
            R = refine.rodrigues(theta * axis / np.linalg.norm(axis))[0]
            np.testing.assert_allclose(R, cv2.Rodrigues(theta * axis / np.linalg.norm(axis))[0], atol=1e-12)
            np.testing.assert_allclose(refine.rodrigues(refine.rotation_vector(R))[0], R, atol=1e-11)


@pytest.mark.parametrize("zero_skew,fix_k", [(True, False), (False, False), (True, True)])
def test_analytic_jacobian_matches_finite_differences(truth, grid, zero_skew, fix_k):
    X, Y = grid
    layout = refine._Layout(zero_skew=zero_skew, fix_k=fix_k)
    A = truth["K"].copy()
    A[0, 1] = 0.0 if zero_skew else 0.8
    views = truth["views"][:4]
    p = layout.pack(A, truth["dist_k"], [v["R"] for v in views], [v["t"] for v in views])
    P = np.column_stack([X, Y, np.zeros_like(X)])

    def f(q):
        A_, k_, w_, t_ = layout.unpack(q, truth["dist_k"])
        return refine._project_all(A_, k_, w_, t_, P)[0].ravel()

    A_, k_, w_, t_ = layout.unpack(p, truth["dist_k"])
    J = refine._jacobian(A_, k_, w_, layout, P, refine._project_all(A_, k_, w_, t_, P)[1])
    steps = 1e-6 * np.maximum(1, np.abs(p))
    J_num = np.column_stack([(f(p + h * e) - f(p - h * e)) / (2 * h) for h, e in zip(steps, np.eye(len(p)),
                                                                                   strict=True)])
    assert np.abs(J - J_num).max() < 1e-6 * np.abs(J_num).max()
