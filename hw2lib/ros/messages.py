"""ROS message types from rosbags' typestore (ROS 2 Humble), plus the course's DetectedObject.

The messages are the typestore's own dataclasses, with ROS field names and layouts, so they
serialise to CDR for bags unchanged. ROS 2 spells CameraInfo's matrices `k` (flat 9) and `p` (flat
12); the course's ROS 1 spelled them K and P.
"""

import numpy as np
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from hw2lib import camera

DETECTED_OBJECT_MSG = """\
uint32 id
string name
float64 confidence
float64 distance
float64 thetaleft
float64 thetaright
float64[] corners
"""
DETECTED_OBJECT = "hw2_msgs/msg/DetectedObject"

TYPESTORE = get_typestore(Stores.ROS2_HUMBLE)
TYPESTORE.register(get_types_from_msg(DETECTED_OBJECT_MSG, DETECTED_OBJECT))
T = TYPESTORE.types

Time = T["builtin_interfaces/msg/Time"]
Header = T["std_msgs/msg/Header"]
Pose2D = T["geometry_msgs/msg/Pose2D"]
Twist = T["geometry_msgs/msg/Twist"]
Vector3 = T["geometry_msgs/msg/Vector3"]
Point = T["geometry_msgs/msg/Point"]
Quaternion = T["geometry_msgs/msg/Quaternion"]
Pose = T["geometry_msgs/msg/Pose"]
PoseWithCovariance = T["geometry_msgs/msg/PoseWithCovariance"]
TwistWithCovariance = T["geometry_msgs/msg/TwistWithCovariance"]
Odometry = T["nav_msgs/msg/Odometry"]
LaserScan = T["sensor_msgs/msg/LaserScan"]
Image = T["sensor_msgs/msg/Image"]
CameraInfo = T["sensor_msgs/msg/CameraInfo"]
RegionOfInterest = T["sensor_msgs/msg/RegionOfInterest"]
DetectedObject = T[DETECTED_OBJECT]
String = T["std_msgs/msg/String"]
Bool = T["std_msgs/msg/Bool"]


def stamp(t: float) -> Time:
    """builtin_interfaces/Time of a simulation time in seconds."""
    ns = int(round(t * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def header(t: float, frame_id: str = "") -> Header:
    return Header(stamp=stamp(t), frame_id=frame_id)


def pose2d(x: float, y: float, theta: float) -> Pose2D:
    return Pose2D(x=float(x), y=float(y), theta=float(theta))


def twist(v: float = 0.0, omega: float = 0.0) -> Twist:
    """A planar Twist: linear.x = v, angular.z = omega."""
    return Twist(linear=Vector3(x=float(v), y=0.0, z=0.0), angular=Vector3(x=0.0, y=0.0, z=float(omega)))


def yaw_quaternion(theta: float) -> Quaternion:
    return Quaternion(x=0.0, y=0.0, z=float(np.sin(theta / 2)), w=float(np.cos(theta / 2)))


def quaternion_yaw(q: Quaternion) -> float:
    return float(np.arctan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y**2 + q.z**2)))


def odometry(t: float, pose, v: float, omega: float) -> Odometry:
    """nav_msgs/Odometry in frame odom, child base_footprint, from a planar pose and twist."""
    x, y, th = pose
    cov = np.zeros(36)
    return Odometry(
        header=header(t, "odom"), child_frame_id="base_footprint",
        pose=PoseWithCovariance(pose=Pose(position=Point(x=float(x), y=float(y), z=0.0),
                                          orientation=yaw_quaternion(th)), covariance=cov),
        twist=TwistWithCovariance(twist=twist(v, omega), covariance=cov.copy()))


def odometry_pose2d(msg: Odometry) -> Pose2D:
    return pose2d(msg.pose.pose.position.x, msg.pose.pose.position.y, quaternion_yaw(msg.pose.pose.orientation))


def laser_scan(t: float, ranges, angle_increment: float, range_min: float, range_max: float,
               scan_time: float, frame_id: str = "base_scan") -> LaserScan:
    ranges = np.asarray(ranges, np.float32)
    n = len(ranges)
    return LaserScan(header=header(t, frame_id), angle_min=0.0, angle_max=float(angle_increment * (n - 1)),
                     angle_increment=float(angle_increment), time_increment=float(scan_time / n),
                     scan_time=float(scan_time), range_min=float(range_min), range_max=float(range_max),
                     ranges=ranges, intensities=np.zeros(n, np.float32))


def image(t: float, rgb: np.ndarray, frame_id: str = "camera_rgb_optical_frame") -> Image:
    """sensor_msgs/Image, encoding rgb8, row-major, step = 3 width."""
    rgb = np.ascontiguousarray(rgb, np.uint8)
    h, w = rgb.shape[:2]
    return Image(header=header(t, frame_id), height=h, width=w, encoding="rgb8", is_bigendian=0, step=3 * w,
                 data=rgb.reshape(-1))


def image_array(msg: Image) -> np.ndarray:
    """The (height, width, 3) uint8 array of an rgb8 Image."""
    if msg.encoding != "rgb8":
        raise ValueError(f"image encoding {msg.encoding!r}: expected rgb8")
    return np.asarray(msg.data, np.uint8).reshape(msg.height, msg.width, 3)


def camera_info(t: float, K: np.ndarray, width: int, height: int,
                frame_id: str = "camera_rgb_optical_frame") -> CameraInfo:
    """sensor_msgs/CameraInfo of an undistorted pinhole camera: d = 0, r = I, p = [K | 0]."""
    f = camera.camera_info_fields(K)
    return CameraInfo(header=header(t, frame_id), height=height, width=width, distortion_model=f["distortion_model"],
                      d=f["d"], k=f["k"], r=f["r"], p=f["p"], binning_x=0,
                      binning_y=0, roi=RegionOfInterest(x_offset=0, y_offset=0, height=0, width=0,
                                                        do_rectify=False))


def detected_object(id: int = 0, name: str = "", confidence: float = 0.0, distance: float = 0.0,
                    thetaleft: float = 0.0, thetaright: float = 0.0, corners=(0.0, 0.0, 0.0, 0.0)):
    """The course's DetectedObject; corners are [ymin, xmin, ymax, xmax] in pixels."""
    return DetectedObject(id=int(id), name=name, confidence=float(confidence), distance=float(distance),
                          thetaleft=float(thetaleft), thetaright=float(thetaright),
                          corners=np.asarray(corners, float))


def msgtype(msg) -> str:
    """The ROS type name of a message instance, e.g. 'geometry_msgs/msg/Twist'."""
    return msg.__msgtype__


def serialize(msg) -> bytes:
    return bytes(TYPESTORE.serialize_cdr(msg, msgtype(msg)))


def deserialize(data: bytes, type_name: str):
    return TYPESTORE.deserialize_cdr(data, type_name)


def ros2_type_name(name: str) -> str:
    """'geometry_msgs/Pose2D' (ROS 1 spelling) or 'geometry_msgs/msg/Pose2D' -> the ROS 2 name."""
    parts = name.strip().split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    full = "/".join(parts)
    if full not in TYPESTORE.types:
        raise ValueError(f"unknown message type {name!r} (e.g. geometry_msgs/Pose2D, geometry_msgs/Twist)")
    return full


def from_dict(type_name: str, values: dict | None = None):
    """Build a message from a (nested) dict the way `rostopic pub` reads YAML; missing fields are zero."""
    from rosbags.typesys.store import Nodetype

    type_name = ros2_type_name(type_name)
    values = dict(values or {})
    _, fields = TYPESTORE.fielddefs[type_name]
    names = [f for f, _ in fields]
    unknown = set(values) - set(names)
    if unknown:
        raise ValueError(f"{type_name} has no field(s) {sorted(unknown)}; fields are {names}")
    kwargs = {}
    for fname, (kind, detail) in fields:
        given = values.get(fname)
        if kind == Nodetype.NAME:
            kwargs[fname] = from_dict(detail, given)
        elif kind == Nodetype.BASE:
            base = detail[0]
            default = "" if base == "string" else (False if base == "bool" else 0)
            value = default if given is None else given
            kwargs[fname] = float(value) if base.startswith("float") else value
        else:
            kwargs[fname] = np.asarray(given if given is not None else [], float)
    return T[type_name](**kwargs)
