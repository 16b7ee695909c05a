"""The stop-sign detector: CameraInfo, pixel rays and headings against the pinhole geometry, the lidar
distance, the colour method on rendered frames (boxes against the projected sign outline)."""

import numpy as np
import pytest

from hw2lib.robot.detector import Detector, color_detector, estimate_distance, red_mask
from hw2lib.ros import messages as M
from hw2lib.ros.graph import Graph


def connected_detector(**kw):
    det = Detector(**kw)
    det.connect(Graph())
    return det


def test_camera_info_callback_reads_fx_fy_cx_cy():
    det = connected_detector()
    K = np.array([[412.5, 0, 161.25], [0, 398.0, 117.5], [0, 0, 1]])
    det.camera_info_callback(M.camera_info(0.0, K, 320, 240))
    assert (det.fx, det.fy, det.cx, det.cy) == (412.5, 398.0, 161.25, 117.5)


def test_project_pixel_to_ray_is_the_unit_direction_of_the_projected_point():
    rng = np.random.default_rng(0)
    det = connected_detector()
    fx, fy, cx, cy = 300.0, 280.0, 155.0, 122.0
    det.camera_info_callback(M.camera_info(0.0, np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1]]), 310, 244))
    points = rng.uniform([-2, -1.5, 0.3], [2, 1.5, 6], (50, 3))  # optical frame, in front of the camera
    for X, Y, Z in points:
        u, v = fx * X / Z + cx, fy * Y / Z + cy
        ray = det.project_pixel_to_ray(u, v)
        assert np.linalg.norm(ray) == pytest.approx(1.0)
        assert ray == pytest.approx(np.array([X, Y, Z]) / np.linalg.norm([X, Y, Z]), abs=1e-12)


def test_headings_of_pixels_match_the_bearing_of_world_points():
    """A world point projected by the simulator's camera; the detector's heading of its pixel equals the
    point's bearing from the camera in the robot frame (left positive)."""
    from hw2lib.sim.simulator import TurtleBotSim

    sim = TurtleBotSim(renderer="raycast", camera_size=120)
    sim.reset((0.3, -0.2, 0.7))
    det = connected_detector()
    det.camera_info_callback(M.camera_info(0.0, sim.K, 120, 120))
    rng = np.random.default_rng(1)
    cam_xy = sim.data.cam_xpos[sim.camera.camera_id][:2]
    for _ in range(20):
        bearing, dist = rng.uniform(-0.6, 0.6), rng.uniform(0.5, 3.0)
        p = np.array([*(cam_xy + dist * np.array([np.cos(0.7 + bearing), np.sin(0.7 + bearing)])), 0.198])
        (u, v), = sim.camera.world_to_pixel(sim.data, p)[0]
        left, right = det.headings((v, u, v, u))
        assert left == pytest.approx(bearing, abs=1e-6) and right == pytest.approx(bearing, abs=1e-6)
    sim.close()


def test_estimate_distance_mean_between_the_angles_across_zero_and_nan_without_returns():
    inc = np.pi / 180
    ranges = np.full(360, 3.0)
    ranges[355:] = 0.5
    ranges[:6] = 0.5  # a sign straight ahead, beams -5 .. +5 degrees
    ranges[0] = np.inf  # no return: not counted
    left, right = np.radians(5.0), np.radians(-5.0)
    assert estimate_distance(left, right, ranges, 0.0, inc) == pytest.approx(0.5)
    assert estimate_distance(left, right, ranges, 0.0, inc, middle=1.0) == pytest.approx(0.5)
    wide = estimate_distance(np.radians(10), np.radians(-10), ranges, 0.0, inc, middle=1.0)
    assert wide == pytest.approx((10 * 0.5 + 10 * 3.0) / 20)  # the course's mean over the whole arc
    ranges[350:] = np.inf
    ranges[:10] = -np.inf  # REP 117: too close
    assert np.isnan(estimate_distance(left, right, ranges, 0.0, inc))


def render_at(pose, world=None, size=120):
    from hw2lib.sim.simulator import TurtleBotSim

    sim = TurtleBotSim(world, renderer="raycast", camera_size=size)
    sim.reset(pose)
    return sim, sim.image()


def test_colour_method_boxes_the_sign_where_the_geometry_projects_it():
    from hw2lib.sim.worlds import STOP_SIGN_POSE, stop_sign_outline

    for pose in [(0.25, -1.2, -1.5), (0.2, -0.8, -1.4), (0.35, -1.45, -1.75)]:
        sim, rgb = render_at(pose)
        truth = sim.camera.bounding_box(sim.data, stop_sign_outline(STOP_SIGN_POSE))
        found = color_detector(rgb)
        assert found is not None and found.score == 0.99, pose
        # pixel extents of the detected box (corners are the centres of its extreme pixels) vs the outline's box
        a = np.array(found.corners) + [-0.5, -0.5, 0.5, 0.5]
        b = np.array(truth)
        assert (a[:2] >= b[:2] - 1).all() and (a[2:] <= b[2:] + 1).all(), (pose, a, b)  # inside the outline
        # the red face spans 0.8 of the outline (a white rim around it), so at least ~0.7 of its width and height
        assert ((a[2:] - a[:2]) / (b[2:] - b[:2]) > 0.65).all(), (pose, a, b)
        sim.close()


def test_a_red_box_is_not_a_sign_but_the_courses_plain_threshold_says_it_is():
    from hw2lib.sim.worlds import signs_world

    world = signs_world(stop_signs=[], red_boxes=[(0.6, 0.0, 0.3, 0.2)])
    sim, rgb = render_at((0.0, 0.0, 0.0), world)
    assert red_mask(rgb).sum() > 200  # the box is in view and red by R > G + B
    assert color_detector(rgb) is None
    assert color_detector(rgb, require_letters=False) is not None  # the original method would stop here
    sim.close()


def test_detector_node_distance_and_nan_without_lidar():
    from hw2lib.robot.lab.run import Robot
    from hw2lib.sim.worlds import STOP_SIGN_POSE

    got = []
    for lidar_hz in (5.0, None):
        robot = Robot(camera_hz=10, lidar_hz=lidar_hz, renderer="raycast", camera_size=120,
                      start=(0.25, -1.5, -1.5))
        det = robot.add(Detector())
        robot.graph.subscribe("/detector/stop_sign", got.append)
        robot.run(0.25)
        robot.close()
        if lidar_hz:
            # truth: from the lidar (base - 0.032 m along the heading) to the board's front face (y = -1.99)
            lidar_xy = np.array([0.25, -1.5]) - 0.032 * np.array([np.cos(-1.5), np.sin(-1.5)])
            face = np.hypot(STOP_SIGN_POSE[0] - lidar_xy[0], STOP_SIGN_POSE[1] + 0.01 - lidar_xy[1])
            assert got[-1].distance == pytest.approx(face, abs=0.05)
            assert got[-1].thetaleft > got[-1].thetaright
            assert len(got[-1].corners) == 4 and got[-1].name == "stop_sign"
        else:
            assert np.isnan(got[-1].distance) and det.count == 3


def test_dropped_detections_are_seeded():
    counts = []
    for _ in range(2):
        det = connected_detector(drop_rate=0.3, seed=5)
        det.camera_info_callback(M.camera_info(0.0, np.array([[100.0, 0, 59.5], [0, 100.0, 59.5], [0, 0, 1]]),
                                               120, 120))
        det.detect = lambda rgb: color_detector(rgb, require_letters=False)
        rgb = np.zeros((120, 120, 3), np.uint8)
        rgb[40:60, 50:70, 0] = 200
        for _ in range(200):
            det.process(M.image(0.0, rgb))
        counts.append(det.count)
    assert counts[0] == counts[1] and 110 < counts[0] < 170  # ~70% of 200 kept
