"""Robot software: messages, the graph and its scheduler, the pose controller, teleop, bags."""

import numpy as np
import pytest

from hw2lib.robot.lab.run import POS_EPS, THETA_EPS, Robot, goal_errors, run_to_goal
from hw2lib.robot.lab.teleop import Teleop, apply_key, check_script, hold
from hw2lib.robot.pose_controller import OM_MAX, RHO_STOP, V_MAX, PoseController, get_ctrl_output
from hw2lib.ros import messages as M
from hw2lib.ros.bag import bag_topics, read_bag
from hw2lib.ros.graph import Graph, Node, Scheduler


def test_messages_round_trip_through_cdr():
    rng = np.random.default_rng(0)
    msgs = [M.pose2d(1, -2, 0.5), M.twist(0.1, -0.3), M.odometry(2.5, (1, 2, 0.3), 0.1, 0.2),
            M.laser_scan(0.2, rng.uniform(0.1, 10, 360), np.pi / 180, 0.1, 10, 0.2),
            M.image(0.1, rng.integers(0, 255, (4, 5, 3), dtype=np.uint8)),
            M.camera_info(0.0, np.array([[178.8, 0, 149.5], [0, 178.8, 149.5], [0, 0, 1]]), 300, 300),
            M.detected_object(1, "stop_sign", 0.99, 1.2, 0.1, -0.1, [10, 20, 30, 40])]
    for msg in msgs:
        back = M.deserialize(M.serialize(msg), M.msgtype(msg))
        assert M.serialize(back) == M.serialize(msg)
    info = msgs[5]
    assert len(info.k) == 9 and len(info.p) == 12 and info.p[2] == 149.5 and info.p[3] == 0
    assert M.msgtype(msgs[-1]) == "hw2_msgs/msg/DetectedObject"
    assert np.array_equal(M.image_array(msgs[4]), np.asarray(msgs[4].data).reshape(4, 5, 3))
    assert M.quaternion_yaw(msgs[2].pose.pose.orientation) == pytest.approx(0.3)


def test_rostopic_pub_style_dicts():
    msg = M.from_dict("geometry_msgs/Pose2D", {"x": 1.5, "y": -4, "theta": 0})
    assert (msg.x, msg.y, msg.theta) == (1.5, -4.0, 0.0)
    tw = M.from_dict("geometry_msgs/Twist", {"linear": {"x": 0.1}})
    assert tw.linear.x == 0.1 and tw.angular.z == 0.0
    with pytest.raises(ValueError, match="no field"):
        M.from_dict("geometry_msgs/Pose2D", {"z": 1})
    with pytest.raises(ValueError, match="unknown message type"):
        M.from_dict("geometry_msgs/Pose3D", {})


class FakeClock:
    timestep = 0.002

    def __init__(self):
        self.steps = 0

    def step_n(self, n):
        self.steps += n


class Counter(Node):
    def __init__(self, name, rate):
        super().__init__(name, rate)
        self.times = []

    def tick(self, t):
        self.times.append(t)


def test_scheduler_runs_each_node_at_its_rate_on_sim_time():
    clock = FakeClock()
    sched = Scheduler(clock)
    nodes = [sched.add(Counter(f"n{r}", r)) for r in (30, 10, 5, 7)]
    sched.run(1.2)
    sched.run(0.8)  # two runs make one: the interval is half-open
    for node in nodes:
        assert len(node.times) == int(2.0 * node.rate), node.name  # t = 0 and every 1/rate before 2 s
        gaps = np.diff(node.times)
        assert abs(gaps.mean() - 1 / node.rate) < clock.timestep / 2
        assert np.abs(gaps - 1 / node.rate).max() <= clock.timestep  # at most one physics step of jitter
    assert clock.steps == 1000  # exactly 2 s of 2 ms steps


@pytest.mark.parametrize("rate", [-5.0, -0.1, float("nan"), float("inf"), 1000.0])
def test_scheduler_rejects_bad_rates(rate):
    sched = Scheduler(FakeClock())
    with pytest.raises(ValueError, match="rate"):
        sched.add(Counter("bad", rate))
    assert not sched.nodes  # nothing half-added


@pytest.mark.parametrize("rate", [None, 0])
def test_scheduler_rate_none_or_zero_means_no_ticks(rate):
    clock = FakeClock()
    sched = Scheduler(clock)
    node = sched.add(Counter("quiet", rate))
    fast = sched.add(Counter("fast", 500.0))  # the physics rate itself is allowed: every step
    sched.run(0.1)
    assert node.times == [] and len(fast.times) == 50


def test_graph_topics_and_types():
    g = Graph()
    got = []
    g.subscribe("/cmd_pose", got.append, "geometry_msgs/msg/Pose2D", node="ctrl")
    g.advertise("/cmd_pose", "geometry_msgs/msg/Pose2D", node="me")
    g.publish("/cmd_pose", M.pose2d(1, 2, 3))
    assert got and g.topic_types() == {"/cmd_pose": "geometry_msgs/msg/Pose2D"}
    assert g.info("/cmd_pose") == {"type": "geometry_msgs/msg/Pose2D", "publishers": ["me"],
                                   "subscribers": ["ctrl"], "count": 1}
    with pytest.raises(TypeError, match="carries"):
        g.publish("/cmd_pose", M.twist(0, 0))
    with pytest.raises(ValueError, match="absolute"):
        g.subscribe("cmd_vel", print)


def test_parking_law_saturates_and_stops():
    rng = np.random.default_rng(1)
    for _ in range(500):
        pose = rng.uniform([-5, -5, -np.pi], [5, 5, np.pi])
        goal = rng.uniform([-5, -5, -np.pi], [5, 5, np.pi])
        V, om = get_ctrl_output(pose, goal)
        assert abs(V) <= V_MAX + 1e-12 and abs(om) <= OM_MAX + 1e-12
    assert get_ctrl_output((1, 1, 0), (1 + RHO_STOP / 2, 1, 2.0)) == (0.0, 0.0)
    # Straight ahead of a goal with the same heading: drive forward, no turn.
    V, om = get_ctrl_output((0, 0, 0), (0.2, 0, 0))
    assert V == pytest.approx(0.4 * 0.2) and om == pytest.approx(0.0)


def test_parking_law_alpha_zero_with_a_heading_offset():
    # Goal straight ahead (alpha = 0) but turned by +0.5 rad: delta = alpha + th - th_g = -0.5. With
    # sin(a)cos(a)/a -> 1 as a -> 0, om = K2*0 + K1*1*(0 + K3*delta) = K1*K3*delta = 0.4*0.8*(-0.5) = -0.16.
    V, om = get_ctrl_output((0, 0, 0), (0.3, 0, 0.5))
    assert V == pytest.approx(0.4 * 0.3) and om == pytest.approx(-0.16)
    # The same geometry rotated and moved: the law only sees alpha and delta, so the same om.
    V, om = get_ctrl_output((1.0, 2.0, np.pi / 2), (1.0, 2.3, np.pi / 2 + 0.5))
    assert V == pytest.approx(0.12) and om == pytest.approx(-0.16)
    # And the sign flips with delta.
    assert get_ctrl_output((0, 0, 0), (0.3, 0, -0.5))[1] == pytest.approx(0.16)


def test_parking_law_turns_left_toward_a_goal_on_the_left():
    V, om = get_ctrl_output((0, 0, 0), (1.0, 1.0, 0.0))  # alpha = delta = pi/4
    assert om > 0 and V > 0
    V, om = get_ctrl_output((0, 0, 0), (0.0, 0.5, np.pi / 2))  # alpha = pi/2: turn only, V = K1 rho cos = 0
    assert om > 0 and V == pytest.approx(0.0, abs=1e-12)
    assert get_ctrl_output((0, 0, 0), (1.0, -1.0, 0.0))[1] < 0  # and right for a goal on the right


def test_parking_law_generic_pose_by_hand():
    # pose (0.5, -0.2, 0.3), goal (1.1, 0.4, -0.4): dx = dy = 0.6, so rho = 0.6*sqrt(2) = 0.848528 and the
    # line of sight is at pi/4; alpha = pi/4 - 0.3 = 0.485398, delta = alpha + 0.3 + 0.4 = 1.185398.
    rho, alpha, delta = 0.6 * np.sqrt(2), np.pi / 4 - 0.3, np.pi / 4 + 0.4
    assert (rho, alpha, delta) == pytest.approx((0.848528, 0.485398, 1.185398), abs=1e-6)
    V = 0.4 * rho * np.cos(alpha)  # K1 rho cos(alpha) = 0.30021 -> saturated to V_MAX = 0.2
    om = 0.8 * alpha + 0.4 * np.sin(alpha) * np.cos(alpha) / alpha * (alpha + 0.8 * delta)
    assert V == pytest.approx(0.30021, abs=1e-5) and om == pytest.approx(0.87588, abs=1e-5)  # om < OM_MAX
    assert get_ctrl_output((0.5, -0.2, 0.3), (1.1, 0.4, -0.4)) == pytest.approx((0.2, om), abs=1e-9)
    # Unsaturated: gains small enough that neither limit binds, checked term by term.
    V, om = get_ctrl_output((0.5, -0.2, 0.3), (1.1, 0.4, -0.4), k1=0.2, k2=0.3, k3=0.5)
    assert V == pytest.approx(0.2 * rho * np.cos(alpha))
    assert om == pytest.approx(0.3 * alpha + 0.2 * np.sin(alpha) * np.cos(alpha) / alpha * (alpha + 0.5 * delta))


STARTS = [(0.0, 0.0, 0.0), (2.5, 1.0, np.pi), (-1.0, -5.0, np.pi / 2), (3.0, -5.0, -2.5), (0.5, 1.0, -np.pi / 2)]


@pytest.mark.parametrize("start", STARTS)
def test_pose_controller_parks_from_a_spread_of_starts(start):
    """The default node (align_heading=True) ends within POS_EPS and THETA_EPS from every start."""
    goal = (1.5, -4.0, 0.0) if start != (0.5, 1.0, -np.pi / 2) else (-0.5, -1.0, np.pi / 2)
    summary, robot = run_to_goal(goal, seconds=80, start=start, camera_hz=None, lidar_hz=None)
    assert summary["reached_goal"], summary
    assert summary["position_error"] < POS_EPS and summary["heading_error"] < THETA_EPS
    cmd = robot.recorder.trajectory.arrays()["cmd"]
    assert np.abs(cmd[:, 0]).max() <= V_MAX + 1e-9 and np.abs(cmd[:, 1]).max() <= OM_MAX + 1e-9


def test_pure_hw1_law_reaches_the_position_but_not_always_the_heading():
    """align_heading=False is the HW1 law: it parks at rho < RHO_STOP (so within POS_EPS) with whatever
    heading it has then; that heading error is why the default turns in place (see PoseController)."""
    heading_errors = []
    for start in STARTS:
        goal = (1.5, -4.0, 0.0) if start != (0.5, 1.0, -np.pi / 2) else (-0.5, -1.0, np.pi / 2)
        summary, _ = run_to_goal(goal, seconds=80, start=start, camera_hz=None, lidar_hz=None, align_heading=False)
        assert summary["position_error"] < POS_EPS, (start, summary)
        heading_errors.append(summary["heading_error"])
    print("pure HW1 law, final heading errors (rad):", heading_errors)  # measured: 0.24 0.32 0.06 0.69 0.70
    assert max(heading_errors) > THETA_EPS  # what the departure is for
    assert min(heading_errors) > 0.03  # nothing aligns the heading at the goal


def test_pose_controller_from_odometry():
    summary, _ = run_to_goal((1.5, -4.0, 0.0), seconds=60, camera_hz=None, lidar_hz=None, sim_param=False)
    # Controlled from the drifting odometry, the true pose ends near, not at, the goal.
    assert summary["position_error"] < 0.3


def test_teleop_keys_like_turtlebot3_teleop():
    v, om = 0.0, 0.0
    for key in "wwwaa":
        v, om = apply_key(v, om, key)
    assert (v, om) == (0.03, 0.2)
    assert apply_key(v, om, "s") == (0.0, 0.0)
    for _ in range(40):
        v, om = apply_key(v, om, "w")
    assert v == 0.22
    assert hold("aa", 1.0) == "aa" + "." * 8
    with pytest.raises(ValueError, match="position 1"):
        check_script("wq")


def test_teleop_script_turns_the_robot_in_place():
    robot = Robot(camera_hz=None, lidar_hz=None)
    robot.add(Teleop(hold("a" * 10, np.pi + 0.45) + "s"))  # ramp to 1 rad/s (0.45 rad), then pi more
    robot.run(6.0)
    x, y, th = robot.pose()
    assert np.hypot(x, y) < 0.02 and abs(abs(th) - np.pi) < 0.2


def test_teleop_hold_turns_as_documented():
    from hw2lib.robot.lab import teleop as T

    assert "about 2.65 rad" in T.__doc__
    robot = Robot(camera_hz=None, lidar_hz=None)
    robot.add(Teleop(hold("a" * 10, 3.14)))  # 0.55 rad while ramping to 1 rad/s, then 2.1 s at 1 rad/s
    robot.run(3.1)
    assert robot.pose()[2] == pytest.approx(2.65, abs=0.08)
    assert T.ramp_distance(1.0, 0.1) + 2.1 == pytest.approx(2.65)


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_bag_round_trip(tmp_path, storage):
    published = []
    robot = Robot(camera_hz=10, lidar_hz=5, bag=tmp_path / "run", bag_storage=storage)
    robot.graph.listeners.append(lambda topic, msg, t: published.append((topic, t, M.serialize(msg))))
    robot.add(PoseController())
    robot.publish("/cmd_pose", M.pose2d(1.5, -4, 0))
    robot.run(0.5)
    sign = M.detected_object(7, "stop_sign", 0.99, 1.25, 0.12, -0.08, [101.5, 120.0, 180.25, 190.0])
    robot.publish("/detector/stop_sign", sign)  # the course's own message type, at t = 0.5 s
    robot.run(0.5)
    robot.close()
    topics = bag_topics(tmp_path / "run")
    expected = {"/cmd_pose", "/cmd_vel", "/odom", "/ground_truth/pose", "/scan", "/camera/image_raw",
                "/camera/camera_info", "/detector/stop_sign"}
    assert set(topics) == expected
    assert topics["/camera/image_raw"] == ("sensor_msgs/msg/Image", 10)
    assert topics["/detector/stop_sign"] == ("hw2_msgs/msg/DetectedObject", 1)
    back = read_bag(tmp_path / "run")
    for topic in expected:
        sent = [(t, raw) for name, t, raw in published if name == topic]
        got = [(t, M.serialize(msg)) for t, msg in back[topic]]
        assert len(got) == len(sent) == topics[topic][1]
        assert all(abs(a[0] - b[0]) < 1e-9 and a[1] == b[1] for a, b in zip(sent, got, strict=True)), topic

    # A reader that knows nothing of the workbook: rosbags' AnyReader with only the definitions in the bag.
    from rosbags.highlevel import AnyReader

    with AnyReader([tmp_path / "run"]) as reader:
        assert "hw2_msgs/msg/DetectedObject" in reader.typestore.types  # registered from the bag itself
        conns = [c for c in reader.connections if c.topic == "/detector/stop_sign"]
        (conn, timestamp, raw), = list(reader.messages(connections=conns))
        msg = reader.deserialize(raw, conn.msgtype)
        sent_t = [t for name, t, _ in published if name == "/detector/stop_sign"]
        assert timestamp == round(sent_t[0] * 1e9)
        assert (msg.id, msg.name, msg.confidence, msg.distance) == (7, "stop_sign", 0.99, 1.25)
        assert (msg.thetaleft, msg.thetaright) == (0.12, -0.08)
        assert list(msg.corners) == [101.5, 120.0, 180.25, 190.0]
        scans = [c for c in reader.connections if c.topic == "/scan"]
        n_scans = 0
        for conn, _, raw in reader.messages(connections=scans):
            scan = reader.deserialize(raw, conn.msgtype)
            assert len(scan.ranges) == 360
            n_scans += 1
        assert n_scans == topics["/scan"][1]


def test_run_summary_fields():
    summary, _ = run_to_goal((0.5, 0.0, 0.0), seconds=15, camera_hz=10, lidar_hz=5)
    assert set(summary) >= {"reached_goal", "final_pose", "sim_seconds", "wall_seconds", "real_time_factor",
                            "renderer"}
    assert summary["reached_goal"] and summary["renderer"] in ("egl", "osmesa", "raycast")
    goal_pos_err, _ = goal_errors(summary["final_pose"], (0.5, 0.0, 0.0))
    assert goal_pos_err < POS_EPS
