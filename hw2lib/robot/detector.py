"""Problem 5's stop-sign detector node (the course's detector.py): camera + lidar -> DetectedObject.

Subscribes /camera/image_raw, /camera/camera_info and /scan; for each image it runs a detection
method (a function image -> `Detection` or None), turns the box's left and right edges into
heading angles through the pinhole model, reads the distance off the lidar between those angles
(the middle half of that arc, see `estimate_distance`),
and publishes a DetectedObject on /detector/stop_sign.

Pinhole model (OpenCV pixel convention, u right, v down): a pixel (u, v) is the direction
    x = (u - c_x) / f_x,  y = (v - c_y) / f_y,  z = 1
in the camera's optical frame (x right, y down, z forward), normalised to a unit vector. The heading
of a ray in the robot's frame (0 straight ahead, positive to the left) is theta = atan2(-x, z); the
camera and the lidar sit at the same (x, y) on the TurtleBot3, so the lidar beam at angle theta
looks the same way.

Methods (`METHODS`, chosen with `Detector(method=...)` or `hw2 sim --detector`):
- "color": the course's colour threshold R > G + B, the box of those pixels, score 0.99; plus a
  shape test the original did not have: each connected red region is kept only if it has white
  letters inside it (holes), so a plain red box is not called a stop sign. The largest such region
  wins.
- "cnn": Problem 4's retrained classifier with the convolutional scheme (`hw2lib.robot.stop_sign.cnn`).
"""

import importlib
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from hw2lib.angles import wrap_angle
from hw2lib.ros import messages as M
from hw2lib.ros.graph import Node

STOP_SIGN = "stop_sign"
COLOR_SCORE = 0.99
MIN_SIGN_PIXELS = 30  # red pixels of a region before it can be a sign
DISTANCE_MIDDLE = 0.5  # fraction of the box's arc whose lidar beams give the distance
MIN_LETTER_FRACTION = 0.03  # enclosed non-red pixels / filled region: the sign's white letters and ring


@dataclass(frozen=True)
class Detection:
    """One box: corners [ymin, xmin, ymax, xmax] in pixels (DetectedObject's order) and a score."""

    corners: tuple
    score: float
    name: str = STOP_SIGN


DetectFn = Callable[[np.ndarray], Detection | None]


def red_mask(rgb: np.ndarray) -> np.ndarray:
    """The course's colour threshold: pixels with R > G + B."""
    rgb = rgb.astype(np.int16)
    return rgb[..., 0] > rgb[..., 1] + rgb[..., 2]


def letter_fraction(region: np.ndarray, cut=(False, False, False, False)) -> float:
    """Fraction of a region's filled outline that is enclosed non-region pixels (holes: the sign's letters).

    `cut` says which sides of the crop (top, bottom, left, right) are the image border: there the
    region goes on beyond the image, so the border is closed between the region's first and last
    pixel on it (letters cut by the image edge still count as enclosed).
    """
    from scipy.ndimage import binary_fill_holes

    padded = np.pad(region, 1)
    for side, is_cut in enumerate(cut):
        if not is_cut:
            continue
        edge = [region[0], region[-1], region[:, 0], region[:, -1]][side]
        touch = np.flatnonzero(edge)
        if len(touch):
            span = slice(touch[0] + 1, touch[-1] + 2)
            if side < 2:
                padded[0 if side == 0 else -1, span] = True
            else:
                padded[span, 0 if side == 2 else -1] = True
    filled = binary_fill_holes(padded)[1:-1, 1:-1]
    return float((filled & ~region).sum() / max(filled.sum(), 1))


def color_detector(rgb: np.ndarray, require_letters: bool = True) -> Detection | None:
    """The colour method: box of the largest red (R > G + B) region, score 0.99.

    With `require_letters` (default) a region counts only if at least MIN_LETTER_FRACTION of it is
    enclosed white (the STOP letters and the inner ring), which a plain red object does not have;
    `require_letters=False` is the course's detector exactly (the box of every red pixel).
    """
    import cv2

    mask = red_mask(rgb)
    if mask.sum() < MIN_SIGN_PIXELS:
        return None
    if not require_letters:
        rows, cols = np.nonzero(mask)
        return Detection((float(rows.min()), float(cols.min()), float(rows.max()), float(cols.max())), COLOR_SCORE)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask.view(np.uint8), connectivity=8)
    order = np.argsort(-stats[1:, cv2.CC_STAT_AREA]) + 1  # largest region first
    for k in order[stats[order, cv2.CC_STAT_AREA] >= MIN_SIGN_PIXELS]:
        x, y, w, h = stats[k, :4]
        region = labels[y:y + h, x:x + w] == k
        cut = (y == 0, y + h == mask.shape[0], x == 0, x + w == mask.shape[1])
        if letter_fraction(region, cut) >= MIN_LETTER_FRACTION:
            return Detection((float(y), float(x), float(y + h - 1), float(x + w - 1)), COLOR_SCORE)
    return None


def cnn_method(**options) -> DetectFn:
    """Problem 5's CNN method (`hw2lib.robot.stop_sign.cnn`, which builds on this module's `Detection`),
    imported when first asked for: it pulls in torch and Problem 4."""
    cnn = importlib.import_module("hw2lib.robot.stop_sign.cnn")
    return cnn.cnn_detector(**options)


METHODS: dict[str, Callable[..., DetectFn]] = {"color": lambda **_: color_detector, "cnn": cnn_method}


def make_method(method: "str | DetectFn", **options) -> DetectFn:
    """A detection function from a method name in METHODS, or `method` itself if it is callable."""
    if callable(method):
        return method
    if method not in METHODS:
        raise ValueError(f"detector method {method!r}: expected one of {', '.join(METHODS)}")
    return METHODS[method](**options)


def beams_between(angles: np.ndarray, thetaleft: float, thetaright: float) -> np.ndarray:
    """Mask of beam angles inside the arc from thetaright counter-clockwise to thetaleft."""
    span = float(np.mod(thetaleft - thetaright, 2 * np.pi))
    return np.mod(angles - thetaright, 2 * np.pi) <= span


def estimate_distance(thetaleft: float, thetaright: float, ranges, angle_min: float = 0.0,
                      angle_increment: float = np.pi / 180, middle: float = DISTANCE_MIDDLE) -> float:
    """Mean of the valid lidar ranges (REP 117: finite and > 0) between the two headings, NaN if none.

    The course took every beam between the box's edges. Its beams at the edges pass beside the sign
    (the lidar plane cuts the octagon below its widest row, and a 5 Hz scan lags the image), and a
    few returns from the wall behind pull the mean up by 0.3 m and more in about one frame in ten
    (measured on the signs world). So only the `middle` fraction of the arc (default the middle half)
    is used; `middle=1` is the course's estimate.
    """
    ranges = np.asarray(ranges, float)
    angles = angle_min + angle_increment * np.arange(len(ranges))
    span = float(np.mod(thetaleft - thetaright, 2 * np.pi))
    trim = (1.0 - middle) / 2 * span
    inside = beams_between(angles, thetaleft - trim, thetaright + trim) & np.isfinite(ranges) & (ranges > 0)
    return float(ranges[inside].mean()) if inside.any() else float("nan")


class Detector(Node):
    """The detector node: /camera/image_raw + /camera/camera_info + /scan -> /detector/stop_sign.

    `method`: "color" (default), "cnn", or any function image -> Detection | None. `rate`: None
    processes every image as it arrives; a rate (Hz) processes the latest image at that rate instead
    (for a slow method such as the CNN). `drop_rate`: the fraction of detections dropped at random
    (seeded), to test what a flaky detector does downstream. `min_score`: boxes below it are ignored.
    """

    name = "detector"
    rate = None

    def __init__(self, method="color", rate: float | None = None, drop_rate: float = 0.0, seed: int = 0,
                 min_score: float = 0.5, **method_options):
        super().__init__(None, rate)
        self.detect = make_method(method, **method_options)
        self.method = method if isinstance(method, str) else getattr(method, "__name__", "custom")
        self.drop_rate, self.min_score = float(drop_rate), float(min_score)
        self.rng = np.random.default_rng(seed)
        self.fx = self.fy = self.cx = self.cy = None
        self.laser = None  # (ranges, angle_min, angle_increment) of the last scan
        self.pending = None
        self.count = 0
        self.log: list[tuple[float, Detection, float]] = []  # (t, detection, distance) of every box found

    def setup(self):
        self.subscribe("/camera/camera_info", self.camera_info_callback, "sensor_msgs/msg/CameraInfo")
        self.subscribe("/scan", self.laser_callback, "sensor_msgs/msg/LaserScan")
        self.subscribe("/camera/image_raw", self.camera_callback, "sensor_msgs/msg/Image")
        self.advertise("/detector/stop_sign", M.DETECTED_OBJECT)

    def camera_info_callback(self, msg):
        """Store the intrinsics f_x, f_y, c_x, c_y of the camera from its CameraInfo message.

        K is the 3x3 camera matrix [[f_x, 0, c_x], [0, f_y, c_y], [0, 0, 1]], stored row-major as a
        flat 9-array; P = [K' | t] is the 3x4 projection matrix, a flat 12-array. ROS 2 spells these
        fields `k` and `p` (lower case); the course's ROS 1 spelled them `K` and `P`.
        """
        ### BEGIN SOLUTION [P5 (iii) camera_info_callback] set self.fx, fy, cx, cy from the CameraInfo (msg.k or msg.p)
        K = np.asarray(msg.k, float).reshape(3, 3)
        self.fx, self.fy = float(K[0, 0]), float(K[1, 1])
        self.cx, self.cy = float(K[0, 2]), float(K[1, 2])
        ### END SOLUTION

    def project_pixel_to_ray(self, u: float, v: float) -> np.ndarray:
        """The unit vector (x, y, z) in the camera frame through pixel (u, v).

        With the pinhole model, (u, v) = (f_x x/z + c_x, f_y y/z + c_y), so the ray is
        (x, y, z) = ((u - c_x)/f_x, (v - c_y)/f_y, 1) / ||.||.
        """
        ### BEGIN SOLUTION [P5 (iv) project_pixel_to_ray] the unit camera-frame ray through pixel (u, v)
        ray = np.array([(u - self.cx) / self.fx, (v - self.cy) / self.fy, 1.0])
        return ray / np.linalg.norm(ray)
        ### END SOLUTION

    def laser_callback(self, msg):
        self.laser = (np.asarray(msg.ranges, float), float(msg.angle_min), float(msg.angle_increment))

    def camera_callback(self, msg):
        if self.rate:
            self.pending = msg
        else:
            self.process(msg)

    def tick(self, t):
        if self.pending is not None:
            msg, self.pending = self.pending, None
            self.process(msg)

    def headings(self, corners) -> tuple[float, float]:
        """(thetaleft, thetaright): the headings of the box's left and right edges at its middle row."""
        ymin, xmin, ymax, xmax = corners
        v = (ymin + ymax) / 2
        left, right = self.project_pixel_to_ray(xmin, v), self.project_pixel_to_ray(xmax, v)
        return (float(wrap_angle(np.arctan2(-left[0], left[2]))), float(wrap_angle(np.arctan2(-right[0], right[2]))))

    def process(self, msg) -> None:
        """Detect in one image; publish a DetectedObject if a box is found (and not dropped)."""
        if self.fx is None:
            return  # no CameraInfo yet
        found = self.detect(M.image_array(msg))
        if found is None or found.score < self.min_score:
            return
        thetaleft, thetaright = self.headings(found.corners)
        distance = estimate_distance(thetaleft, thetaright, *self.laser) if self.laser else float("nan")
        self.log.append((self.now, found, distance))
        if self.drop_rate and self.rng.random() < self.drop_rate:
            return
        self.count += 1
        self.publish("/detector/stop_sign", M.detected_object(
            self.count, found.name, found.score, distance, thetaleft, thetaright, found.corners))
