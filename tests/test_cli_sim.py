"""`hw2 sim` and `hw2 teleop` from the command line: JSON figures, outputs, clear errors."""

import json
import subprocess
import sys

import pytest

from hw2lib.cli import main


def run_cli(*argv):
    return subprocess.run([sys.executable, "-m", "hw2lib.cli", *argv], capture_output=True, text=True,
                          stdin=subprocess.DEVNULL, timeout=300)


@pytest.mark.parametrize("goal", ["1,2", "a,b,c", "1,2,3,4", ""])
def test_bad_goal_is_one_clear_line(goal, capsys):
    assert main(["sim", "--goal", goal]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "expected X,Y,TH" in err


def test_sim_json_with_video_and_bag(tmp_path):
    video, bag = tmp_path / "cam.mp4", tmp_path / "bag"
    result = run_cli("sim", "--goal", "0.6,-0.4,-0.5", "--seconds", "20", "--video", str(video), "--bag",
                     str(bag), "--json")
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert set(summary) >= {"reached_goal", "final_pose", "sim_seconds", "wall_seconds", "real_time_factor",
                            "renderer"}
    assert summary["reached_goal"] is True and len(summary["final_pose"]) == 3
    assert video.stat().st_size > 10_000 and video.read_bytes()[4:8] == b"ftyp"
    from hw2lib.robot.bag import bag_topics

    assert bag_topics(bag)["/camera/image_raw"][1] >= 10
    again = run_cli("sim", "--goal", "0.6,-0.4,-0.5", "--seconds", "1", "--bag", str(bag))
    assert again.returncode == 2 and "already exists" in again.stderr


def test_sim_gives_up_honestly_when_time_runs_out():
    summary = json.loads(run_cli("sim", "--seconds", "3", "--camera-hz", "0", "--json").stdout)
    assert summary["reached_goal"] is False and summary["sim_seconds"] == 3.0


def test_teleop_without_terminal_needs_keys():
    result = run_cli("teleop")
    assert result.returncode == 2 and "--keys" in result.stderr


def test_teleop_scripted_keys(capsys):
    assert main(["teleop", "--keys", "wwwwwwwwww" + "." * 40, "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["final_cmd"] == [0.1, 0.0]
    assert 0.3 < summary["final_pose"][0] < 0.7 and abs(summary["final_pose"][1]) < 0.01
    assert main(["teleop", "--keys", "wz"]) == 2
