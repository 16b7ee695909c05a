"""The workbook's camera: a pinhole K with radial distortion k = [k1, k2], computed by OpenCV.

A point P_c = [X_c, Y_c, Z_c] in the camera's optical frame (x right, y down, z forward) has
normalised image coordinates (x, y) = (X_c / Z_c, Y_c / Z_c), distorted radially (Zhang 2000,
eq. 11, OpenCV's plumb_bob model with k1, k2 only) and taken to pixels by K = [[fx, gamma, cx],
[0, fy, cy], [0, 0, 1]] (eq. 12). Pixels follow OpenCV: u right, v down, integer values at pixel
centres.

The projection and its inverse are OpenCV's (`cv2.projectPoints`, `cv2.undistortPoints`), an
implementation independent of the handout's functions: the chessboard renderer and its ground truth,
the simulated camera and the checks of Problems 1 and 5 use it, and the student writes the handout's
own projections (Problem 1's transformWorld2..., Problem 5's project_pixel_to_ray), which the checks
compare with it. K acts on homogeneous coordinates here (OpenCV's functions take no skew, so they run
with an identity camera matrix and K is applied as a matrix).
"""

from __future__ import annotations

import cv2
import numpy as np

NO_DISTORTION = (0.0, 0.0)


def plumb_bob(dist_k) -> np.ndarray:
    """OpenCV's distortion vector [k1, k2, p1, p2, k3] of the radial k = [k1, k2]."""
    return np.array([dist_k[0], dist_k[1], 0.0, 0.0, 0.0], float)


def normalised_to_pixel(x, y, K):
    """Pixel (u, v) of normalised (x, y): [u, v, 1]^T = K [x, y, 1]^T (eq. 12)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    uvw = np.stack([x, y, np.ones_like(x)], axis=-1) @ np.asarray(K, float).T
    return uvw[..., 0], uvw[..., 1]


def pixel_to_normalised(u, v, K):
    """Normalised (x, y) of pixel (u, v): K^-1 [u, v, 1]^T."""
    u, v = np.asarray(u, float), np.asarray(v, float)
    xyw = np.stack([u, v, np.ones_like(u)], axis=-1) @ np.linalg.inv(np.asarray(K, float)).T
    return xyw[..., 0], xyw[..., 1]


def to_camera(P_world, R, t) -> np.ndarray:
    """World points (N, 3) in the camera frame: P_c = R P + t (world -> camera)."""
    return np.asarray(P_world, float).reshape(-1, 3) @ np.asarray(R, float).T + np.asarray(t, float).ravel()


def project(P_world, R, t, K, dist_k=NO_DISTORTION) -> np.ndarray:
    """Pixels (N, 2) of world points (N, 3) seen by the camera at pose (R, t), world -> camera
    (cv2.projectPoints to distorted normalised coordinates, then K)."""
    P = np.asarray(P_world, float).reshape(-1, 1, 3)
    rvec = cv2.Rodrigues(np.asarray(R, float))[0]
    xd = cv2.projectPoints(P, rvec, np.asarray(t, float).reshape(3, 1), np.eye(3), plumb_bob(dist_k))[0]
    return np.column_stack(normalised_to_pixel(xd[:, 0, 0], xd[:, 0, 1], K))


def distort(x, y, dist_k):
    """Distorted normalised coordinates (x_d, y_d) of normalised (x, y) (cv2.projectPoints of (x, y, 1))."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    P = np.stack([x.ravel(), y.ravel(), np.ones(x.size)], axis=-1).reshape(-1, 1, 3)
    xd = cv2.projectPoints(P, np.zeros(3), np.zeros(3), np.eye(3), plumb_bob(dist_k))[0].reshape(-1, 2)
    return xd[:, 0].reshape(x.shape), xd[:, 1].reshape(x.shape)


def undistort(x_d, y_d, dist_k, iterations: int = 30):
    """Undistorted normalised (x, y) of distorted (x_d, y_d): cv2.undistortPoints with `iterations`
    fixed-point steps (it converges for the mild distortion of real lenses)."""
    x_d, y_d = np.asarray(x_d, float), np.asarray(y_d, float)
    if not np.any(dist_k):
        return x_d.copy(), y_d.copy()
    p = np.stack([x_d.ravel(), y_d.ravel()], axis=-1).reshape(-1, 1, 2)
    criteria = (cv2.TERM_CRITERIA_COUNT, int(iterations), 0.0)
    xy = cv2.undistortPoints(p, np.eye(3), plumb_bob(dist_k), criteria=criteria).reshape(-1, 2)
    return xy[:, 0].reshape(x_d.shape), xy[:, 1].reshape(x_d.shape)


def pixel_to_ray(u, v, K, dist_k=NO_DISTORTION, iterations: int = 30) -> np.ndarray:
    """Unit rays (..., 3) in the optical frame through pixels (u, v): K^-1, undistort, normalise."""
    x, y = undistort(*pixel_to_normalised(u, v, K), dist_k, iterations)
    rays = np.stack([x, y, np.ones_like(x)], axis=-1)
    return rays / np.linalg.norm(rays, axis=-1, keepdims=True)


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
