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


@pytest.mark.parametrize("option,value", [("--goal", "1,2,nan"), ("--goal", "inf,0,0"), ("--start", "0,nan,0"),
                                          ("--goal", "1,-4,-inf")])
def test_non_finite_pose_is_one_clear_line(option, value, capsys):
    assert main(["sim", option, value, "--json"]) == 2
    captured = capsys.readouterr()
    assert json.loads(captured.out)["error"]  # still valid JSON, no NaN in it
    err = captured.err.strip()
    assert err.count("\n") == 0 and option in err and "finite" in err


BAD_NUMBERS = [(["--camera-hz", "-5"], "--camera-hz"), (["--lidar-hz", "-1"], "--lidar-hz"),
               (["--camera-hz", "nan"], "--camera-hz"), (["--lidar-hz", "inf"], "--lidar-hz"),
               (["--seconds", "nan"], "--seconds"), (["--seconds", "inf"], "--seconds")]


@pytest.mark.parametrize("args,message", BAD_NUMBERS)
def test_bad_rates_and_seconds_are_rejected_before_running(args, message, capsys):
    assert main(["sim", *args]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and message in err


def test_video_folder_is_checked_before_the_run(tmp_path, capsys):
    missing = tmp_path / "no" / "such" / "cam.mp4"
    assert main(["sim", "--video", str(missing), "--seconds", "30"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "does not exist" in err
    assert not (tmp_path / "no").exists()  # nothing created, and no 30 s run before the error
    assert main(["sim", "--bag", str(missing.parent / "bag")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_unwritable_video_folder_is_rejected(tmp_path, capsys):
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    import os

    if os.access(locked, os.W_OK):
        pytest.skip("running as a user who can write anywhere (root)")
    assert main(["sim", "--video", str(locked / "cam.mp4")]) == 2
    assert "not writable" in capsys.readouterr().err


def test_run_to_goal_checks_the_video_path_first(tmp_path):
    from hw2lib.robot.lab.run import run_to_goal

    with pytest.raises(ValueError, match="does not exist"):
        run_to_goal((0.5, 0, 0), seconds=30, video=tmp_path / "missing" / "cam.mp4")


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
    from hw2lib.ros.bag import bag_topics

    assert bag_topics(bag)["/camera/image_raw"][1] >= 10
    again = run_cli("sim", "--goal", "0.6,-0.4,-0.5", "--seconds", "1", "--bag", str(bag))
    assert again.returncode == 2 and "already exists" in again.stderr


def test_raycast_run_loads_no_opengl_and_probes_none():
    """`--renderer raycast` needs no OpenGL: no platform probed (a subprocess each), no GL binding loaded
    (GLFW's loader starts a subprocess of its own), and the run still drives to the goal."""
    import os

    code = ("import json, sys; from hw2lib.cli import main; "
            "status = main(['sim', '--detector', 'none', '--renderer', 'raycast', '--goal', '0.3,0,0', "
            "'--seconds', '8', '--json']); from hw2lib.sim import gl; "
            "print(json.dumps({'status': status, 'probed': sorted(gl._PROBED), 'gl_modules': sorted("
            "m for m in ('glfw', 'OpenGL', 'mujoco.egl', 'mujoco.osmesa', 'mujoco.glfw') if m in sys.modules)}))")
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "HW2_RENDERER", "HW2_GL_AUTO")}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr[-500:]
    *run, last = proc.stdout.strip().splitlines()
    summary, loaded = json.loads("\n".join(run)), json.loads(last)
    assert loaded == {"status": 0, "probed": [], "gl_modules": []}, loaded
    assert summary["renderer"] == "raycast" and summary["reached_goal"] is True, summary


def test_sim_gives_up_honestly_when_time_runs_out():
    summary = json.loads(run_cli("sim", "--detector", "none", "--seconds", "3", "--camera-hz", "0", "--json").stdout)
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
