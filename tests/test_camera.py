"""hw2lib.camera (OpenCV's projectPoints / undistortPoints behind it) against the closed form of Zhang's
eq. 11-12 written out here (instructor-only: tests/ is not shipped to students)."""

import cv2
import numpy as np
import pytest

from hw2lib import camera

K = np.array([[512.0, 0.0, 328.5], [0.0, 478.0, 236.0], [0.0, 0.0, 1.0]])
K_SKEW = np.array([[500.0, 1.5, 320.0], [0.0, 470.0, 240.0], [0.0, 0.0, 1.0]])


def _scene(seed=0, n=200):
    """Random world points in front of a random camera pose (R, t), world -> camera."""
    rng = np.random.default_rng(seed)
    rvec = rng.normal(size=3) * 0.4
    R, _ = cv2.Rodrigues(rvec)
    t = np.array([0.05, -0.02, 0.6])
    P_cam = np.column_stack([rng.uniform(-0.3, 0.3, n), rng.uniform(-0.25, 0.25, n), rng.uniform(0.3, 1.2, n)])
    return (P_cam - t) @ R, R, t  # P_world with R P_world + t = P_cam


def closed_form(P_world, R, t, K_, dist_k):
    """Pixels of world points by eq. 11-12 directly: P_c = R P + t, x = X/Z, y = Y/Z, D = 1 + k1 r^2 + k2 r^4,
    [u v 1] = K [x D, y D, 1]."""
    Pc = P_world @ R.T + t
    x, y = Pc[:, 0] / Pc[:, 2], Pc[:, 1] / Pc[:, 2]
    r2 = x**2 + y**2
    D = 1 + dist_k[0] * r2 + dist_k[1] * r2**2
    return np.column_stack([K_[0, 0] * x * D + K_[0, 1] * y * D + K_[0, 2], K_[1, 1] * y * D + K_[1, 2]])


@pytest.mark.parametrize("dist_k", [(0.0, 0.0), (0.12, -0.03), (-0.25, 0.08)])
@pytest.mark.parametrize("K_", [K, K_SKEW], ids=["zero skew", "skew"])
def test_project_equals_the_closed_form(dist_k, K_):
    P, R, t = _scene()
    np.testing.assert_allclose(camera.project(P, R, t, K_, dist_k), closed_form(P, R, t, K_, dist_k), atol=1e-9)


def test_undistort_inverts_distort_and_matches_cv2():
    rng = np.random.default_rng(1)
    dist_k = (0.12, -0.03)
    uv = np.column_stack([rng.uniform(0, 640, 300), rng.uniform(0, 480, 300)])
    x_d, y_d = camera.pixel_to_normalised(uv[:, 0], uv[:, 1], K)
    x, y = camera.undistort(x_d, y_d, dist_k, iterations=50)
    ref = cv2.undistortPoints(uv.reshape(-1, 1, 2), K, np.array([*dist_k, 0, 0, 0])).reshape(-1, 2)
    np.testing.assert_allclose(np.column_stack([x, y]), ref, atol=1e-6)  # cv2 stops after 5 iterations
    back, _ = cv2.projectPoints(np.column_stack([x, y, np.ones_like(x)]).reshape(-1, 1, 3), np.zeros(3), np.zeros(3),
                                K, np.array([*dist_k, 0, 0, 0]))
    np.testing.assert_allclose(back.reshape(-1, 2), uv, atol=1e-8)  # OpenCV's forward model takes them home
    np.testing.assert_allclose(np.column_stack(camera.distort(x, y, dist_k)), np.column_stack([x_d, y_d]),
                               atol=1e-12)
    r2 = x**2 + y**2  # eq. 11 by hand
    D = 1 + dist_k[0] * r2 + dist_k[1] * r2**2
    np.testing.assert_allclose(np.column_stack(camera.distort(x, y, dist_k)), np.column_stack([x * D, y * D]),
                               atol=1e-12)
    u, v = camera.normalised_to_pixel(x_d, y_d, K)
    np.testing.assert_allclose(np.column_stack([u, v]), uv, atol=1e-9)


def test_pixel_to_ray_points_back_at_the_pixel():
    P, R, t = _scene(2)
    dist_k = (0.12, -0.03)
    uv = camera.project(P, R, t, K, dist_k)
    rays = camera.pixel_to_ray(uv[:, 0], uv[:, 1], K, dist_k, iterations=60)
    P_cam = camera.to_camera(P, R, t)
    np.testing.assert_allclose(np.linalg.norm(rays, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(rays, P_cam / np.linalg.norm(P_cam, axis=1, keepdims=True), atol=1e-9)


def test_bilinear_matches_cv2_remap():
    rng = np.random.default_rng(3)
    image = rng.integers(0, 256, (40, 50)).astype(np.float32)
    u, v = rng.uniform(0, 49, 500), rng.uniform(0, 39, 500)
    ref = cv2.remap(image, u.astype(np.float32).reshape(1, -1), v.astype(np.float32).reshape(1, -1),
                    cv2.INTER_LINEAR).ravel()
    np.testing.assert_allclose(camera.bilinear(image, u, v), ref, atol=0.05)  # remap: 5-bit fractions
    colour = np.dstack([image, 2 * image, 255 - image])
    np.testing.assert_allclose(camera.bilinear(colour, u, v)[:, 1], 2 * camera.bilinear(image, u, v), atol=1e-9)
    np.testing.assert_array_equal(camera.bilinear(image, np.array([49.0]), np.array([39.0])), image[39, 49])


def test_camera_info_fields():
    fields = camera.camera_info_fields(K, (0.12, -0.03))
    assert fields["distortion_model"] == "plumb_bob" and list(fields["d"]) == [0.12, -0.03, 0, 0, 0]
    np.testing.assert_array_equal(fields["p"].reshape(3, 4)[:, :3], K)
    np.testing.assert_array_equal(fields["k"].reshape(3, 3), K)


def test_intrinsics_from_fov_sees_the_field_of_view():
    K_ = camera.intrinsics_from_fov(640, 480, np.radians(60))
    ray = camera.pixel_to_ray(np.array([K_[0, 2]]), np.array([-0.5]), K_)[0]  # top edge of the image
    assert np.degrees(np.arctan2(-ray[1], ray[2])) == pytest.approx(30, abs=1e-9)
