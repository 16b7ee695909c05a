"""Problem 1's student file (the original's cam_calibrator.py): Zhang (2000), "A flexible new
technique for camera calibration", IEEE TPAMI 22(11), under the handout's names.

Notation follows the paper. A world point M = [X, Y, 0] on board i maps to pixel m = [u, v] by

    s m~ = A [r1 r2 t] M~ = H M~,      A = [[alpha, gamma, u0], [0, beta, v0], [0, 0, 1]]   (eq. 2)

and radial distortion acts on the normalised image coordinates (x, y) = (Xc / Zc, Yc / Zc):

    x_br = x (1 + k1 r^2 + k2 r^4),  y_br = y (1 + k1 r^2 + k2 r^4),  r^2 = x^2 + y^2     (eq. 11)
    [u_br, v_br, 1] = A [x_br, y_br, 1]                                                  (eq. 12)

(the model of `hw2lib.camera`, OpenCV's with k1, k2 only). Pixels follow OpenCV: u right, v down.
The original course code flipped v for its plots; nothing here does.

The handout's functions, one each:
    genCornerCoordinates           world corner grid, in the detector's order
    estimateHomography             H per board, normalised DLT by SVD (App. A; Hartley 1997)
    getCameraIntrinsics            A from the homographies (Sec. 3.1, App. B)
    getExtrinsics                  R, t per board, with R projected onto SO(3) by SVD (App. C)
    transformWorld2{Norm,Pix}Image{Undist,Dist}   the forward model (eq. 1, 11, 12)
    undistortImages                the handout's Figure 4 triples
    writeCalibrationYaml           ROS camera_calibration YAML

Everything else of Problem 1 (maximum likelihood, the pipeline, resampling, boards, corners,
figures) lives beside this file and calls these functions. Nothing here imports plotting.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hw2lib import safe_io, validate
from hw2lib.calibration.undistort import undistort_image

# The distortion the original handout gives for the Astra camera.
HANDOUT_DIST_K = np.array([0.15, 0.01])


class CalibrationError(validate.InputError):
    """The views cannot determine the camera (too few, degenerate); the message says why."""


def genCornerCoordinates(n_cols: int, n_rows: int, square: float):
    """World coordinates (X, Y) of the inner corners, each (n_rows * n_cols,), in metres, Z = 0.

    The order is OpenCV's: row by row, X along a row (n_cols corners), Y down the rows, so that
    X[j], Y[j] is the world point of detected corner j.
    """
    ### BEGIN SOLUTION [P1 (i) genCornerCoordinates] the world corner grid (X, Y) in metres, in the detector's order
    X, Y = np.meshgrid(np.arange(n_cols) * square, np.arange(n_rows) * square)
    return X.ravel().astype(float), Y.ravel().astype(float)
    ### END SOLUTION


def estimateHomography(u_meas, v_meas, X, Y) -> np.ndarray:
    """Homography H (3x3, H[2,2] = 1) with [u v 1]^T ~ H [X Y 1]^T (Zhang App. A).

    Each correspondence gives two rows of L x = 0 (x = H stacked row-wise),
        [M~^T, 0^T, -u M~^T]
        [0^T, M~^T, -v M~^T],
    and x is the right singular vector of L of the smallest singular value. Both point sets are
    first normalised (Hartley 1997: centroid at 0, mean distance sqrt(2)), which makes L well
    conditioned; H = T_m^-1 H_n T_M.
    """
    # Input checks (kept in the student version): >= 4 finite correspondences spread over the plane.
    u_meas, v_meas, X, Y = validate.arrays("estimateHomography", min_count=4, u_meas=u_meas, v_meas=v_meas, X=X, Y=Y)
    validate.not_collinear("estimateHomography", X, Y)
    validate.not_collinear("estimateHomography", u_meas, v_meas)
    ### BEGIN SOLUTION [P1 (ii) estimateHomography] H from the correspondences by the normalised DLT (SVD), H[2, 2] = 1
    def normalising_transform(p: np.ndarray) -> np.ndarray:
        c = p.mean(axis=0)
        d = np.linalg.norm(p - c, axis=1).mean()
        s = np.sqrt(2) / d if d > 0 else 1.0
        return np.array([[s, 0, -s * c[0]], [0, s, -s * c[1]], [0, 0, 1.0]])

    m = np.column_stack([u_meas, v_meas]).astype(float)
    M = np.column_stack([X, Y]).astype(float)
    T_m, T_M = normalising_transform(m), normalising_transform(M)
    mn = m @ T_m[:2, :2].T + T_m[:2, 2]
    Mn = np.column_stack([M @ T_M[:2, :2].T + T_M[:2, 2], np.ones(len(M))])
    zeros = np.zeros_like(Mn)
    L = np.vstack([np.hstack([Mn, zeros, -mn[:, :1] * Mn]),
                   np.hstack([zeros, Mn, -mn[:, 1:] * Mn])])
    _, _, Vt = np.linalg.svd(L, full_matrices=False)
    H_n = Vt[-1].reshape(3, 3)
    H = np.linalg.solve(T_m, H_n @ T_M)
    return H / H[2, 2]
    ### END SOLUTION


def getCameraIntrinsics(H_list, image_size=None) -> np.ndarray:
    """Intrinsic matrix A from n >= 3 homographies (Zhang Sec. 3.1 and App. B).

    B = A^-T A^-1 is symmetric, b = [B11, B12, B22, B13, B23, B33], and h_i^T B h_j = v_ij^T b. Each
    board gives [v12^T; (v11 - v22)^T] b = 0 (eq. 8, from r1 . r2 = 0 and |r1| = |r2|), so V b = 0 with
    V (2n x 6), solved by SVD. Then (App. B)
        v0 = (B12 B13 - B11 B23) / (B11 B22 - B12^2)
        lambda = B33 - [B13^2 + v0 (B12 B13 - B11 B23)] / B11
        alpha = sqrt(lambda / B11),  beta = sqrt(lambda B11 / (B11 B22 - B12^2))
        gamma = -B12 alpha^2 beta / lambda,  u0 = gamma v0 / beta - B13 alpha^2 / lambda.

    `image_size` (w, h), when given, conditions V: pixels are first scaled to about [-1, 1] by an
    upper-triangular N, A' is found for N H, and A = N^-1 A'. CalibrationError for fewer than 3
    views or a degenerate configuration (B not positive definite).
    """
    H_list = validate.array("getCameraIntrinsics", "H_list", H_list, shape=(-1, 3, 3))  # kept in the student version
    ### BEGIN SOLUTION [P1 (iii) getCameraIntrinsics] A from the homographies: V b = 0 by SVD (eq. 8), then App. B
    def v_ij(H: np.ndarray, i: int, j: int) -> np.ndarray:  # for a stack H (n, 3, 3)
        hi, hj = H[:, :, i], H[:, :, j]
        return np.column_stack([hi[:, 0] * hj[:, 0], hi[:, 0] * hj[:, 1] + hi[:, 1] * hj[:, 0],
                                hi[:, 1] * hj[:, 1], hi[:, 2] * hj[:, 0] + hi[:, 0] * hj[:, 2],
                                hi[:, 2] * hj[:, 1] + hi[:, 1] * hj[:, 2], hi[:, 2] * hj[:, 2]])

    H = np.asarray(H_list, float).reshape(-1, 3, 3)
    if len(H) < 3:
        raise CalibrationError(f"{len(H)} views: Zhang's closed form needs at least 3 boards in general position")
    N = np.eye(3)
    if image_size is not None:
        w, h = image_size
        s = 2.0 / max(w, h)
        N = np.array([[s, 0, -s * w / 2], [0, s, -s * h / 2], [0, 0, 1.0]])
    Hn = N @ H
    Hn = Hn / np.linalg.norm(Hn, axis=(1, 2), keepdims=True)
    V = np.vstack([v_ij(Hn, 0, 1), v_ij(Hn, 0, 0) - v_ij(Hn, 1, 1)])
    _, sv, Vt = np.linalg.svd(V, full_matrices=False)
    b = Vt[-1] if Vt[-1][0] >= 0 else -Vt[-1]
    B11, B12, B22, B13, B23, B33 = b
    den = B11 * B22 - B12 ** 2
    if B11 <= 0 or den <= 0 or sv[-2] < 1e3 * np.finfo(float).eps * sv[0]:
        raise CalibrationError("the views do not determine the intrinsics (B = A^-T A^-1 is not positive definite): "
                               "the boards are in a degenerate configuration; tilt them differently")
    v0 = (B12 * B13 - B11 * B23) / den
    lam = B33 - (B13 ** 2 + v0 * (B12 * B13 - B11 * B23)) / B11
    if lam / B11 <= 0:
        raise CalibrationError("the views do not determine the intrinsics (lambda / B11 <= 0): degenerate boards")
    alpha = np.sqrt(lam / B11)
    beta = np.sqrt(lam * B11 / den)
    gamma = -B12 * alpha ** 2 * beta / lam
    u0 = gamma * v0 / beta - B13 * alpha ** 2 / lam
    A_n = np.array([[alpha, gamma, u0], [0, beta, v0], [0, 0, 1.0]])
    return np.linalg.solve(N, A_n)
    ### END SOLUTION


def getExtrinsics(H: np.ndarray, A: np.ndarray):
    """Board pose (R, t), world -> camera, from its homography and A (Zhang Sec. 3.1, App. C).

    r1 = lambda A^-1 h1, r2 = lambda A^-1 h2, r3 = r1 x r2, t = lambda A^-1 h3 with
    lambda = 1 / ||A^-1 h1||, its sign chosen so that the board is in front of the camera (t3 > 0).
    Noise makes Q = [r1 r2 r3] only nearly a rotation; R is the rotation nearest to it in the
    Frobenius norm, R = U V^T from Q = U S V^T (App. C), with det R = +1.
    """
    H = validate.array("getExtrinsics", "H", H, shape=(3, 3))  # input checks, kept in the student version
    A = validate.array("getExtrinsics", "A", A, shape=(3, 3))
    ### BEGIN SOLUTION [P1 (iv) getExtrinsics] R, t from H and A (App. C), R projected onto SO(3) by SVD
    Ainv_H = np.linalg.solve(A, H)
    lam = 1.0 / np.linalg.norm(Ainv_H[:, 0])
    if Ainv_H[2, 2] < 0:
        lam = -lam
    r1, r2, t = lam * Ainv_H[:, 0], lam * Ainv_H[:, 1], lam * Ainv_H[:, 2]
    U, _, Vt = np.linalg.svd(np.column_stack([r1, r2, np.cross(r1, r2)]))
    R = U @ Vt
    if np.linalg.det(R) < 0:
        R = U @ np.diag([1, 1, -1]) @ Vt
    return R, t
    ### END SOLUTION


def transformWorld2NormImageUndist(X, Y, Z, R, t):
    """Normalised image coordinates (x, y) of world points, pinhole only: [x y 1] ~ [R t] M~ (eq. 1)."""
    ### BEGIN SOLUTION [P1 (v) transformWorld2NormImageUndist] the camera frame's X/Z, Y/Z of the world points
    P = np.column_stack([np.ravel(X), np.ravel(Y), np.broadcast_to(Z, np.shape(np.ravel(X)))])
    Pc = P @ np.asarray(R).T + np.asarray(t).ravel()
    return Pc[:, 0] / Pc[:, 2], Pc[:, 1] / Pc[:, 2]
    ### END SOLUTION


def transformWorld2PixImageUndist(X, Y, Z, R, t, A):
    """Ideal (distortion-free) pixel coordinates (u, v): [u v 1] ~ A [R t] M~ (eq. 1)."""
    ### BEGIN SOLUTION [P1 (v) transformWorld2PixImageUndist] the pixels A [x y 1] of the normalised points
    x, y = transformWorld2NormImageUndist(X, Y, Z, R, t)
    return A[0, 0] * x + A[0, 1] * y + A[0, 2], A[1, 1] * y + A[1, 2]
    ### END SOLUTION


def transformWorld2NormImageDist(X, Y, Z, R, t, dist_k):
    """Distorted normalised coordinates (x_br, y_br) of world points (eq. 11)."""
    ### BEGIN SOLUTION [P1 (vi) transformWorld2NormImageDist] radial distortion (eq. 11) of the normalised points
    x, y = transformWorld2NormImageUndist(X, Y, Z, R, t)
    r2 = x * x + y * y
    D = 1 + dist_k[0] * r2 + dist_k[1] * r2 * r2
    return x * D, y * D
    ### END SOLUTION


def transformWorld2PixImageDist(X, Y, Z, R, t, A, dist_k):
    """Distorted (observed) pixel coordinates (u_br, v_br) = A [x_br y_br 1] (eq. 12)."""
    ### BEGIN SOLUTION [P1 (vi) transformWorld2PixImageDist] the pixels (eq. 12) of the distorted normalised points
    x_br, y_br = transformWorld2NormImageDist(X, Y, Z, R, t, dist_k)
    return A[0, 0] * x_br + A[0, 1] * y_br + A[0, 2], A[1, 1] * y_br + A[1, 2]
    ### END SOLUTION


def undistortImages(images, A, dist_k, A_new=None):
    """For each image the triple of the handout's Figure 4: (original, undistorted with A only (k = 0),
    undistorted with A and k), both resampled into the camera A_new, which defaults to A itself (as the
    course's cv2.getOptimalNewCameraMatrix / cv2.undistort use), with
    `hw2lib.calibration.undistort.undistort_image`. With A_new = A the A-only panel is the original
    exactly: A alone is a linear change of pixel coordinates that the same A undoes, so only the
    distortion k changes the image."""
    ### BEGIN SOLUTION [P1 (vi) undistortImages] per image: original, undistorted with k = 0, undistorted with k
    return [(image, undistort_image(image, A, [0.0, 0.0], A_new), undistort_image(image, A, dist_k, A_new))
            for image in images]
    ### END SOLUTION


def writeCalibrationYaml(A, dist_k, image_size, path, camera_name: str = "camera") -> str:
    """Write the calibration in ROS camera_calibration YAML format; returns the text written.

    Fields: image_width, image_height, camera_name, camera_matrix (A), distortion_model plumb_bob,
    distortion_coefficients [k1 k2 p1 p2 k3] = [k1 k2 0 0 0], rectification_matrix (I) and
    projection_matrix [A | 0] (a monocular camera); each matrix as {rows, cols, data} row-major.
    """
    import yaml

    # Input checks (kept in the student version): no .nan or .inf ever reaches a camera_info file.
    A = validate.array("writeCalibrationYaml", "A", A, shape=(3, 3))
    dist_k = validate.array("writeCalibrationYaml", "dist_k", dist_k, shape=(2,))
    size = validate.array("writeCalibrationYaml", "image_size", image_size, shape=(2,))
    if not np.all((size > 0) & (size == np.round(size))):
        raise validate.InputError(f"writeCalibrationYaml: image_size must be (width, height) in whole pixels "
                                  f"> 0, got {tuple(image_size)}")
    safe_io.check_output_path(path, "writeCalibrationYaml: path")
    ### BEGIN SOLUTION [P1 (vii) writeCalibrationYaml] the ROS camera_calibration fields, written as YAML
    def matrix(M) -> dict:
        M = np.atleast_2d(np.asarray(M, float))
        return {"rows": M.shape[0], "cols": M.shape[1], "data": [float(x) for x in M.ravel()]}

    w, h = image_size
    A = np.asarray(A, float)
    fields = {"image_width": int(w), "image_height": int(h), "camera_name": camera_name,
              "camera_matrix": matrix(A), "distortion_model": "plumb_bob",
              "distortion_coefficients": matrix([dist_k[0], dist_k[1], 0.0, 0.0, 0.0]),
              "rectification_matrix": matrix(np.eye(3)), "projection_matrix": matrix(np.hstack([A, np.zeros((3, 1))]))}
    text = yaml.safe_dump(fields, sort_keys=False, default_flow_style=None)
    Path(path).write_text(text)
    return text
    ### END SOLUTION
