"""Problem 5's checks: pass the solution, fail wrong answers with a hint, let a stub's NotImplementedError through."""

import numpy as np
import pytest

from hw2lib.handout.checks import CHECK_MODULES, CheckFailed, load_all
from hw2lib.robot import checks as C
from hw2lib.robot import supervisor as S
from hw2lib.robot.detector import Detector
from hw2lib.robot.pose_controller import SupervisedPoseController

PARTS = ["P5 (ii) controller subscription", "P5 (iii) camera_info_callback", "P5 (iv) project_pixel_to_ray",
         "P5 (vi) stop sign close", "P5 (vi) transition table"]


def test_checks_are_registered_and_pass_the_solution():
    assert "hw2lib.robot.checks" in CHECK_MODULES
    registry = load_all()
    for part in PARTS:
        assert registry[part], part
        for c in registry[part]:
            assert isinstance(c.func(), str)


def test_wrong_camera_info_and_rays_fail_with_hints(monkeypatch):
    def swapped(self, msg):  # cx and cy swapped
        self.fx, self.fy, self.cx, self.cy = msg.k[0], msg.k[4], msg.k[5], msg.k[2]

    monkeypatch.setattr(Detector, "camera_info_callback", swapped)
    with pytest.raises(CheckFailed, match="K ="):
        C.check_camera_info_callback()

    def not_unit(self, u, v):
        return np.array([(u - self.cx) / self.fx, (v - self.cy) / self.fy, 1.0])

    monkeypatch.setattr(Detector, "project_pixel_to_ray", not_unit)
    with pytest.raises(CheckFailed, match="unit"):
        C.check_project_pixel_to_ray()

    def flipped(self, u, v):
        r = np.array([(self.cx - u) / self.fx, (v - self.cy) / self.fy, 1.0])
        return r / np.linalg.norm(r)

    monkeypatch.setattr(Detector, "project_pixel_to_ray", flipped)
    with pytest.raises(CheckFailed, match="signs"):
        C.check_project_pixel_to_ray()


def test_a_controller_without_the_subscription_fails(monkeypatch):
    def setup(self):
        self.setup_pose_and_output()

    monkeypatch.setattr(SupervisedPoseController, "setup", setup)
    with pytest.raises(CheckFailed, match="does not subscribe"):
        C.check_controller_subscription()


def test_an_fsm_that_never_crosses_fails(monkeypatch):
    rows = tuple(r for r in S.transition_table() if r.source is not S.Mode.STOP)
    monkeypatch.setattr(S, "transition_table", lambda: rows)
    with pytest.raises(CheckFailed, match="CROSS after STOP_TIME"):
        C.check_transition_table()
    monkeypatch.setattr(S, "stop_sign_close", lambda d, stop_min_dist=S.STOP_MIN_DIST: d < stop_min_dist)
    with pytest.raises(CheckFailed, match="should be False"):
        C.check_stop_sign_close()


def test_a_stub_raises_not_implemented(monkeypatch):
    def stub(self, msg):
        raise NotImplementedError("P5 (iii): read fx, fy, cx, cy")

    monkeypatch.setattr(Detector, "camera_info_callback", stub)
    with pytest.raises(NotImplementedError):
        C.check_camera_info_callback()
    monkeypatch.setattr(S, "transition_table", lambda: (_ for _ in ()).throw(NotImplementedError("P5 (vi)")))
    with pytest.raises(NotImplementedError):
        C.check_transition_table()
