"""A TurtleBot3 burger in MJCF, written for this project from the published dimensions.

Frames follow the TurtleBot3 URDF: the robot body is `base_footprint` on the floor; the wheel axle
(`base_link`) is 0.033 m above it; the lidar (`base_scan`) and the camera sit at (-0.032, 0, .)
from the axle. Two wheel hinges carry velocity actuators (torque = kv (qdot_ref - qdot)); a
frictionless ball caster at the back closes the support triangle.

Geom groups: 0 world (seen by lidar and cameras), 1 world decoration, 3 the robot (hidden from its
own lidar and camera).
"""

import numpy as np

WHEEL_RADIUS = 0.033  # m (wheel diameter 0.066)
WHEEL_SEPARATION = 0.160  # m
WHEEL_WIDTH = 0.018
MAX_LINEAR = 0.22  # m/s, TurtleBot3 burger
MAX_ANGULAR = 2.84  # rad/s, TurtleBot3 burger
MAX_WHEEL_SPEED = MAX_LINEAR / WHEEL_RADIUS  # rad/s
LIDAR_OFFSET = np.array([-0.032, 0.0, 0.172 + WHEEL_RADIUS])  # base_scan from base_footprint
CAMERA_OFFSET = np.array([-0.032, 0.0, 0.198])  # camera frame from base_footprint (TurtleBot3 burger)
CAMERA_SIZE = 300  # px, square
CAMERA_HFOV = 1.3962634  # rad (80 degrees)
ROBOT_GROUP = 3
WHEEL_KV = 0.08  # N m s/rad, velocity servo gain
WHEEL_TORQUE = 1.0  # N m, Dynamixel XL430 stall torque


def robot_body_xml(x: float = 0.0, y: float = 0.0, theta: float = 0.0) -> str:
    """The robot as an MJCF <body> with a free joint, starting at pose (x, y, theta)."""
    half_sep = WHEEL_SEPARATION / 2
    lx, _, lz = LIDAR_OFFSET
    cx, _, cz = CAMERA_OFFSET
    fovy = np.degrees(CAMERA_HFOV)  # square image: vertical FOV equals horizontal FOV
    g = ROBOT_GROUP
    return f"""
    <body name="base_footprint" pos="{x} {y} 0.001" euler="0 0 {theta}">
      <freejoint name="root"/>
      <geom name="chassis" type="box" pos="-0.032 0 {0.010 + 0.0715 + 0.002}" size="0.070 0.070 0.0715"
            rgba="0.15 0.15 0.15 1" mass="0.82" group="{g}" contype="2" conaffinity="1"/>
      <geom name="plate" type="cylinder" pos="-0.032 0 {0.158}" size="0.066 0.003" rgba="0.1 0.1 0.1 1"
            mass="0.02" group="{g}" contype="0" conaffinity="0"/>
      <geom name="lidar_mount" type="cylinder" pos="{lx} 0 {lz - 0.012}" size="0.035 0.020"
            rgba="0.25 0.25 0.3 1" mass="0.05" group="{g}" contype="0" conaffinity="0"/>
      <geom name="caster" type="sphere" pos="-0.081 0 0.010" size="0.010" rgba="0.6 0.6 0.6 1" mass="0.01"
            condim="1" priority="1" friction="0 0 0" group="{g}" contype="2" conaffinity="1"/>
      <site name="lidar" pos="{lx} 0 {lz}" size="0.005"/>
      <site name="base" pos="0 0 0" size="0.005"/>
      <camera name="camera" pos="{cx} 0 {cz}" xyaxes="0 -1 0 0 0 1" fovy="{fovy:.6f}"/>
{_wheel_xml("wheel_left", half_sep)}{_wheel_xml("wheel_right", -half_sep)}
    </body>"""


def _wheel_xml(name: str, y: float) -> str:
    """One wheel: a hinge, a visual cylinder, and a sphere that touches the floor (a flat cylinder
    scrubs when turning)."""
    r, g = WHEEL_RADIUS, ROBOT_GROUP
    return f"""
      <body name="{name}" pos="0 {y} {r}">
        <joint name="{name}" type="hinge" axis="0 1 0" armature="1e-4"/>
        <geom type="cylinder" size="{r} {WHEEL_WIDTH / 2}" zaxis="0 1 0" rgba="0.05 0.05 0.05 1" mass="0.03"
              group="{g}" contype="0" conaffinity="0"/>
        <geom type="sphere" size="{r}" rgba="0 0 0 0" mass="0.001" friction="1.2 0.005 0.0001" group="{g}"
              contype="2" conaffinity="1"/>
      </body>"""


def actuators_xml() -> str:
    """Velocity servos on both wheel hinges (rad/s references), torque-limited."""
    limit = 1.5 * MAX_WHEEL_SPEED
    return "".join(
        f'<velocity name="{side}" joint="{side}" kv="{WHEEL_KV}" ctrlrange="{-limit} {limit}" '
        f'forcerange="{-WHEEL_TORQUE} {WHEEL_TORQUE}"/>'
        for side in ("wheel_left", "wheel_right"))


def saturate_twist(v: float, omega: float) -> tuple[float, float]:
    """Clip (v, omega) to the burger's limits, then scale both so neither wheel exceeds its top speed.

    Scaling both keeps the curvature omega / v, so the robot still drives the commanded arc.
    """
    v = float(np.clip(v, -MAX_LINEAR, MAX_LINEAR))
    omega = float(np.clip(omega, -MAX_ANGULAR, MAX_ANGULAR))
    left, right = twist_to_wheel_speeds(v, omega)
    excess = max(abs(left), abs(right)) / MAX_WHEEL_SPEED
    if excess > 1:
        v, omega = v / excess, omega / excess
    return v, omega


def twist_to_wheel_speeds(v: float, omega: float) -> tuple[float, float]:
    """Differential drive inverse kinematics: wheel rates (rad/s) = (v -+ omega L/2) / r."""
    return ((v - omega * WHEEL_SEPARATION / 2) / WHEEL_RADIUS,
            (v + omega * WHEEL_SEPARATION / 2) / WHEEL_RADIUS)
