"""The workbook's one camera model: a pinhole K with radial distortion k = [k1, k2].

A point P_c = [X_c, Y_c, Z_c] in the camera's optical frame (x right, y down, z forward) has
normalised image coordinates (x, y) = (X_c / Z_c, Y_c / Z_c). Radial distortion (Zhang 2000, eq. 11)

    x_d = x D,  y_d = y D,  D = 1 + k1 r^2 + k2 r^4,  r^2 = x^2 + y^2,

and the intrinsics K = [[fx, gamma, cx], [0, fy, cy], [0, 0, 1]] give the pixel (eq. 12)

    [u, v, 1]^T = K [x_d, y_d, 1]^T.

This is OpenCV's model with k1, k2 only (no tangential terms, no k3): `project` equals
cv2.projectPoints (tests/test_camera.py). Pixels follow OpenCV: u right, v down, integer values
at pixel centres. Used by the chessboard renderer and its ground truth, undistortion for figures,
the simulated camera and its CameraInfo. The handout's own projections (Problem 1's
transformWorld2..., Problem 5's project_pixel_to_ray) are the student's implementation of this
model; their checks compare them with this module.
"""

from __future__ import annotations

import numpy as np

NO_DISTORTION = (0.0, 0.0)


def radial_factor(x, y, dist_k):
    """D = 1 + k1 r^2 + k2 r^4 with r^2 = x^2 + y^2 (Zhang eq. 11)."""
    r2 = x * x + y * y
    return 1 + dist_k[0] * r2 + dist_k[1] * r2 * r2


def distort(x, y, dist_k):
    """Distorted normalised coordinates (x_d, y_d) = (x D, y D) (Zhang eq. 11)."""
    D = radial_factor(x, y, dist_k)
    return x * D, y * D


def undistort(x_d, y_d, dist_k, iterations: int = 30):
    """Invert eq. 11 by fixed-point iteration x = x_d / D(x, y), vectorised (as cv2.undistortPoints).

    Converges for the mild distortion of real lenses (|k1 r^2| well below 1 over the image)."""
    x, y = np.array(x_d, float), np.array(y_d, float)
    for _ in range(iterations):
        D = radial_factor(x, y, dist_k)
        x, y = x_d / D, y_d / D
    return x, y


def normalised_to_pixel(x, y, K):
    """Pixel (u, v) of normalised (x, y): u = fx x + gamma y + cx, v = fy y + cy (eq. 12)."""
    return K[0, 0] * x + K[0, 1] * y + K[0, 2], K[1, 1] * y + K[1, 2]


def pixel_to_normalised(u, v, K):
    """Normalised (x, y) of pixel (u, v): the inverse of `normalised_to_pixel` (K^-1 [u v 1])."""
    y = (v - K[1, 2]) / K[1, 1]
    return (u - K[0, 2] - K[0, 1] * y) / K[0, 0], y


def to_camera(P_world, R, t) -> np.ndarray:
    """World points (N, 3) in the camera frame: P_c = R P + t (world -> camera)."""
    return np.asarray(P_world, float).reshape(-1, 3) @ np.asarray(R, float).T + np.asarray(t, float).ravel()


def project(P_world, R, t, K, dist_k=NO_DISTORTION) -> np.ndarray:
    """Pixels (N, 2) of world points (N, 3) seen by the camera at pose (R, t), world -> camera:
    P_c = R P + t, (x, y) = (X_c / Z_c, Y_c / Z_c), distorted (eq. 11), then K (eq. 12)."""
    Pc = to_camera(P_world, R, t)
    x_d, y_d = distort(Pc[:, 0] / Pc[:, 2], Pc[:, 1] / Pc[:, 2], dist_k)
    return np.column_stack(normalised_to_pixel(x_d, y_d, np.asarray(K, float)))


def pixel_to_ray(u, v, K, dist_k=NO_DISTORTION, iterations: int = 30) -> np.ndarray:
    """Unit rays (..., 3) in the optical frame through pixels (u, v): K^-1, undistort, normalise."""
    x, y = pixel_to_normalised(np.asarray(u, float), np.asarray(v, float), np.asarray(K, float))
    if np.any(dist_k):
        x, y = undistort(x, y, dist_k, iterations)
    rays = np.stack([x, y, np.ones_like(x)], axis=-1)
    return rays / np.linalg.norm(rays, axis=-1, keepdims=True)


def corner_grid(n_cols: int, n_rows: int, square: float):
    """World coordinates (X, Y) of a chessboard's inner corners, each (n_rows * n_cols,), Z = 0.

    OpenCV's order: row by row, X along a row (n_cols corners), Y down the rows."""
    X, Y = np.meshgrid(np.arange(n_cols) * square, np.arange(n_rows) * square)
    return X.ravel().astype(float), Y.ravel().astype(float)


def bilinear(image: np.ndarray, u, v) -> np.ndarray:
    """Bilinear samples of an image (h, w) or (h, w, c) at float pixels u, v (any equal shapes).

    The cell's top-left pixel is clipped into the image (on the last row / column the cell before
    it, with fraction 1); the caller masks or clips positions outside [0, w-1] x [0, h-1]."""
    img = np.asarray(image, float)
    h, w = img.shape[:2]
    u0 = np.clip(np.floor(u), 0, w - 2).astype(int)
    v0 = np.clip(np.floor(v), 0, h - 2).astype(int)
    a, b = u - u0, v - v0
    if img.ndim == 3:
        a, b = a[..., None], b[..., None]
    return ((1 - a) * (1 - b) * img[v0, u0] + a * (1 - b) * img[v0, u0 + 1]
            + (1 - a) * b * img[v0 + 1, u0] + a * b * img[v0 + 1, u0 + 1])


def intrinsics_from_fov(width: int, height: int, fovy: float) -> np.ndarray:
    """K of a square-pixel camera with vertical field of view fovy (rad), principal point at the
    image centre ((w - 1) / 2, (h - 1) / 2): f = (h / 2) / tan(fovy / 2) (MuJoCo's camera)."""
    f = (height / 2) / np.tan(fovy / 2)
    return np.array([[f, 0, (width - 1) / 2], [0, f, (height - 1) / 2], [0, 0, 1.0]])


def camera_info_fields(K, dist_k=NO_DISTORTION) -> dict:
    """sensor_msgs/CameraInfo matrices of a monocular plumb_bob camera: d = [k1 k2 0 0 0], k = K,
    r = I, p = [K | 0], each flattened row-major (ROS 2 spelling; ROS 1 said D, K, R, P)."""
    K = np.asarray(K, float)
    return {"distortion_model": "plumb_bob", "d": np.array([dist_k[0], dist_k[1], 0.0, 0.0, 0.0], float),
            "k": K.ravel().copy(), "r": np.eye(3).ravel(), "p": np.hstack([K, np.zeros((3, 1))]).ravel()}


def from_camera_info(k, d=None):
    """(K (3, 3), dist_k [k1, k2]) from CameraInfo's flat k (9) and d (plumb_bob, 5 or empty)."""
    K = np.asarray(k, float).reshape(3, 3)
    d = np.zeros(2) if d is None or len(d) == 0 else np.asarray(d, float)
    return K, d[:2].copy()
