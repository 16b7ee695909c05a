"""Problem 1's checks, one set for the notebook's check cells and `hw2 grade P1`.

The ground truth is the chessboard generator's (`hw2lib.calibration.boards`: the true camera
K_TRUE, DIST_K_TRUE, board poses and world corners; its true homographies are K [r1 r2 t]), OpenCV
(`cv2.projectPoints`, `cv2.undistort`) and the ROS camera_calibration format; never a copy of the
solution, so any correct implementation passes.

Under `hw2 grade` each student function runs in the grader's worker, one call per use: the judge
sends the generated corners, homographies and images and judges the arrays that come back.
writeCalibrationYaml writes into the worker's own folder; the judge gets the text and reads it back
itself.
"""

from __future__ import annotations

import tempfile

import numpy as np

from hw2lib import camera
from hw2lib.calibration import boards
from hw2lib.calibration import zhang as z
from hw2lib.handout import CheckFailed, check
from hw2lib.handout.remote import OutputPath

K = boards.K_TRUE
DIST_K = boards.DIST_K_TRUE


def _worse(*errors) -> float:
    """The largest error, NaN when any is NaN (``max`` would drop it: ``max(0.0, nan)`` is 0.0)."""
    values = [float(e) for e in errors]
    return float("nan") if any(v != v for v in values) else max(values)


def _poses(n: int, seed: int = 0):
    return boards.sample_board_poses(np.random.default_rng(seed), n)


def _true_H(R, t) -> np.ndarray:
    H = K @ np.column_stack([R[:, 0], R[:, 1], t])
    return H / H[2, 2]


def _board():
    P = boards.board_corners_world()
    return P[:, 0], P[:, 1]


def _pair(result, name: str, n: int) -> tuple[np.ndarray, np.ndarray]:
    try:
        a, b = result
        a, b = np.asarray(a, float).ravel(), np.asarray(b, float).ravel()
    except (TypeError, ValueError):
        raise CheckFailed(f"{name} should return two arrays of {n} values") from None
    if a.shape != (n,) or b.shape != (n,):
        raise CheckFailed(f"{name} should return two arrays of {n} values; got shapes {a.shape}, {b.shape}")
    return a, b


@check("P1 (i) genCornerCoordinates", timeout=30)
def check_corner_coordinates() -> str:
    for n_cols, n_rows, square in ((boards.N_COLS, boards.N_ROWS, boards.SQUARE), (5, 3, 0.03)):
        X, Y = _pair(z.genCornerCoordinates(n_cols, n_rows, square), "genCornerCoordinates", n_cols * n_rows)
        truth = boards.board_corners_world(n_cols, n_rows, square)
        if not (np.allclose(X, truth[:, 0], atol=1e-12) and np.allclose(Y, truth[:, 1], atol=1e-12)):
            raise CheckFailed(f"for a {n_cols} x {n_rows} grid of {square} m squares the corners should be in the "
                              "detector's order (row by row, X along a row of n_cols corners, Y down the rows, "
                              "from (0, 0), in metres)")
    return "the world corner grid in the detector's order, for the course's 7 x 9 board and a 5 x 3 one"


def _check_units_invariance(X, Y, P, rng) -> None:
    """The normalised DLT does not depend on the units (Hartley 1997): the same noisy correspondences with
    the pixels doubled and shifted and the board in millimetres give the same homography, to rounding.
    The plain DLT does not have this property: its least squares weigh the equations by the units."""
    R, t = _poses(1, seed=7)[0]
    uv = camera.project(P, R, t, K) + rng.normal(0, 0.5, (len(X), 2))
    H = np.asarray(z.estimateHomography(uv[:, 0], uv[:, 1], X, Y), float)
    H_units = np.asarray(z.estimateHomography(2 * uv[:, 0] + 300, 2 * uv[:, 1] - 200, 1000 * X, 1000 * Y), float)
    if H.shape != (3, 3) or H_units.shape != (3, 3):
        raise CheckFailed("estimateHomography should return a 3 x 3 matrix")
    q = np.column_stack([X, Y, np.ones_like(X)]) @ H.T
    q_units = np.column_stack([1000 * X, 1000 * Y, np.ones_like(X)]) @ H_units.T
    moved = (q_units[:, :2] / q_units[:, 2:] - [300, -200]) / 2   # back to the first pixels
    err = float(np.abs(moved - q[:, :2] / q[:, 2:]).max())
    if not err <= 1e-6:
        raise CheckFailed(f"the same 0.5 px-noisy corners in other units (pixels doubled and shifted, the board in mm) "
                          f"give a homography that maps the board {err:.2g} px differently; expected the same H to "
                          "1e-6 px (normalise both point sets, centroid and scale, before the SVD)")


@check("P1 (ii) estimateHomography", timeout=30)
def check_homography() -> str:
    X, Y = _board()
    P = boards.board_corners_world()
    rng = np.random.default_rng(1)
    worst_exact = worst_noisy = 0.0
    for R, t in _poses(6):
        uv = camera.project(P, R, t, K)
        for noise in (0.0, 0.2):
            m = uv + rng.normal(0, noise, uv.shape)
            H = np.asarray(z.estimateHomography(m[:, 0], m[:, 1], X, Y), float)
            if H.shape != (3, 3):
                raise CheckFailed(f"estimateHomography should return a 3 x 3 matrix; got shape {H.shape}")
            if not abs(H[2, 2] - 1) <= 1e-9:
                raise CheckFailed(f"H should be scaled so that H[2, 2] = 1; got H[2, 2] = {H[2, 2]:.4g}")
            q = np.column_stack([X, Y, np.ones_like(X)]) @ H.T
            err = float(np.abs(q[:, :2] / q[:, 2:] - uv).max())
            if noise == 0:
                worst_exact = _worse(worst_exact, err)
            else:
                worst_noisy = _worse(worst_noisy, err)
    if not worst_exact <= 1e-6:   # not <=: NaN fails
        raise CheckFailed(f"on exact corners of 6 generated boards, H maps the world grid {worst_exact:.2g} px from "
                          "the true pixels; expected < 1e-6 px ([u v 1] ~ H [X Y 1])")
    if not worst_noisy <= 0.5:
        raise CheckFailed(f"with 0.2 px corner noise, H maps the world grid up to {worst_noisy:.2g} px from the true "
                          "pixels; expected < 0.5 px (normalise the points before the SVD)")
    _check_units_invariance(X, Y, P, rng)
    return (f"H of 6 generated boards: exact to {worst_exact:.1g} px, within {worst_noisy:.2f} px of the truth with "
            "0.2 px noise, H[2, 2] = 1")


@check("P1 (iii) getCameraIntrinsics", timeout=30)
def check_intrinsics() -> str:
    rng = np.random.default_rng(2)
    skewed = K + np.array([[0.0, 4.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])   # gamma = 4 px: its sign shows
    for camera_K, name in ((K, "the generator's camera"), (skewed, "a camera with skew gamma = 4")):
        H_list = [_true_H(R, t) * rng.choice([-1, 1]) * rng.uniform(0.1, 10) for R, t in _poses(10)]
        H_list = [camera_K @ np.linalg.solve(K, H) for H in H_list]   # K [r1 r2 t] -> camera_K [r1 r2 t]
        A = np.asarray(z.getCameraIntrinsics(H_list), float)
        if A.shape != (3, 3):
            raise CheckFailed(f"getCameraIntrinsics should return the 3 x 3 matrix A; got shape {A.shape}")
        err = np.abs(A - camera_K).max()
        if not err <= 1e-6 * camera_K[0, 0]:
            raise CheckFailed(f"from the exact homographies of 10 generated boards (each up to an arbitrary scale) of "
                              f"{name}, A is off by up to {err:.3g} px (alpha, gamma, u0, beta, v0 = "
                              f"{np.round(A[[0, 0, 0, 1, 1], [0, 1, 2, 1, 2]], 3).tolist()}, expected "
                              f"{np.round(camera_K[[0, 0, 0, 1, 1], [0, 1, 2, 1, 2]], 3).tolist()}); Zhang eq. 8 and "
                              "App. B; A = [[alpha, gamma, u0], [0, beta, v0], [0, 0, 1]]")
    return "A of the generator's camera, and of a skewed one, from 10 exact homographies given up to scale and sign"


@check("P1 (iv) getExtrinsics", timeout=30)
def check_extrinsics() -> str:
    rng = np.random.default_rng(3)
    worst = 0.0
    for R_true, t_true in _poses(8):
        R, t = z.getExtrinsics(_true_H(R_true, t_true), K)
        R, t = np.asarray(R, float), np.asarray(t, float).ravel()
        if R.shape != (3, 3) or t.shape != (3,):
            raise CheckFailed(f"getExtrinsics should return R (3, 3) and t (3,); got {R.shape}, {t.shape}")
        worst = _worse(worst, np.abs(R - R_true).max(), np.abs(t - t_true).max() / np.linalg.norm(t_true))
        R1, t1 = z.getExtrinsics(-0.5 * _true_H(R_true, t_true), K)   # H is known up to scale, its sign included
        R1, t1 = np.asarray(R1, float), np.asarray(t1, float).ravel()
        if not (R1.shape == (3, 3) and t1.shape == (3,) and np.abs(R1 - R_true).max() <= 1e-8
                and np.abs(t1 - t_true).max() <= 1e-8 * np.linalg.norm(t_true)):
            raise CheckFailed("from -H / 2 (the same homography: H is known up to scale and sign) (R, t) should be the "
                              f"same pose, t_z = {t_true[2]:.3f} > 0 in front of the camera; got t = "
                              f"{np.round(t1, 4).tolist() if t1.shape == (3,) else t1.shape}, expected "
                              f"{np.round(t_true, 4).tolist()} (choose the sign of lambda)")
        H_noisy = _true_H(R_true, t_true) * (1 + rng.normal(0, 1e-3, (3, 3)))
        R2, t2 = z.getExtrinsics(H_noisy / H_noisy[2, 2], K)
        R2 = np.asarray(R2, float)
        if not (np.abs(R2.T @ R2 - np.eye(3)).max() <= 1e-9 and abs(np.linalg.det(R2) - 1) <= 1e-9):
            raise CheckFailed("from a slightly noisy H, R should still be a rotation (R^T R = I, det R = +1): "
                              "project [r1 r2 r3] onto SO(3) by SVD (Zhang App. C)")
        if np.ravel(t2)[2] <= 0:
            raise CheckFailed("the board must come out in front of the camera (t_z > 0): choose the sign of lambda")
    if not worst <= 1e-8:
        raise CheckFailed(f"from exact homographies and A of 8 generated boards, (R, t) are off by up to {worst:.2g} "
                          "(R entries / relative t); expected the generator's poses (world -> camera) to 1e-8")
    return "(R, t) of 8 generated boards from exact H and A; R a rotation and the board in front from a noisy H"


def _opencv(P, R, t, A, dist) -> np.ndarray:
    import cv2

    rvec, _ = cv2.Rodrigues(np.asarray(R, float))
    uv, _ = cv2.projectPoints(P.reshape(-1, 1, 3), rvec, np.asarray(t, float), np.asarray(A, float),
                              np.array([dist[0], dist[1], 0.0, 0.0]))
    return uv.reshape(-1, 2)


def _projection_cases():
    rng = np.random.default_rng(4)
    P = boards.board_corners_world()
    cloud = np.column_stack([rng.uniform(-0.1, 0.3, 40), rng.uniform(-0.1, 0.3, 40), rng.uniform(-0.05, 0.05, 40)])
    return [(Q, R, t) for (R, t) in _poses(4) for Q in (P, cloud)]


def _check_projection(name: str, func, with_A: bool, with_k: bool) -> float:
    worst = 0.0
    for P, R, t in _projection_cases():
        A = K if with_A else np.eye(3)
        dist = DIST_K if with_k else (0.0, 0.0)
        args = (P[:, 0], P[:, 1], P[:, 2], R, t) + ((K,) if with_A else ()) + ((DIST_K,) if with_k else ())
        got = np.column_stack(_pair(func(*args), name, len(P)))
        worst = _worse(worst, float(np.abs(got - _opencv(P, R, t, A, dist)).max()))
    return worst


def _projection_check(name: str, with_A: bool, with_k: bool, what: str) -> str:
    worst = _check_projection(name, getattr(z, name), with_A, with_k)
    tol = 1e-6 if with_A else 1e-9
    unit = "px" if with_A else "(normalised)"
    if not worst <= tol:
        raise CheckFailed(f"{name} differs from cv2.projectPoints by up to {worst:.3g} {unit} on board corners and "
                          f"3-D points of 4 generated poses; expected < {tol:g} ({what})")
    return f"equals cv2.projectPoints to {tol:g} {unit} ({what}), board corners and 3-D points"


@check("P1 (v) transformWorld2NormImageUndist", timeout=30)
def check_norm_undist() -> str:
    return _projection_check("transformWorld2NormImageUndist", False, False, "x = X_c / Z_c, y = Y_c / Z_c")


@check("P1 (v) transformWorld2PixImageUndist", timeout=30)
def check_pix_undist() -> str:
    return _projection_check("transformWorld2PixImageUndist", True, False, "pixels A [x y 1]")


@check("P1 (vi) transformWorld2NormImageDist", timeout=30)
def check_norm_dist() -> str:
    return _projection_check("transformWorld2NormImageDist", False, True, "radial distortion, eq. 11")


@check("P1 (vi) transformWorld2PixImageDist", timeout=30)
def check_pix_dist() -> str:
    return _projection_check("transformWorld2PixImageDist", True, True, "distorted pixels, eq. 12")


def _half_scale(image: np.ndarray, A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The image at half its resolution (each output pixel the mean of a 2 x 2 block, cv2.INTER_AREA)
    and the camera that sees it: the same field of view, fx, fy, gamma halved and the principal point
    at the same place in the picture (pixel centres: c -> (c + 0.5) / 2 - 0.5)."""
    import cv2

    h, w = image.shape[:2]
    small = cv2.resize(image, (w // 2, h // 2), interpolation=cv2.INTER_AREA)
    A_half = np.asarray(A, float).copy()
    A_half[:2] *= 0.5
    A_half[:2, 2] = (np.asarray(A, float)[:2, 2] + 0.5) / 2 - 0.5
    return small, A_half


@check("P1 (vi) undistortImages", timeout=60)
def check_undistort_images() -> str:
    """The student's triples against cv2.undistort, on two course images seen at half resolution
    (320 x 240) by the generator's camera at half resolution. The probe keeps the whole field of view:
    every normalised point of the full image, the corners where r and the distortion are largest
    included, is a pixel of the half image, so k bends the same picture over the same radii (about
    14 px at the corners instead of 27), at a quarter of the pixels. The tolerance is unchanged
    (1 grey level on average); a correct resampling differs from OpenCV's fixed-point one by about
    0.45 there, the planted mistakes (panels swapped, k's sign, k1 and k2 swapped) by 4.3 or more."""
    import cv2

    from hw2lib.calibration.corners import list_images, read_grey
    from hw2lib.paths import CHESSBOARDS_DIR

    probes = [_half_scale(read_grey(p), K) for p in list_images(CHESSBOARDS_DIR)[:2]]
    A = probes[0][1]
    images = [image for image, _ in probes]
    triples = z.undistortImages(images, A, DIST_K)
    if len(triples) != len(images) or any(len(tr) != 3 for tr in triples):
        raise CheckFailed("undistortImages should return one (original, undistorted with A only, undistorted with A "
                          "and k) triple per image")
    inner = (slice(4, -4), slice(4, -4))   # the 8 px border of the full image
    for image, (original, a_only, a_and_k) in zip(images, triples, strict=True):
        reference = cv2.undistort(image.astype(np.float32), A, np.array([*DIST_K, 0.0, 0.0])).astype(float)
        for panel, truth, label in ((original, image, "the original"), (a_only, image, "undistorted with A only"),
                                    (a_and_k, reference, "undistorted with A and k")):
            panel = np.asarray(panel, float)
            if panel.shape != image.shape:
                raise CheckFailed(f"{label} should have the image's shape {image.shape}; got {panel.shape}")
            diff = float(np.abs(panel[inner] - truth[inner].astype(float)).mean())
            if not diff <= 1.0:
                raise CheckFailed(f"{label} differs from cv2.undistort (into the same camera A) by {diff:.2f} grey "
                                  "levels on average; expected < 1 (A alone changes nothing: only k bends the image)")
    return ("the triples of two images at 320 x 240 equal cv2.undistort into the same camera A (A alone leaves the "
            "image unchanged)")


@check("P1 (vii) writeCalibrationYaml", timeout=30)
def check_yaml() -> str:
    import yaml

    A = np.array([[502.1, 0.3, 310.7], [0.0, 468.6, 243.1], [0.0, 0.0, 1.0]])
    k = (0.151, -0.012)
    with tempfile.TemporaryDirectory() as tmp:
        path = OutputPath(tmp, "camera.yaml")   # the worker's file comes back here
        z.writeCalibrationYaml(A, k, (640, 480), path)
        if not path.is_file():
            raise CheckFailed("writeCalibrationYaml(A, dist_k, image_size, path) should write the YAML to path")
        try:
            d = yaml.safe_load(path.read_text())
        except yaml.YAMLError as err:
            raise CheckFailed(f"the file written is not YAML: {str(err).splitlines()[0]}") from None
    expected = {"image_width": 640, "image_height": 480, "distortion_model": "plumb_bob",
                "camera_matrix": (3, 3, A.ravel()), "distortion_coefficients": (1, 5, [k[0], k[1], 0, 0, 0]),
                "rectification_matrix": (3, 3, np.eye(3).ravel()),
                "projection_matrix": (3, 4, np.hstack([A, np.zeros((3, 1))]).ravel())}
    if not isinstance(d, dict):
        raise CheckFailed("the YAML should be a mapping of ROS camera_calibration's fields")
    for key, value in expected.items():
        if key not in d:
            raise CheckFailed(f"ROS camera_calibration's YAML has a field {key!r}; it is missing")
        if isinstance(value, tuple):
            rows, cols, data = value
            m = d[key]
            ok = (isinstance(m, dict) and len(m.get("data") or []) == rows * cols and m.get("rows") == rows
                  and m.get("cols") == cols and np.allclose(np.asarray(m["data"], float), data, atol=1e-9))
            if not ok:
                raise CheckFailed(f"{key} should be {{rows: {rows}, cols: {cols}, data: [{rows * cols} values, row by "
                                  "row]}} (camera_matrix A, distortion [k1 k2 0 0 0], rectification I, projection "
                                  "[A | 0])")
        elif d[key] != value:
            raise CheckFailed(f"{key} should be {value!r}; got {d[key]!r}")
    if "camera_name" not in d:
        raise CheckFailed("ROS camera_calibration's YAML has a field 'camera_name'; it is missing")
    return "the ROS camera_calibration fields (sizes, A, plumb_bob [k1 k2 0 0 0], I, [A | 0]) read back from the YAML"


### BEGIN HIDDEN TESTS
@check("P1 (ii) estimateHomography", hidden=True)
def hidden_homography_any_order() -> str:
    """The correspondences in another order give the same H."""
    X, Y = _board()
    R, t = _poses(1, seed=5)[0]
    uv = camera.project(boards.board_corners_world(), R, t, K)
    order = np.random.default_rng(6).permutation(len(X))
    H = np.asarray(z.estimateHomography(uv[order, 0], uv[order, 1], X[order], Y[order]), float)
    if not np.abs(H - _true_H(R, t)).max() <= 1e-8 * np.abs(_true_H(R, t)).max():
        raise CheckFailed("the correspondences in another order should give the same H (hidden test)")
    return "the same H from shuffled correspondences (hidden)"
### END HIDDEN TESTS
