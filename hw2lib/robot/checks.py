"""Problem 0's and Problem 5's checks, one set for the notebooks' check cells and `hw2 grade P0 P5`.

The parking law is judged by geometry and by its closed loop on the unicycle x' = V cos th,
y' = V sin th, th' = om (the robot's kinematics, integrated exactly over each 0.1 s control period as
the 10 Hz node holds its command), never against a copy of the law: it must bring the robot within
RHO_STOP of the goal from every start, within the saturation limits, with the signs geometry gives.

Problem 5's ground truth comes from the workbook's camera model (`hw2lib.camera`: K of the simulator's
camera, points projected by `camera.project`), and its FSM is checked by its behaviour on a scripted
graph, so any correct solution passes.

Under `hw2 grade` the unicycle is driven in the grader's worker (one call per start) and judged
here from its poses and commands alone (each pose the exact step of the one before, each command
the student's at its pose); the supervisor, driven here on a
scripted graph, asks for transition_table and stop_sign_close. The controller's subscription is
made by its setup in the worker on a recording graph and replayed here on the judge's own graph
(callbacks by name), then driven here. The detector's methods run on a copy whose attributes come
back.
"""

import numpy as np

from hw2lib.angles import wrap_angle
from hw2lib.handout import CheckFailed, check
from hw2lib.robot import pose_controller as pc
from hw2lib.ros import messages as M

STARTS = [(-1.0, 0.0, 0.0), (2.0, 1.0, np.pi), (0.5, -1.5, 1.0), (-2.0, -2.0, -2.5), (0.0, 2.5, -np.pi / 2),
          (1.0, 0.3, 2.0), (-0.6, 0.8, -1.2), (2.5, -2.5, 0.5)]
GOAL = (0.0, 0.0, 0.0)
DT = 1.0 / pc.RATE
T_MAX = 150.0


def _command(pose, goal):
    out = pc.get_ctrl_output(tuple(float(v) for v in pose), goal)
    try:
        V, om = (float(v) for v in out)
    except (TypeError, ValueError):
        raise CheckFailed(f"get_ctrl_output should return (V, om), two numbers; got {type(out).__name__}") from None
    if not (np.isfinite(V) and np.isfinite(om)):
        raise CheckFailed(f"get_ctrl_output gave V = {V}, om = {om} at pose {np.round(pose, 3).tolist()}: not finite "
                          "(sin(alpha) / alpha at alpha = 0 is 1)")
    return V, om


def _unicycle_steps(poses: np.ndarray, commands: np.ndarray) -> np.ndarray:
    """Each pose (K, 3) moved by its command (K, 2) held for DT, on the exact arc: the rows of
    ``probes.unicycle_step`` at once (a straight line where |om| < 1e-9)."""
    x, y, th = poses.T
    V, om = commands.T
    straight = np.abs(om) < 1e-9
    th2 = th + om * DT
    with np.errstate(divide="ignore", invalid="ignore"):
        radius = V / np.where(straight, 1.0, om)
    arc = np.column_stack([x + radius * (np.sin(th2) - np.sin(th)), y - radius * (np.cos(th2) - np.cos(th)), th2])
    line = np.column_stack([x + V * DT * np.cos(th), y + V * DT * np.sin(th), th])
    return np.where(straight[:, None], line, arc)


def _first_event(poses: np.ndarray, commands: np.ndarray) -> int | None:
    """The first step k of a rollout that ends the judging of ``_drive``: a command not finite or not
    saturated, a next pose that is not the exact unicycle step of pose k under command k (to
    ``np.allclose(..., atol=1e-9)``), or pose k within RHO_STOP of the goal; None when none is."""
    V, om = commands.T
    bad = ~(np.isfinite(V) & np.isfinite(om)) | (np.abs(V) > pc.V_MAX + 1e-9) | (np.abs(om) > pc.OM_MAX + 1e-9)
    expected = _unicycle_steps(poses[:-1], commands[:-1])
    off = ~np.all(np.abs(poses[1:] - expected) <= 1e-9 + 1e-5 * np.abs(expected), axis=1)   # np.allclose per row
    bad[:-1] |= off
    bad |= np.hypot(poses[:, 0], poses[:, 1]) < pc.RHO_STOP
    hits = np.flatnonzero(bad)
    return int(hits[0]) if len(hits) else None


def _drive(start):
    """The closed loop from ``start``: driven in the worker (probes.unicycle_rollout, one call), then
    judged here from the poses and commands alone: each pose follows from the one before by the exact
    unicycle step, each command is the student's at its pose (probes.commands_at), saturated, and the
    robot stops once within RHO_STOP."""
    from hw2lib.handout import probes

    steps = int(T_MAX / DT)
    try:
        poses, commands = (np.asarray(a, float) for a in probes.unicycle_rollout(start, GOAL, DT, steps, pc.RHO_STOP))
    except (TypeError, ValueError):
        raise CheckFailed("get_ctrl_output should return (V, om), two numbers") from None
    if poses.ndim != 2 or poses.shape[1:] != (3,) or commands.shape != (len(poses), 2) or not len(poses):
        raise CheckFailed("get_ctrl_output should return (V, om), two numbers")
    sample = slice(None, None, max(1, len(poses) // 40))   # asked again at some 40 poses: the same commands
    again = np.asarray(probes.commands_at(poses[sample], GOAL), float)
    if not (np.allclose(poses[0], start) and again.shape == commands[sample].shape
            and np.allclose(again, commands[sample], atol=1e-12, equal_nan=True)):
        raise CheckFailed("get_ctrl_output should give one command per pose, the same each time it is asked")
    k = _first_event(poses, commands)
    if k is not None:
        (V, om), pose = commands[k], poses[k]
        if not (np.isfinite(V) and np.isfinite(om)):
            raise CheckFailed(f"get_ctrl_output gave V = {V}, om = {om} at pose {np.round(pose, 3).tolist()}: not "
                              "finite (sin(alpha) / alpha at alpha = 0 is 1)")
        if abs(V) > pc.V_MAX + 1e-9 or abs(om) > pc.OM_MAX + 1e-9:
            raise CheckFailed(f"from start {start}: command V = {V:.3f}, om = {om:.3f}; expected |V| <= {pc.V_MAX} "
                              f"m/s and |om| <= {pc.OM_MAX} rad/s (saturate)")
        if k + 1 != len(poses) or not np.hypot(*pose[:2]) < pc.RHO_STOP:   # a step off its arc, or a stop too early
            raise CheckFailed("the unicycle's poses do not follow its commands")
        if V != 0.0 or om != 0.0:
            raise CheckFailed(f"within {pc.RHO_STOP} m of the goal the law should stop (V = om = 0); got "
                              f"V = {V:.3g}, om = {om:.3g}")
        return k * DT
    raise CheckFailed(f"from start {start} the unicycle driven by get_ctrl_output is still "
                      f"{np.hypot(*poses[-1][:2]):.2f} m from the goal after {T_MAX:.0f} s; expected within "
                      f"{pc.RHO_STOP} m (check the signs of alpha and delta, and wrap them to (-pi, pi])")


def _check_facing_the_goal() -> None:
    """Facing the goal (alpha = 0) the law is V = K1 rho, om = K1 K3 delta, delta = wrap(th - th_g):
    from headings th = pi/2 and th = -2 (the goal rho = 1 m ahead) to goal headings 0.5 rad either way."""
    for th, turn in [(np.pi / 2, 0.5), (np.pi / 2, -0.5), (-2.0, 0.5)]:
        pose = (-np.cos(th), -np.sin(th), th)   # 1 m from the goal (the origin), facing it
        thg = float(wrap_angle(th + turn))
        V, om = _command(pose, (0.0, 0.0, thg))
        want_V, want_om = min(pc.K1, pc.V_MAX), float(np.clip(pc.K1 * pc.K3 * -turn, -pc.OM_MAX, pc.OM_MAX))
        if abs(V - want_V) > 1e-6 or abs(om - want_om) > 1e-6:
            raise CheckFailed(f"heading {th:.3f} rad, facing the goal 1 m ahead (alpha = 0) whose heading is "
                              f"{thg:.3f} rad: delta = wrap(alpha + th - th_g) = {-turn:+.2f} rad, so V = {want_V:.3f} "
                              f"and om = K1 K3 delta = {want_om:+.3f}; got V = {V:.4g}, om = {om:.4g} (angles in "
                              "radians)")


@check("P0 (v) get_ctrl_output", timeout=60)
def check_parking_law() -> str:
    V, om = _command((-0.25, 0.0, 0.0), GOAL)
    if abs(V - pc.K1 * 0.25) > 1e-9 or abs(om) > 1e-9:
        raise CheckFailed(f"goal 0.25 m straight ahead, same heading: expected V = K1 rho = {pc.K1 * 0.25:.3f} m/s "
                          f"and om = 0; got V = {V:.4g}, om = {om:.4g}")
    V, om = _command((0.25, 0.0, 0.0), GOAL)
    if not V < 0:
        raise CheckFailed(f"goal 0.25 m straight behind the robot: expected V < 0 (V = K1 rho cos(alpha), alpha = pi); "
                          f"got V = {V:.4g}")
    V, om = _command((0.0, -1.0, 0.0), (0.0, 0.0, np.pi / 2))
    if not om > 0:
        raise CheckFailed(f"goal 1 m to the robot's left: expected om > 0 (turn left); got om = {om:.4g}")
    _check_facing_the_goal()
    V, om = _command((0.5, 0.05, np.pi), (0.0, 0.0, np.pi))
    if not (V > 0 and om > 0):
        raise CheckFailed(f"heading pi, goal 0.5 m ahead and 0.05 m to the left, same heading: alpha = "
                          f"wrap(atan2(-0.05, -0.5) - pi) = +0.1 rad, so V > 0 and om > 0; got V = {V:.4g}, om = "
                          f"{om:.4g} (wrap alpha and delta to (-pi, pi])")
    times = [_drive(start) for start in STARTS]
    return (f"reaches within {pc.RHO_STOP} m of the goal from {len(STARTS)} starts (unicycle, 10 Hz) in at most "
            f"{max(times):.0f} s, saturated, signs as geometry gives")


# -- Problem 5 ---------------------------------------------------------------------------------

class _Clock:
    timestep = 0.01

    def step_n(self, n):
        pass


@check("P5 (ii) controller subscription", timeout=10)
def check_controller_subscription() -> str:
    from hw2lib.robot.pose_controller import SupervisedPoseController
    from hw2lib.ros.graph import Graph

    graph = Graph()
    controller = SupervisedPoseController()
    controller.connect(graph)
    info = graph.info("/cmd_pose") if "/cmd_pose" in graph.topics else {"subscribers": [], "type": ""}
    if controller.name not in info["subscribers"]:
        raise CheckFailed("the pose controller does not subscribe to the topic the supervisor publishes its goal on")
    if info["type"] not in ("", "geometry_msgs/msg/Pose2D"):
        raise CheckFailed(f"/cmd_pose is declared as {info['type']}; the supervisor sends geometry_msgs/Pose2D")
    sent = []
    graph.subscribe("/cmd_vel", sent.append)
    graph.publish("/ground_truth/pose", M.pose2d(0.0, 0.0, 0.0))
    graph.publish("/cmd_pose", M.pose2d(1.0, 0.0, 0.0))
    controller.tick(0.0)
    if not sent or sent[-1].linear.x <= 0:
        raise CheckFailed("a goal 1 m straight ahead on /cmd_pose should make the controller drive forward")
    return "the controller follows goals on /cmd_pose (Pose2D)"


def _detector():
    from hw2lib.robot.detector import Detector
    from hw2lib.ros.graph import Graph

    det = Detector()
    det.connect(Graph())
    return det


def _intrinsics(rng) -> tuple[np.ndarray, int, int]:
    """A camera matrix of the simulator's model at a random size and field of view, then made non-square."""
    from hw2lib import camera

    width, height = int(rng.integers(80, 640)), int(rng.integers(60, 480))
    K = camera.intrinsics_from_fov(width, height, rng.uniform(0.6, 1.6))
    K[0, 0] *= rng.uniform(0.9, 1.1)  # fx != fy
    K[:2, 2] += rng.uniform(-5, 5, 2)  # a principal point off the centre
    return K, width, height


@check("P5 (iii) camera_info_callback", timeout=10)
def check_camera_info_callback() -> str:
    rng = np.random.default_rng(274)
    for _ in range(5):
        K, width, height = _intrinsics(rng)
        det = _detector()
        det.camera_info_callback(M.camera_info(0.0, K, width, height))
        got = [getattr(det, name, None) for name in ("fx", "fy", "cx", "cy")]
        if any(g is None for g in got):
            raise CheckFailed("camera_info_callback must set self.fx, self.fy, self.cx and self.cy")
        try:
            got = [float(g) for g in got]
        except (TypeError, ValueError):
            raise CheckFailed("fx, fy, cx and cy should each be one number") from None
        want = [K[0, 0], K[1, 1], K[0, 2], K[1, 2]]
        if not np.allclose(got, want):
            raise CheckFailed(f"a {width} x {height} camera: fx, fy, cx, cy should be {np.round(want, 2).tolist()} "
                              f"(K = [fx 0 cx; 0 fy cy; 0 0 1], a flat 9-array in ROS 2's msg.k, ROS 1's msg.K); got "
                              f"{np.round(got, 2).tolist()}")
    return "fx, fy, cx, cy read from 5 CameraInfo messages of different cameras"


@check("P5 (iv) project_pixel_to_ray", timeout=10)
def check_project_pixel_to_ray() -> str:
    from hw2lib import camera

    rng = np.random.default_rng(5)
    K, width, height = _intrinsics(rng)
    det = _detector()
    det.fx, det.fy, det.cx, det.cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    points = rng.uniform([-2, -1.5, 0.2], [2, 1.5, 8], (40, 3))  # optical frame: x right, y down, z forward
    pixels = camera.project(points, np.eye(3), np.zeros(3), K)
    for P, (u, v) in zip(points, pixels, strict=True):
        ray = np.asarray(det.project_pixel_to_ray(u, v), float).ravel()
        if ray.shape != (3,):
            raise CheckFailed(f"project_pixel_to_ray returned shape {ray.shape}; expected a 3-vector (x, y, z)")
        if abs(np.linalg.norm(ray) - 1) > 1e-6:
            raise CheckFailed(f"the ray through pixel ({u:.1f}, {v:.1f}) should be a unit vector; its length is "
                              f"{np.linalg.norm(ray):.4g}")
        if not np.allclose(ray, P / np.linalg.norm(P), atol=1e-6):
            raise CheckFailed(f"pixel ({u:.1f}, {v:.1f}) is where the 3-D point {np.round(P, 3).tolist()} (x right, y "
                              f"down, z forward) projects: its ray is {np.round(P / np.linalg.norm(P), 4).tolist()}; "
                              f"got {np.round(ray, 4).tolist()} (check the signs and which of fx, fy, cx, cy goes with "
                              "u and with v)")
    return "rays through 40 projected points are unit vectors pointing at those points"


@check("P5 (vi) stop sign close", timeout=10)
def check_stop_sign_close() -> str:
    from hw2lib.robot.supervisor import STOP_MIN_DIST, stop_sign_close

    for d, want in [(0.3, True), (STOP_MIN_DIST * 0.99, True), (STOP_MIN_DIST, False), (STOP_MIN_DIST * 1.5, False),
                    (float("nan"), False), (float("inf"), False), (0.0, False), (-0.1, False)]:
        if bool(stop_sign_close(d)) is not want:
            raise CheckFailed(f"stop_sign_close({d}) should be {want}: obey only valid distances 0 < d < STOP_MIN_DIST "
                              f"= {STOP_MIN_DIST} m (closer than, strictly)")
    return "close, far, at STOP_MIN_DIST, NaN, infinite and non-positive distances"


def _stated_table():
    """The 17 transitions the P5 notebook states, as (source, event, target) names."""
    rows = [("IDLE", "NAV_GOAL", "NAV"), ("IDLE", "POSE_GOAL", "POSE"),
            ("POSE", "AT_GOAL", "IDLE"), ("POSE", "NAV_GOAL", "NAV"), ("POSE", "POSE_GOAL", "POSE"),
            ("NAV", "AT_GOAL", "IDLE"), ("NAV", "STOP_SIGN", "STOP"), ("NAV", "NAV_GOAL", "NAV"),
            ("NAV", "POSE_GOAL", "POSE"), ("STOP", "STOPPED", "CROSS"), ("CROSS", "CROSSED", "NAV"),
            ("MANUAL", "MANUAL_OFF", "IDLE")]
    return set(rows) | {(m, "MANUAL_ON", "MANUAL") for m in ("IDLE", "POSE", "STOP", "CROSS", "NAV")}


def _row_names(row) -> tuple[str, str, str]:
    try:
        source, event, target = row
        return source.name, event.name, target.name
    except (TypeError, ValueError, AttributeError):
        raise CheckFailed("transition_table() should return rows Transition(source, event, target) of Mode, Event "
                          f"and Mode members; got a row {type(row).__name__}") from None


def _rows(rows) -> str:
    return "; ".join(f"{s} on {e} -> {t}" for s, e, t in sorted(rows))


@check("P5 (vi) transition table", timeout=20)
def check_transition_table_rows() -> str:
    """The table itself: exactly the transitions the notebook states, none missing and none other
    (order and repeats do not matter)."""
    from hw2lib.robot.supervisor import transition_table

    table = transition_table()
    try:
        rows = {_row_names(row) for row in table}
    except TypeError:
        raise CheckFailed(f"transition_table() should return the rows of the FSM; got {type(table).__name__}") from None
    stated = _stated_table()
    missing, other = stated - rows, rows - stated
    if missing or other:
        raise CheckFailed(f"the table has {len(rows)} distinct rows, the notebook states {len(stated)}: "
                          + (f"missing {_rows(missing)}" if missing else "")
                          + ("; " if missing and other else "") + (f"not stated {_rows(other)}" if other else ""))
    return f"exactly the {len(stated)} transitions the notebook states"


def _scripted_supervisor():
    from hw2lib.robot.supervisor import Supervisor
    from hw2lib.ros.graph import Scheduler

    sched = Scheduler(_Clock())
    sup = sched.add(Supervisor())
    graph = sched.graph
    graph.publish("/ground_truth/pose", M.pose2d(0.0, 0.0, 0.0))
    return sched, graph, sup


def _sign(graph, distance):
    graph.publish("/detector/stop_sign", M.detected_object(1, "stop_sign", 0.99, distance, 0.1, -0.1, [0, 0, 1, 1]))


@check("P5 (vi) transition table", timeout=20)
def check_transition_table() -> str:
    from hw2lib.robot.supervisor import CROSSING_TIME, STOP_TIME, Mode

    sched, graph, sup = _scripted_supervisor()
    _sign(graph, 0.3)
    if sup.mode is not Mode.IDLE:
        raise CheckFailed("a stop sign seen in IDLE should change nothing")
    graph.publish("/nav_pose", M.pose2d(3.0, 0.0, 0.0))
    if sup.mode is not Mode.NAV:
        raise CheckFailed("a goal on /nav_pose should start NAV")
    sched.run(0.5)
    _sign(graph, float("nan"))
    if sup.mode is not Mode.NAV:
        raise CheckFailed("a detection with NaN distance is no stop sign: NAV should go on")
    _sign(graph, 0.4)
    if sup.mode is not Mode.STOP:
        raise CheckFailed("NAV should go to STOP on a stop sign closer than STOP_MIN_DIST")
    sched.run(STOP_TIME - 0.25)
    if sup.mode is not Mode.STOP:
        raise CheckFailed("STOP should last STOP_TIME")
    sched.run(0.5)
    if sup.mode is not Mode.CROSS:
        raise CheckFailed("STOP should go to CROSS after STOP_TIME")
    _sign(graph, 0.3)
    if sup.mode is not Mode.CROSS:
        raise CheckFailed("CROSS should ignore stop signs")
    sched.run(CROSSING_TIME)
    if sup.mode is not Mode.NAV:
        raise CheckFailed("CROSS should go back to NAV after CROSSING_TIME")
    graph.publish("/ground_truth/pose", M.pose2d(3.0, 0.05, 0.1))
    sched.run(0.2)
    if sup.mode is not Mode.IDLE:
        raise CheckFailed("NAV should go to IDLE within POS_EPS and THETA_EPS of the goal")
    graph.publish("/nav_pose", M.pose2d(-3.0, 0.0, 0.0))
    _manual(graph, True)
    if sup.mode is not Mode.MANUAL:
        raise CheckFailed(f"True on /supervisor/manual in NAV should start MANUAL; the mode is {sup.mode.name}")
    sent = []
    graph.subscribe("/cmd_pose", sent.append)
    sched.run(0.5)
    if sent or sup.mode is not Mode.MANUAL:
        raise CheckFailed("MANUAL should last until False on /supervisor/manual and publish no goal on /cmd_pose "
                          f"(teleop drives); after 0.5 s the mode is {sup.mode.name}, {len(sent)} goals sent")
    _manual(graph, False)
    if sup.mode is not Mode.IDLE:
        raise CheckFailed(f"False on /supervisor/manual should leave MANUAL to IDLE; the mode is {sup.mode.name}")
    return ("IDLE -> NAV -> STOP (STOP_TIME) -> CROSS (CROSSING_TIME) -> NAV -> IDLE -> NAV -> MANUAL -> IDLE; NaN "
            "and IDLE/CROSS signs ignored")


def _manual(graph, on: bool) -> None:
    graph.publish("/supervisor/manual", M.Bool(data=on))


### BEGIN HIDDEN TESTS
@check("P5 (iii) camera_info_callback", hidden=True)
def hidden_camera_info_tiny_camera() -> str:
    """A 4 x 3 camera with its principal point far off the centre and fx very unlike fy."""
    K = np.array([[900.0, 0.0, -7.5], [0.0, 35.0, 11.25], [0.0, 0.0, 1.0]])
    det = _detector()
    det.camera_info_callback(M.camera_info(0.0, K, 4, 3))
    try:
        got = [float(getattr(det, name)) for name in ("fx", "fy", "cx", "cy")]
    except (AttributeError, TypeError, ValueError):
        raise CheckFailed("camera_info_callback must set self.fx, self.fy, self.cx and self.cy, numbers "
                          "(hidden test)") from None
    if not np.allclose(got, [900.0, 35.0, -7.5, 11.25]):
        raise CheckFailed("a 4 x 3 camera with fx = 900, fy = 35, cx = -7.5, cy = 11.25: not read back (hidden test)")
    return "a tiny, far-off-centre camera (hidden)"


@check("P5 (iv) project_pixel_to_ray", hidden=True)
def hidden_ray_principal_point() -> str:
    """The principal point looks straight ahead; (cx + fx, cy + fy) along (1, 1, 1) / sqrt 3."""
    det = _detector()
    det.fx, det.fy, det.cx, det.cy = 300.0, 150.0, 40.0, 25.0
    for (u, v), want in [((40.0, 25.0), [0.0, 0.0, 1.0]), ((340.0, 175.0), [1.0, 1.0, 1.0]),
                         ((-260.0, 25.0), [-1.0, 0.0, 1.0])]:
        ray = np.ravel(np.asarray(det.project_pixel_to_ray(u, v), float))
        want = np.array(want) / np.linalg.norm(want)
        if ray.shape != (3,) or not np.allclose(ray, want, atol=1e-9):
            raise CheckFailed(f"pixel ({u:g}, {v:g}) of fx = 300, fy = 150, cx = 40, cy = 25: expected the unit ray "
                              f"{np.round(want, 4).tolist()} (hidden test)")
    return "the principal point and two pixels of known direction (hidden)"


@check("P5 (vi) stop sign close", hidden=True)
def hidden_stop_sign_close_threshold() -> str:
    """The threshold is the argument: 1.5 m counts under stop_min_dist = 2, not under 1; a tiny
    positive distance counts."""
    from hw2lib.robot.supervisor import stop_sign_close

    for args, want in [((1.5, 2.0), True), ((1.5, 1.0), False), ((1e-6,), True), ((-0.0,), False)]:
        if bool(stop_sign_close(*args)) is not want:
            raise CheckFailed(f"stop_sign_close{args} should be {want} (the threshold is the stop_min_dist argument) "
                              "(hidden test)")
    return "the threshold argument and a tiny distance (hidden)"


@check("P5 (vi) transition table", hidden=True)
def hidden_manual_ignores_signs_and_goals() -> str:
    """MANUAL from STOP: a sign and a new goal seen in MANUAL change nothing; MANUAL_OFF goes to IDLE."""
    from hw2lib.robot.supervisor import Mode as Modes

    sched, graph, node = _scripted_supervisor()
    graph.publish("/nav_pose", M.pose2d(3.5, -0.5, 0.0))
    _sign(graph, 0.3)
    if node.mode is not Modes.STOP:
        raise CheckFailed("NAV should go to STOP on a close stop sign (hidden test)")
    _manual(graph, True)
    _sign(graph, 0.2)
    graph.publish("/nav_pose", M.pose2d(-2.0, 1.0, 0.0))
    sched.run(0.3)
    if node.mode is not Modes.MANUAL:
        raise CheckFailed(f"MANUAL entered from STOP should ignore stop signs and new goals; the mode is "
                          f"{node.mode.name} (hidden test)")
    _manual(graph, False)
    if node.mode is not Modes.IDLE:
        raise CheckFailed(f"MANUAL left should go to IDLE; the mode is {node.mode.name} (hidden test)")
    return "MANUAL from STOP ignores signs and goals, and leaves to IDLE (hidden)"
### END HIDDEN TESTS
