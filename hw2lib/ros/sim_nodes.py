"""Nodes that stand in for the TurtleBot's drivers (and Gazebo's plugins) on a `TurtleBotSim`."""

import numpy as np

from hw2lib.ros import messages as M
from hw2lib.ros.graph import Node


class SimNode(Node):
    """A node that reads or drives the simulated robot `sim` (a `TurtleBotSim`)."""

    def __init__(self, sim, name=None, rate=None):
        super().__init__(name, rate)
        self.sim = sim


class TurtleBotBase(SimNode):
    """The base: /cmd_vel (Twist) in; /odom (wheel odometry) and /ground_truth/pose (Pose2D) out.

    A /cmd_vel is applied at once (saturated to the robot's limits); odometry integrates the wheel
    encoders at `rate` Hz.
    """

    name = "turtlebot3_core"
    rate = 30.0

    def setup(self):
        self.subscribe("/cmd_vel", self.on_cmd_vel, "geometry_msgs/msg/Twist")
        self.advertise("/odom", "nav_msgs/msg/Odometry")
        self.advertise("/ground_truth/pose", "geometry_msgs/msg/Pose2D")

    def on_cmd_vel(self, msg):
        self.sim.set_cmd_vel(msg.linear.x, msg.angular.z)

    def tick(self, t):
        pose = self.sim.update_odometry(1.0 / self.rate)
        v, om = self.sim.odometry.twist
        self.publish("/odom", M.odometry(t, pose, v, om))
        self.publish("/ground_truth/pose", M.pose2d(*self.sim.pose()))


class LidarNode(SimNode):
    """/scan (LaserScan): 360 beams from angle 0, counter-clockwise, at `rate` Hz."""

    name = "lidar"
    rate = 5.0

    def setup(self):
        self.advertise("/scan", "sensor_msgs/msg/LaserScan")

    def tick(self, t):
        lidar = self.sim.lidar
        self.publish("/scan", M.laser_scan(t, lidar.scan(self.sim.data), lidar.angle_increment, lidar.range_min,
                                           lidar.range_max, 1.0 / self.rate))


class CameraNode(SimNode):
    """/camera/image_raw (Image, rgb8) and /camera/camera_info (CameraInfo) at `rate` Hz.

    `noise_std` > 0 adds seeded Gaussian pixel noise (in grey levels, per channel) to every frame,
    the sensor noise of a real camera (Problem 5's robustness scenarios vary it).
    """

    name = "camera"
    rate = 10.0

    def __init__(self, sim, name=None, rate=None, noise_std: float = 0.0, seed: int = 0):
        super().__init__(sim, name, rate)
        self.noise_std = float(noise_std)
        self.rng = np.random.default_rng(seed)

    def setup(self):
        self.advertise("/camera/image_raw", "sensor_msgs/msg/Image")
        self.advertise("/camera/camera_info", "sensor_msgs/msg/CameraInfo")

    def tick(self, t):
        rgb = self.sim.image()
        if self.noise_std > 0:
            noise = self.rng.normal(0.0, self.noise_std, rgb.shape).astype(np.float32)
            rgb = np.clip(rgb + noise, 0, 255).astype(np.uint8)
        h, w = rgb.shape[:2]
        self.publish("/camera/camera_info", M.camera_info(t, self.sim.K, w, h))
        self.publish("/camera/image_raw", M.image(t, rgb))
