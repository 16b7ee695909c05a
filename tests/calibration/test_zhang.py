"""Zhang calibration against the generator's ground truth, OpenCV, and the real Astra set."""

import cv2
import numpy as np
import pytest
import yaml

from hw2lib import calibration as cal
from hw2lib import camera
from hw2lib.calibration import corners as cn
from hw2lib.calibration import refine
from hw2lib.calibration import undistort as und
from hw2lib.paths import CHESSBOARDS_DIR

N_COLS, N_ROWS, SQUARE = 7, 9, 0.0205


@pytest.fixture(scope="module")
def calibration(detections):
    return cal.calibrate(detections.corners, N_COLS, N_ROWS, SQUARE, detections.image_size)


@pytest.fixture(scope="module")
def grid():
    return cal.genCornerCoordinates(N_COLS, N_ROWS, SQUARE)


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


def test_radial_distortion_least_squares_is_exact_given_the_rest(truth, grid):
    X, Y = grid
    views = truth["views"]
    u = [v["corners_px"][:, 0] for v in views]
    w = [v["corners_px"][:, 1] for v in views]
    k = refine.estimate_radial_distortion(u, w, X, Y, truth["K"], [v["R"] for v in views], [v["t"] for v in views])
    np.testing.assert_allclose(k, truth["dist_k"], atol=1e-9)


def test_extrinsics_project_a_noisy_homography_onto_a_rotation_and_rodrigues(truth):
    rng = np.random.default_rng(5)
    v = truth["views"][0]
    H = truth["K"] @ np.column_stack([v["R"][:, 0], v["R"][:, 1], v["t"]])
    H_noisy = H * (1 + 0.01 * rng.normal(size=(3, 3)))  # [r1 r2 r1 x r2] is then not a rotation
    Rq, _ = cal.getExtrinsics(H_noisy, truth["K"])
    np.testing.assert_allclose(Rq.T @ Rq, np.eye(3), atol=1e-12)
    assert np.linalg.det(Rq) > 0 and np.linalg.norm(Rq - v["R"]) < 0.05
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
    kept = cal.calibrate(corners, N_COLS, N_ROWS, SQUARE, detections.image_size, reject_outliers=False)
    assert kept.rms_px > 3 * c.rms_px  # what using it silently would have cost


def test_degenerate_views_are_refused(truth, grid):
    X, Y = grid
    rng = np.random.default_rng(2)
    corners = []
    for psi in np.linspace(0, 3, 6):  # boards parallel to the image plane, turned and moved
        R = cv2.Rodrigues(np.array([0, 0, psi]))[0]
        t = np.array([rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), rng.uniform(0.3, 0.5)])
        corners.append(_cv_project(X, Y, R, t, truth["K"], truth["dist_k"]) + rng.normal(0, 0.05, (63, 2)))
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
    # the course's figures for this camera (DESIGN.md): fx ~ 502, fy ~ 468, cx ~ 311, cy ~ 243
    assert abs(ours.A[0, 0] - 502) < 5 and abs(ours.A[1, 1] - 468) < 5
    # the handout's sanity checks on the closed form (the refined A has zero skew by construction)
    assert abs(ours.A_closed[0, 1]) < 0.02 * ours.A_closed[0, 0]
    assert np.hypot(ours.A_closed[0, 2] - 319.5, ours.A_closed[1, 2] - 239.5) < 40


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


def test_figure_4_draws_fitted_lines_that_straighten(truth, calibration):
    """The outer corner rows bow in the original (true corners: no noise) and lie on straight lines
    after undistortion with A and k; Figure 4 draws the fitted lines and reports the distances."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hw2lib.calibration import plots as cp

    A, k = truth["K"], truth["dist_k"]
    corners = truth["views"][3]["corners_px"]

    def bend(c):
        return max(np.abs(und.line_fit(line)[2]).max() for line in cp.outer_corner_lines(c, N_COLS, N_ROWS))

    assert bend(corners) > 0.3 and bend(und.undistort_points(corners, A, k)) < 1e-6
    c, d, off = und.line_fit(np.array([[0.0, 1.0], [1.0, 2.0], [2.0, 3.0]]))
    np.testing.assert_allclose(np.abs(d), np.sqrt([0.5, 0.5])) and np.testing.assert_allclose(off, 0, atol=1e-12)
    image = cn.read_grey(CHESSBOARDS_DIR / truth["views"][3]["file"])
    fig = cp.plot_undistortion_triples(cal.undistortImages([image], A, k), corners=[corners], A=A, dist_k=k)
    axes = fig.axes
    assert len(axes) == 3 and all(len(ax.lines) == 8 for ax in axes)  # 4 fitted lines + 4 corner rows each
    bends = [float(ax.get_title().split("max ")[1].split(" px")[0]) for ax in axes]
    assert bends[0] == bends[1] > 0.3 and bends[2] < 0.01
    plt.close(fig)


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
