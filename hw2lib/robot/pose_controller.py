"""Problem 0's student file: the pose controller of HW1 (the "parking" law of Aicardi et al. 1995),
as a node; the student writes `get_ctrl_output`.

With rho the distance to the goal, alpha the angle from the heading to the line of sight to the
goal and delta the angle of that line in the goal frame,
    alpha = wrap(atan2(y_g - y, x_g - x) - th),   delta = wrap(alpha + th - th_g),
    V  = K1 rho cos(alpha),
    om = K2 alpha + K1 (sin(alpha) cos(alpha) / alpha) (alpha + K3 delta),
saturated to |V| <= V_MAX, |om| <= OM_MAX, and zero once rho < RHO_STOP (HW1: stop when rho < 0.03).

Departure from HW1 (on by default, `PoseController(align_heading=False)` gives the pure law): the
law's heading converges only as rho -> 0, so stopped at rho < 0.03 it leaves the heading 0.06-0.70
rad off the goal's from the test starts (in the simulator and in pure kinematics), which misses the
supervisor's THETA_EPS = 0.3 from some of them. With `align_heading` the node, on arrival, turns in
place, om = K2 wrap(th_g - th), until |th_g - th| < THETA_ALIGN, and then stays parked until a new
goal comes.
"""

import numpy as np

from hw2lib.angles import wrap_angle
from hw2lib.ros import messages as M
from hw2lib.ros.graph import Node

K1, K2, K3 = 0.4, 0.8, 0.8
V_MAX, OM_MAX = 0.2, 1.0
RHO_STOP = 0.03  # m
THETA_ALIGN = 0.05  # rad, final turn-in-place tolerance
RATE = 10.0  # Hz


def get_ctrl_output(pose, goal, k1: float = K1, k2: float = K2, k3: float = K3, v_max: float = V_MAX,
                    om_max: float = OM_MAX, rho_stop: float = RHO_STOP) -> tuple[float, float]:
    """(V, om) of the parking law for the robot at `pose` (x, y, th) and `goal` (x_g, y_g, th_g):
    the module docstring's law, saturated to |V| <= v_max, |om| <= om_max, (0, 0) once rho < rho_stop.

    The handout's get_ctrl_output (HW1), here a function of the pose and the goal so that the node,
    the notebook and the tests share it."""
    ### BEGIN SOLUTION [P0 (v) get_ctrl_output] the parking law: V, om from rho, alpha, delta, saturated
    x, y, th = pose
    xg, yg, thg = goal
    rho = float(np.hypot(xg - x, yg - y))
    if rho < rho_stop:
        return 0.0, 0.0
    alpha = float(wrap_angle(np.arctan2(yg - y, xg - x) - th))
    delta = float(wrap_angle(alpha + th - thg))
    sinc_cos = np.sinc(alpha / np.pi) * np.cos(alpha)  # sin(a) cos(a) / a, = 1 at a = 0
    V = k1 * rho * np.cos(alpha)
    om = k2 * alpha + k1 * sinc_cos * (alpha + k3 * delta)
    return float(np.clip(V, -v_max, v_max)), float(np.clip(om, -om_max, om_max))
    ### END SOLUTION


def turn_in_place_rate(pose, goal, k2: float = K2, om_max: float = OM_MAX, tol: float = THETA_ALIGN) -> float:
    """Turn-in-place rate om = K2 wrap(th_g - th) (saturated), 0 within `tol` of the goal heading."""
    error = float(wrap_angle(goal[2] - pose[2]))
    if abs(error) < tol:
        return 0.0
    return float(np.clip(k2 * error, -om_max, om_max))


# Where Problem 0's lab sends its goals (what `rostopic pub` sends in the lab): topic and message type.
LAB_GOAL = ("/cmd_pose", "geometry_msgs/msg/Pose2D")


class PoseController(Node):
    """Subscribes /cmd_pose (Pose2D), publishes /cmd_vel (Twist) at 10 Hz.

    Parameter `sim` (as in the course): True uses the simulator's ground truth (/ground_truth/pose),
    False the wheel odometry (/odom). No goal yet: publishes nothing.

    `align_heading=True` (default) is a departure from HW1: once rho < RHO_STOP the node turns in
    place to the goal heading (`turn_in_place_rate`) before it parks, because the pure law stops with
    heading errors of 0.06-0.70 rad and so can miss THETA_EPS. `align_heading=False` is the HW1 law
    exactly: it parks (V = om = 0) as soon as rho < RHO_STOP, whatever the heading.

    `goal_timeout` (s, default None: a goal holds until the next one, as `rostopic pub` sends it once)
    is how the course's controller obeyed the supervisor: a goal is followed only while it keeps
    coming; once the last /cmd_pose is older than `goal_timeout` the node publishes one zero twist
    and then stays silent (so a supervisor in STOP, or teleop in MANUAL, has /cmd_vel to itself).
    """

    name = "pose_controller"
    rate = RATE

    def __init__(self, name=None, rate=None, gains=(K1, K2, K3), align_heading: bool = True,
                 goal_timeout: float | None = None):
        super().__init__(name, rate)
        self.goal_timeout = goal_timeout
        self.goal_time = -np.inf
        self.stale = False
        self.gains = gains
        self.align_heading = align_heading
        self.goal = None
        self.pose = None
        self.last_cmd = (0.0, 0.0)
        self.parked = False

    def setup(self):
        self.setup_pose_and_output()
        topic, msgtype = LAB_GOAL
        self.subscribe(topic, self.on_goal, msgtype)

    def setup_pose_and_output(self):
        """Subscribe the pose (ground truth or odometry, by the `sim` parameter); advertise /cmd_vel."""
        self.use_ground_truth = bool(self.graph.get_param("sim", True))
        pose_topic = "/ground_truth/pose" if self.use_ground_truth else "/odom"
        self.subscribe(pose_topic, self.on_pose)
        self.advertise("/cmd_vel", "geometry_msgs/msg/Twist")

    def on_goal(self, msg):
        self.goal = (msg.x, msg.y, msg.theta)
        self.goal_time = self.now
        self.parked = self.stale = False

    def on_pose(self, msg):
        if msg.__msgtype__ == "nav_msgs/msg/Odometry":
            msg = M.odometry_pose2d(msg)
        self.pose = (msg.x, msg.y, msg.theta)

    def tick(self, t):
        if self.goal is None or self.pose is None or self.stale:
            return
        if self.goal_timeout is not None and t - self.goal_time > self.goal_timeout:
            self.stale, self.last_cmd = True, (0.0, 0.0)
        elif self.parked:
            self.last_cmd = (0.0, 0.0)
        elif np.hypot(self.goal[0] - self.pose[0], self.goal[1] - self.pose[1]) < RHO_STOP:
            om = turn_in_place_rate(self.pose, self.goal, self.gains[1]) if self.align_heading else 0.0
            self.parked = om == 0.0
            self.last_cmd = (0.0, om)
        else:
            self.last_cmd = get_ctrl_output(self.pose, self.goal, *self.gains)
        self.publish("/cmd_vel", M.twist(*self.last_cmd))


SUPERVISED_GOAL_TIMEOUT = 1.5 / RATE  # s: a goal is followed only while the supervisor keeps sending it


class SupervisedPoseController(PoseController):
    """Problem 5's pose controller: fed by the supervisor, which sends its goal ten times a second.

    It follows a goal only while goals keep coming (`goal_timeout`, 0.15 s: one and a half ticks at
    10 Hz), so when the supervisor stops sending (STOP, IDLE) the robot stops, and in MANUAL teleop
    has /cmd_vel to itself. Problem 0's `PoseController` keeps a goal until the next one.
    """

    def __init__(self, name=None, rate=None, gains=(K1, K2, K3), align_heading: bool = True,
                 goal_timeout: float | None = SUPERVISED_GOAL_TIMEOUT):
        super().__init__(name, rate, gains, align_heading, goal_timeout)

    def setup(self):
        self.setup_pose_and_output()
        ### BEGIN SOLUTION [P5 (ii) controller subscription] subscribe on_goal to the supervisor's goal topic
        self.subscribe("/cmd_pose", self.on_goal, "geometry_msgs/msg/Pose2D")
        ### END SOLUTION
