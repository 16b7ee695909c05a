"""Nodes that stand in for the TurtleBot's drivers (and Gazebo's plugins) on a `TurtleBotSim`."""

from hw2lib.robot import messages as M
from hw2lib.robot.graph import Node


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
    """/camera/image_raw (Image, rgb8) and /camera/camera_info (CameraInfo) at `rate` Hz."""

    name = "camera"
    rate = 10.0

    def setup(self):
        self.advertise("/camera/image_raw", "sensor_msgs/msg/Image")
        self.advertise("/camera/camera_info", "sensor_msgs/msg/CameraInfo")

    def tick(self, t):
        rgb = self.sim.image()
        h, w = rgb.shape[:2]
        self.publish("/camera/camera_info", M.camera_info(t, self.sim.K, w, h))
        self.publish("/camera/image_raw", M.image(t, rgb))
