"""The supervisor FSM on a hand-driven graph: transitions, timing, and what it ignores."""

import numpy as np
import pytest

from hw2lib.robot.supervisor import (
    CROSSING_TIME,
    STOP_MIN_DIST,
    STOP_TIME,
    Event,
    Mode,
    Supervisor,
    stop_sign_close,
    table_lookup,
    transition_table,
)
from hw2lib.ros import messages as M
from hw2lib.ros.graph import Scheduler


class Clock:
    timestep = 0.01

    def step_n(self, n):
        pass


class Harness:
    """A supervisor on a graph with a fake clock; poses, goals and detections published by hand."""

    def __init__(self, mode=Mode.IDLE):
        self.sched = Scheduler(Clock())
        self.graph = self.sched.graph
        self.sup = self.sched.add(Supervisor(mode=mode))
        self.cmd_pose, self.cmd_vel = [], []
        self.graph.subscribe("/cmd_pose", lambda m: self.cmd_pose.append((self.graph.time, (m.x, m.y, m.theta))))
        self.graph.subscribe("/cmd_vel", lambda m: self.cmd_vel.append((self.graph.time, m.linear.x)))
        self.pose((0.0, 0.0, 0.0))

    def pose(self, p):
        self.graph.publish("/ground_truth/pose", M.pose2d(*p))

    def goal(self, g):
        self.graph.publish("/nav_pose", M.pose2d(*g))

    def sign(self, distance, thetaleft=0.1, thetaright=-0.1):
        self.graph.publish("/detector/stop_sign", M.detected_object(1, "stop_sign", 0.99, distance, thetaleft,
                                                                    thetaright, [10, 20, 30, 40]))

    def run(self, seconds):
        self.sched.run(seconds)

    def modes(self):
        return [m for _, m in self.sup.log]


def test_table_has_the_course_transitions_and_no_conflicts():
    table = table_lookup(transition_table())
    for source, event, target in [(Mode.IDLE, Event.NAV_GOAL, Mode.NAV), (Mode.NAV, Event.STOP_SIGN, Mode.STOP),
                                  (Mode.STOP, Event.STOPPED, Mode.CROSS), (Mode.CROSS, Event.CROSSED, Mode.NAV),
                                  (Mode.NAV, Event.AT_GOAL, Mode.IDLE), (Mode.POSE, Event.AT_GOAL, Mode.IDLE)]:
        assert table[(source, event)] is target
    for mode in (Mode.IDLE, Mode.MANUAL, Mode.CROSS, Mode.STOP, Mode.POSE):  # signs matter in NAV only
        assert (mode, Event.STOP_SIGN) not in table
    reachable = {Mode.IDLE}
    for _ in Mode:
        reachable |= {t for (s, _), t in table.items() if s in reachable}
    assert reachable == set(Mode)
    with pytest.raises(ValueError, match="goes to both"):
        table_lookup([*transition_table(), (Mode.NAV, Event.STOP_SIGN, Mode.IDLE)])


def test_stop_sign_close_rejects_nan_far_and_non_positive():
    assert stop_sign_close(0.3) and stop_sign_close(STOP_MIN_DIST - 1e-6)
    for d in (float("nan"), float("inf"), 0.0, -0.2, STOP_MIN_DIST, 0.8):
        assert not stop_sign_close(d), d


def test_nav_stop_cross_nav_idle_with_the_course_times():
    h = Harness()
    h.goal((2.0, 0.0, 0.0))
    h.run(1.0)
    h.sign(0.45)  # at t = 1.0
    h.run(STOP_TIME + CROSSING_TIME + 1.0)
    h.pose((2.0, 0.02, 0.05))  # arrived
    h.run(0.2)
    assert h.modes() == [Mode.IDLE, Mode.NAV, Mode.STOP, Mode.CROSS, Mode.NAV, Mode.IDLE]
    times = dict((m, t) for t, m in h.sup.log[2:5])
    assert times[Mode.STOP] == pytest.approx(1.0)
    assert times[Mode.CROSS] - times[Mode.STOP] == pytest.approx(STOP_TIME, abs=0.1 + 1e-9)  # ticks at 10 Hz
    assert times[Mode.NAV] - times[Mode.CROSS] == pytest.approx(CROSSING_TIME, abs=0.1 + 1e-9)
    assert h.sup.stops[0][1] - h.sup.stops[0][0] >= STOP_TIME - 1e-9
    # STOP sends a zero twist and no goal; NAV and CROSS send the goal.
    stop_t, cross_t = times[Mode.STOP], times[Mode.CROSS]
    assert not [t for t, _ in h.cmd_pose if stop_t < t < cross_t - 1e-9]
    assert all(v == 0.0 for t, v in h.cmd_vel if stop_t <= t < cross_t - 1e-9)
    assert [t for t, _ in h.cmd_pose if cross_t <= t < times[Mode.NAV]]


def test_a_sign_in_manual_or_idle_changes_nothing():
    for mode in (Mode.IDLE, Mode.MANUAL):
        h = Harness(mode)
        h.run(0.5)
        h.sign(0.3)
        h.run(0.5)
        assert h.modes() == [mode] and h.sup.mode is mode and not h.sup.stops
        assert not h.cmd_pose
        if mode is Mode.MANUAL:
            assert not h.cmd_vel  # teleop has /cmd_vel to itself


def test_manual_on_and_off_by_topic():
    h = Harness()
    h.goal((1.0, 0.0, 0.0))
    h.run(0.3)
    h.graph.publish("/supervisor/manual", M.Bool(data=True))
    h.run(0.3)
    n_pose = len(h.cmd_pose)
    h.run(0.5)
    assert h.sup.mode is Mode.MANUAL and len(h.cmd_pose) == n_pose
    h.graph.publish("/supervisor/manual", M.Bool(data=False))
    assert h.sup.mode is Mode.IDLE


@pytest.mark.parametrize("when", ["STOP", "CROSS"])
def test_a_new_nav_pose_during_stop_or_cross_is_kept_and_followed_after_crossing(when):
    h = Harness()
    h.goal((2.0, 0.0, 0.0))
    h.run(0.5)
    h.sign(0.4)
    h.run(1.0 if when == "STOP" else STOP_TIME + 1.0)
    assert h.sup.mode is Mode[when]
    new_goal = (0.5, -3.0, 1.0)
    h.goal(new_goal)
    assert h.sup.mode is Mode[when]  # no jump out of STOP or CROSS
    h.run(STOP_TIME + CROSSING_TIME)
    assert h.sup.mode is Mode.NAV
    cross_t = next(t for t, m in h.sup.log if m is Mode.CROSS)
    assert h.cmd_pose[-1][1] == pytest.approx(new_goal)
    assert all(g == pytest.approx(new_goal) for t, g in h.cmd_pose if t >= cross_t + CROSSING_TIME)


def test_nan_and_far_detections_are_ignored():
    h = Harness()
    h.goal((2.0, 0.0, 0.0))
    h.run(0.5)
    h.sign(float("nan"))
    h.sign(0.9)
    h.sign(float("inf"))
    h.run(0.5)
    assert h.sup.mode is Mode.NAV and h.sup.ignored == 3


def test_no_second_stop_at_the_same_sign_but_a_stop_at_the_next():
    h = Harness()
    h.goal((5.0, 0.0, 0.0))
    h.run(0.5)
    h.sign(0.45)  # the sign at about (0.45, 0)
    h.run(STOP_TIME + CROSSING_TIME + 0.5)
    assert h.sup.mode is Mode.NAV
    h.pose((0.2, 0.0, 0.0))
    h.sign(0.25)  # still the same sign (0.45, 0): no loop
    h.run(0.5)
    assert h.sup.mode is Mode.NAV and len(h.sup.stops) == 1
    h.pose((2.0, 0.0, 0.0))
    h.sign(0.4, 0.3, 0.1)  # a sign near (2.37, 0.08): a new one
    assert h.sup.mode is Mode.STOP and len(h.sup.stops) == 2
    assert np.hypot(*(np.subtract(h.sup.obeyed[1], (2.0 + 0.4 * np.cos(0.2), 0.4 * np.sin(0.2))))) < 1e-9


def test_mode_topic_carries_every_change():
    h = Harness()
    got = []
    h.graph.subscribe("/supervisor/mode", lambda m: got.append(m.data))
    h.run(0.2)
    h.goal((1.0, 0.0, 0.0))
    h.run(0.2)
    h.sign(0.3)
    h.run(0.2)
    assert got == ["IDLE", "NAV", "STOP"]
