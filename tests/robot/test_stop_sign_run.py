"""Problem 5 end to end: the course's demo (detector, supervisor, pose controller), its bag, `hw2 sim`."""

import json
import subprocess
import sys

import numpy as np
import pytest

from hw2lib.robot.stop_sign.mission import run_mission
from hw2lib.robot.supervisor import POS_EPS, STOP_MIN_DIST, STOP_TIME
from hw2lib.sim.worlds import STOP_SIGN_POSE


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    bag = tmp_path_factory.mktemp("p5") / "run"
    summary, mission = run_mission(seconds=45, bag=bag, camera_size=120)
    return summary, mission, bag


def test_demo_stops_once_at_the_sign_then_reaches_the_goal(demo):
    summary, mission, _ = demo
    assert summary["reached_goal"] and summary["position_error"] < POS_EPS
    (stop,) = summary["stops"]
    assert stop["duration"] >= STOP_TIME - 1e-9 and stop["distance_to_sign"] <= STOP_MIN_DIST
    # the same distance from the recorded ground truth, independently of the summary's bookkeeping
    tr = mission.robot.recorder.trajectory.arrays()
    i = np.searchsorted(tr["t"], stop["t_start"])
    assert np.hypot(*(tr["pose"][i, :2] - STOP_SIGN_POSE[:2])) == pytest.approx(stop["distance_to_sign"], abs=0.01)
    still = (tr["t"] > stop["t_start"] + 0.5) & (tr["t"] < stop["t_end"])
    assert np.abs(tr["velocity"][still, 0]).max() < 0.02  # it really stood still
    assert [m for _, m in summary["modes"]] == ["IDLE", "NAV", "STOP", "CROSS", "NAV", "IDLE"]
    assert summary["path_length"] > np.hypot(1.5, 4.0) and summary["real_time_factor"] > 0
    assert set(summary) >= {"stops", "modes", "reached_goal", "path_length", "real_time_factor"}


def test_bag_has_detections_and_the_mode_timeline(demo):
    from hw2lib.ros.bag import bag_topics, read_bag

    summary, mission, bag = demo
    topics = bag_topics(bag)
    assert topics["/detector/stop_sign"] == ("hw2_msgs/msg/DetectedObject", mission.detector.count)
    assert topics["/supervisor/mode"][0] == "std_msgs/msg/String"
    back = read_bag(bag)
    modes = [(round(t, 3), m.data) for t, m in back["/supervisor/mode"]]
    assert modes == [tuple(m) for m in summary["modes"][1:]]  # every change after the initial IDLE
    first = back["/detector/stop_sign"][0][1]
    assert first.name == "stop_sign" and first.confidence == 0.99 and len(first.corners) == 4
    stop_t = summary["stops"][0]["t_start"]
    trigger = [m for t, m in back["/detector/stop_sign"] if abs(t - stop_t) < 1e-6]
    assert trigger and 0 < trigger[0].distance < STOP_MIN_DIST


def run_cli(*argv):
    return subprocess.run([sys.executable, "-m", "hw2lib.cli", *argv], capture_output=True, text=True,
                          stdin=subprocess.DEVNULL, timeout=300)


def test_hw2_sim_json_has_the_stop_and_says_when_it_ends_early():
    done = run_cli("sim", "--camera-hz", "10", "--json")
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    assert summary["detector"] == "color" and summary["goal"] == [1.5, -4.0, 0.0]
    assert summary["reached_goal"] and len(summary["stops"]) == 1
    assert "before the goal" not in done.stderr
    early = run_cli("sim", "--seconds", "6", "--json")
    assert early.returncode == 0 and json.loads(early.stdout)["reached_goal"] is False
    lines = [ln for ln in early.stderr.splitlines() if "before the goal" in ln]
    assert len(lines) == 1 and "6.0 s" in lines[0]


def test_hw2_sim_cnn_without_a_classifier_is_one_clear_line(tmp_path):
    empty = tmp_path / "no_model"
    empty.mkdir()  # a folder where no classifier was retrained, whatever the default folder holds
    result = run_cli("sim", "--detector", "cnn", "--model", str(empty), "--seconds", "1")
    assert result.returncode == 2
    err = result.stderr.strip().splitlines()
    assert len(err) == 1 and "--detector cnn" in err[0] and "Traceback" not in result.stderr, result.stderr
