"""Undistortion (the handout's Figure 4) and the ROS camera_calibration YAML.

Resampling an image into an ideal pinhole camera, where distorted pixels land after undistortion,
straight-line fits of corner rows, and the YAML fields. The camera model is `hw2lib.camera`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hw2lib import camera


def ideal_camera(A: np.ndarray, image_size) -> np.ndarray:
    """A square-pixel, zero-skew camera with the principal point at the image centre, f = mean(fx, fy).

    Not Figure 4's target camera (that is A itself); an example of another A_new for `undistort_image`."""
    w, h = image_size
    f = (A[0, 0] + A[1, 1]) / 2
    return np.array([[f, 0, (w - 1) / 2], [0, f, (h - 1) / 2], [0, 0, 1.0]])


def undistortion_map(A, dist_k, image_size, A_new=None):
    """Source pixel (map_u, map_v), each (h, w), for every pixel of the undistorted image.

    Output pixel [u v 1] -> normalised [x y 1] = A_new^-1 [u v 1] -> distorted (eq. 11) -> A (eq. 12).
    A_new defaults to A (as cv2.undistort). Values within 1e-9 of a whole pixel are snapped to it, so
    that k = 0 with A_new = A maps every pixel exactly onto itself.
    """
    w, h = image_size
    A_new = np.asarray(A if A_new is None else A_new, float)
    v, u = np.mgrid[0:h, 0:w].astype(float)
    x, y = camera.pixel_to_normalised(u, v, A_new)
    x_br, y_br = camera.distort(x, y, dist_k)
    maps = []
    for m in camera.normalised_to_pixel(x_br, y_br, np.asarray(A, float)):
        whole = np.rint(m)
        maps.append(np.where(np.abs(m - whole) < 1e-9, whole, m))
    return maps[0], maps[1]


def undistort_image(image: np.ndarray, A, dist_k, A_new=None) -> np.ndarray:
    """The image as an ideal pinhole camera A_new (default A) would see it: bilinear resampling of
    `undistortion_map`; pixels whose source lies outside the image (0 <= u <= w-1, 0 <= v <= h-1) are
    set to 0 (as cv2.undistort). With k = 0 and A_new = A the output is the input, exactly."""
    img = np.asarray(image, float)
    h, w = img.shape[:2]
    map_u, map_v = undistortion_map(A, dist_k, (w, h), A_new)
    inside = (map_u >= 0) & (map_v >= 0) & (map_u <= w - 1) & (map_v <= h - 1)
    if img.ndim == 3:
        inside = inside[..., None]
    out = np.where(inside, camera.bilinear(img, map_u, map_v), 0.0)
    if np.issubdtype(np.asarray(image).dtype, np.integer):
        return np.clip(np.rint(out), 0, 255).astype(np.asarray(image).dtype)
    return out


def undistort_points(points, A, dist_k, A_new=None, iterations: int = 50) -> np.ndarray:
    """Where pixels (N, 2) of the distorted image land in the undistorted one (camera A_new, default
    A): the inverse of `undistortion_map`, as cv2.undistortPoints with P = A_new. Eq. (11) is inverted
    by fixed-point iteration x = x_br / (1 + k1 r^2 + k2 r^4)."""
    p = np.asarray(points, float).reshape(-1, 2)
    A_new = np.asarray(A if A_new is None else A_new, float)
    x_br, y_br = camera.pixel_to_normalised(p[:, 0], p[:, 1], np.asarray(A, float))
    x, y = camera.undistort(x_br, y_br, dist_k, iterations)
    return np.column_stack(camera.normalised_to_pixel(x, y, A_new))


def line_fit(points):
    """Total-least-squares straight line through points (N, 2): (centroid, unit direction, signed
    perpendicular distances (N,) of the points from the line). A row of corners of a board seen by a
    pinhole camera lies on a line; lens distortion bends it."""
    p = np.asarray(points, float).reshape(-1, 2)
    c = p.mean(axis=0)
    _, _, Vt = np.linalg.svd(p - c)
    d = Vt[0]
    normal = np.array([-d[1], d[0]])
    return c, d, (p - c) @ normal


def read_calibration_yaml(path):
    """(A, dist_k, (w, h), camera_name) from a ROS camera_calibration YAML."""
    import yaml

    d = yaml.safe_load(Path(path).read_text())
    A = np.reshape(np.asarray(d["camera_matrix"]["data"], float), (3, 3))
    k = np.asarray(d["distortion_coefficients"]["data"] or [0.0, 0.0], float)[:2]
    return A, k, (d["image_width"], d["image_height"]), d.get("camera_name", "")
