"""Problem 5's supervisor (the course's supervisor.py): a finite state machine over the robot's modes.

Modes (`Mode`): IDLE, POSE, STOP, CROSS, NAV, MANUAL. The machine is the transition table
`transition_table()`: rows (mode, event) -> next mode. An event with no row for the current mode
changes nothing (a stop sign seen in IDLE or MANUAL, a detection during CROSS). Events:

- NAV_GOAL: a new goal on /nav_pose (navigate to it, obeying stop signs); POSE_GOAL: a goal on
  /supervisor/pose_goal (drive straight to it, ignoring signs); MANUAL_ON / MANUAL_OFF: True / False
  on /supervisor/manual (teleop has /cmd_vel in MANUAL).
- STOP_SIGN: a stop sign closer than STOP_MIN_DIST (a DetectedObject on /detector/stop_sign with a
  finite distance; NaN, no lidar return between the box edges, is not a detection) that is not one
  the robot has already stopped at (see below).
- STOPPED: STOP_TIME has passed in STOP; CROSSED: CROSSING_TIME has passed in CROSS; AT_GOAL: within
  POS_EPS and THETA_EPS of the goal and standing still (the pose moved less than SETTLED_STEP and
  SETTLED_TURN since the last tick), so the pose controller finishes its approach and its final turn
  to the goal heading before the supervisor stops sending the goal.

Per mode, at 10 Hz: NAV, CROSS and POSE publish the goal on /cmd_pose (the pose controller drives
to it); IDLE and STOP publish a zero twist on /cmd_vel; MANUAL publishes nothing. A goal that arrives
during STOP or CROSS is kept and followed once the crossing is over.

Not in the course's FSM, added so that the robot cannot loop at one sign: when the robot stops, the
sign's position (robot pose + detection distance along the box's middle heading) is remembered, and
a later detection within SAME_SIGN_RADIUS of a remembered sign is not a new stop sign. Every mode
change is logged with its sim time (`log`, and /supervisor/mode, std_msgs/String).
"""

from enum import Enum
from typing import NamedTuple

import numpy as np

from hw2lib.angles import wrap_angle
from hw2lib.ros import messages as M
from hw2lib.ros.graph import Node

POS_EPS = 0.1  # m
THETA_EPS = 0.3  # rad
STOP_TIME = 3.0  # s
STOP_MIN_DIST = 0.5  # m
CROSSING_TIME = 3.0  # s
RATE = 10.0  # Hz
SAME_SIGN_RADIUS = 0.5  # m: a detection this close to a sign already obeyed is that sign
SETTLED_STEP = 1e-3  # m per tick: below it (and below SETTLED_TURN) the robot stands still
SETTLED_TURN = 2e-3  # rad per tick


class Mode(Enum):
    IDLE = 1
    POSE = 2
    STOP = 3
    CROSS = 4
    NAV = 5
    MANUAL = 6


class Event(Enum):
    NAV_GOAL = "new /nav_pose"
    POSE_GOAL = "new pose goal"
    STOP_SIGN = "stop sign < STOP_MIN_DIST"
    STOPPED = "STOP_TIME elapsed"
    CROSSED = "CROSSING_TIME elapsed"
    AT_GOAL = "at goal"
    MANUAL_ON = "manual on"
    MANUAL_OFF = "manual off"


class Transition(NamedTuple):
    source: Mode
    event: Event
    target: Mode


def transition_table() -> tuple[Transition, ...]:
    """The supervisor's state machine: every (mode, event) -> next mode it obeys.

    The course's behaviour: a goal starts NAV; NAV -> STOP at a stop sign closer than STOP_MIN_DIST;
    STOP holds still for STOP_TIME, then CROSS; CROSS drives on ignoring signs for CROSSING_TIME, then
    NAV; NAV (and POSE) -> IDLE at the goal. MANUAL is entered from any mode and left to IDLE.
    """
    ### BEGIN SOLUTION [P5 (vi) transition table] list the FSM's transitions as Transition(source, event, target)
    I, P, S, C, N, MAN = Mode.IDLE, Mode.POSE, Mode.STOP, Mode.CROSS, Mode.NAV, Mode.MANUAL
    E = Event
    return (
        Transition(I, E.NAV_GOAL, N), Transition(I, E.POSE_GOAL, P),
        Transition(P, E.AT_GOAL, I), Transition(P, E.NAV_GOAL, N), Transition(P, E.POSE_GOAL, P),
        Transition(N, E.AT_GOAL, I), Transition(N, E.STOP_SIGN, S), Transition(N, E.NAV_GOAL, N),
        Transition(N, E.POSE_GOAL, P),
        Transition(S, E.STOPPED, C),
        Transition(C, E.CROSSED, N),
        *(Transition(m, E.MANUAL_ON, MAN) for m in (I, P, S, C, N)),
        Transition(MAN, E.MANUAL_OFF, I),
    )
    ### END SOLUTION


def stop_sign_close(distance: float, stop_min_dist: float = STOP_MIN_DIST) -> bool:
    """Whether a detection's lidar distance makes it a stop sign to obey: finite, > 0, < STOP_MIN_DIST."""
    ### BEGIN SOLUTION [P5 (vi) stop sign close] a valid distance (not NaN, > 0) closer than stop_min_dist
    return bool(np.isfinite(distance) and 0.0 < distance < stop_min_dist)
    ### END SOLUTION


def table_lookup(table) -> dict[tuple[Mode, Event], Mode]:
    """{(mode, event): next mode} of a transition table; two rows for one (mode, event) is an error."""
    lookup: dict[tuple[Mode, Event], Mode] = {}
    for source, event, target in table:
        if (source, event) in lookup and lookup[source, event] != target:
            raise ValueError(f"transition table: {source.name} on {event.name} goes to both "
                             f"{lookup[source, event].name} and {target.name}")
        lookup[source, event] = target
    return lookup


class Supervisor(Node):
    """The FSM node: /nav_pose, /detector/stop_sign (and the pose) in; /cmd_pose, /cmd_vel out, 10 Hz.

    `log` holds (t, mode) of every mode change (the first entry is the initial mode at t = 0);
    `stops` the (t_start, t_end) of each STOP; `obeyed` the estimated (x, y) of each sign stopped at.
    """

    name = "supervisor"
    rate = RATE

    def __init__(self, name=None, rate=None, mode: Mode = Mode.IDLE, stop_time: float = STOP_TIME,
                 crossing_time: float = CROSSING_TIME, stop_min_dist: float = STOP_MIN_DIST, verbose=False):
        super().__init__(name, rate)
        self.table = table_lookup(transition_table())
        self.mode = mode
        self.stop_time, self.crossing_time, self.stop_min_dist = stop_time, crossing_time, stop_min_dist
        self.verbose = verbose
        self.goal = None
        self.pose = None
        self.previous_pose = None  # the pose at the previous tick
        self.entered = 0.0  # sim time the current mode began
        self.log: list[tuple[float, Mode]] = [(0.0, mode)]
        self.stops: list[list[float]] = []
        self.obeyed: list[tuple[float, float]] = []
        self.announced = False
        self.ignored = 0  # detections that were not a stop sign to obey (far, NaN, already obeyed, wrong mode)

    def setup(self):
        pose_topic = "/ground_truth/pose" if self.graph.get_param("sim", True) else "/odom"
        self.subscribe(pose_topic, self.pose_callback)
        self.subscribe("/nav_pose", self.nav_pose_callback, "geometry_msgs/msg/Pose2D")
        self.subscribe("/supervisor/pose_goal", self.pose_goal_callback, "geometry_msgs/msg/Pose2D")
        self.subscribe("/supervisor/manual", self.manual_callback, "std_msgs/msg/Bool")
        self.subscribe("/detector/stop_sign", self.stop_sign_detected_callback, M.DETECTED_OBJECT)
        self.advertise("/cmd_pose", "geometry_msgs/msg/Pose2D")
        self.advertise("/cmd_vel", "geometry_msgs/msg/Twist")
        self.advertise("/supervisor/mode", "std_msgs/msg/String")

    # -- inputs -------------------------------------------------------------------------------
    def pose_callback(self, msg):
        if msg.__msgtype__ == "nav_msgs/msg/Odometry":
            msg = M.odometry_pose2d(msg)
        self.pose = (msg.x, msg.y, msg.theta)

    def nav_pose_callback(self, msg):
        self.goal = (msg.x, msg.y, msg.theta)  # kept in every mode: STOP and CROSS follow it afterwards
        self.fire(Event.NAV_GOAL)

    def pose_goal_callback(self, msg):
        self.goal = (msg.x, msg.y, msg.theta)
        self.fire(Event.POSE_GOAL)

    def manual_callback(self, msg):
        self.fire(Event.MANUAL_ON if msg.data else Event.MANUAL_OFF)

    def stop_sign_detected_callback(self, msg):
        """A DetectedObject: a STOP_SIGN event if it is close, valid, and not a sign already obeyed."""
        position = self.sign_position(msg)
        if (self.mode is Mode.NAV and stop_sign_close(msg.distance, self.stop_min_dist)
                and not self.already_obeyed(position)):
            if position is not None:
                self.obeyed.append(position)
            self.fire(Event.STOP_SIGN)
        else:
            self.ignored += 1

    def sign_position(self, msg) -> tuple[float, float] | None:
        """World (x, y) of a detected sign: the robot pose plus its distance along the box's mid heading."""
        if self.pose is None or not np.isfinite(msg.distance):
            return None
        x, y, th = self.pose
        bearing = th + msg.thetaright + float(wrap_angle(msg.thetaleft - msg.thetaright)) / 2
        return (x + msg.distance * np.cos(bearing), y + msg.distance * np.sin(bearing))

    def already_obeyed(self, position) -> bool:
        return position is not None and any(np.hypot(position[0] - x, position[1] - y) < SAME_SIGN_RADIUS
                                            for x, y in self.obeyed)

    # -- the machine ----------------------------------------------------------------------------
    def fire(self, event: Event) -> bool:
        """Apply `event` to the current mode by the table; returns whether a row matched."""
        target = self.table.get((self.mode, event))
        if target is None:
            return False
        if target is not self.mode:
            self.enter(target)
        return True

    def enter(self, mode: Mode) -> None:
        t = self.now
        if self.mode is Mode.STOP and self.stops:
            self.stops[-1][1] = t
        if mode is Mode.STOP:
            self.stops.append([t, float("nan")])
        self.mode, self.entered = mode, t
        self.log.append((t, mode))
        self.announced = True
        self.publish("/supervisor/mode", M.String(data=mode.name))
        if self.verbose:
            print(f"[supervisor] t = {t:6.2f} s: {mode.name}")

    def close_to_goal(self) -> bool:
        if self.goal is None or self.pose is None:
            return False
        x, y, th = self.pose
        xg, yg, thg = self.goal
        return bool(np.hypot(x - xg, y - yg) < POS_EPS and abs(wrap_angle(th - thg)) < THETA_EPS)

    def settled(self) -> bool:
        """Whether the pose moved less than SETTLED_STEP and SETTLED_TURN since the previous tick."""
        if self.pose is None or self.previous_pose is None:
            return False
        (x, y, th), (x0, y0, th0) = self.pose, self.previous_pose
        return bool(np.hypot(x - x0, y - y0) < SETTLED_STEP and abs(wrap_angle(th - th0)) < SETTLED_TURN)

    def timed_events(self, t: float) -> list[Event]:
        """The events that hold at time t: STOPPED, CROSSED (time in the mode) and AT_GOAL."""
        events = []
        if self.mode is Mode.STOP and t - self.entered >= self.stop_time - 1e-9:
            events.append(Event.STOPPED)
        if self.mode is Mode.CROSS and t - self.entered >= self.crossing_time - 1e-9:
            events.append(Event.CROSSED)
        if self.close_to_goal() and self.settled():
            events.append(Event.AT_GOAL)
        return events

    def tick(self, t):
        if not self.announced:  # the initial mode, once, so a bag has the whole timeline
            self.announced = True
            self.publish("/supervisor/mode", M.String(data=self.mode.name))
        for event in self.timed_events(t):
            self.fire(event)
        self.previous_pose = self.pose
        self.act()

    def act(self) -> None:
        """What the current mode publishes (once per tick)."""
        if self.mode in (Mode.NAV, Mode.CROSS, Mode.POSE) and self.goal is not None:
            self.publish("/cmd_pose", M.pose2d(*self.goal))
        elif self.mode in (Mode.IDLE, Mode.STOP):
            self.publish("/cmd_vel", M.twist(0.0, 0.0))
