"""`hw2 sim`: the signs world with Problem 5's nodes: the detector, the supervisor FSM and the pose
controller drive the TurtleBot to a goal, stopping at the stop sign (`--detector none`: Problem 0's
pose controller alone)."""

import math
import os
import sys

from hw2lib import safe_io
from hw2lib.cli import CommandError, check_number, check_seed, parse_pose

HELP = "run the TurtleBot in the MuJoCo signs world to --goal: detector, supervisor FSM, pose controller"


MAX_SECONDS = 3600.0  # an hour of sim time: the trajectory is kept for the summary (a few MB per hour)
MAX_RATE = 1000.0  # Hz; the physics steps at 500 Hz


def check_rate(value: float, option: str) -> float | None:
    """A sensor rate from the command line: a finite number from 0 to MAX_RATE Hz (0: sensor off -> None)."""
    if not math.isfinite(value) or not 0 <= value <= MAX_RATE:
        raise CommandError(f"{option} {value}: expected a rate >= 0 and <= {MAX_RATE:g} Hz (0 turns the sensor off)")
    return value or None


def cnn_classifier(model):
    """Problem 4's classifier for --detector cnn, loaded and checked before the run (it must know stop_sign)."""
    from hw2lib.robot.detector import STOP_SIGN
    from hw2lib.robot.stop_sign.cnn import load_problem4_classifier

    try:
        clf = load_problem4_classifier(model)
    except ValueError as err:
        raise CommandError(str(err)) from None
    if STOP_SIGN not in clf.labels:
        raise CommandError(f"--detector cnn: the model {clf.path} knows {', '.join(clf.labels)}, not {STOP_SIGN!r}; "
                           "retrain it on the signs set (hw2 data signs)")
    return clf


def check_output_file(path: str, option: str, suffixes=None) -> None:
    """An output file's folder must exist and be writable, the path no folder (checked before a run)."""
    safe_io.check_output_path(path, option, suffixes)


def select_renderer(name: str | None) -> None:
    """Ask for an OpenGL platform before MuJoCo is imported (it reads MUJOCO_GL once, at import). For
    the ray-cast camera, unless MUJOCO_GL is set: no OpenGL at all, so no platform is probed (a Python
    subprocess) and MuJoCo loads none (GLFW's loader starts one more)."""
    if "mujoco" in sys.modules:
        return
    if name in ("egl", "osmesa"):
        os.environ["MUJOCO_GL"] = name
    elif name == "raycast" and not os.environ.get("MUJOCO_GL", "").strip():
        os.environ["MUJOCO_GL"] = "disable"


def add_arguments(parser):
    parser.add_argument("--goal", default="1.5,-4,0", help="goal pose X,Y,TH in metres and radians")
    parser.add_argument("--start", default="0,0,0", help="start pose X,Y,TH of the robot")
    parser.add_argument("--seconds", type=float, default=40.0, help="longest sim time to run (s)")
    parser.add_argument("--video", metavar="OUT.mp4", help="write the camera stream as an H.264 MP4")
    parser.add_argument("--bag", metavar="OUT", help="record every topic as a ROS 2 bag in the new folder OUT")
    parser.add_argument("--bag-storage", choices=["sqlite3", "mcap"], default="sqlite3",
                        help="rosbag2 storage of --bag: sqlite3 (.db3, ROS 2 default) or mcap (Foxglove)")
    parser.add_argument("--camera-hz", type=float, default=10.0, help="camera rate (0: no camera)")
    parser.add_argument("--lidar-hz", type=float, default=5.0, help="lidar rate (0: no lidar)")
    parser.add_argument("--renderer", choices=["egl", "osmesa", "raycast"],
                        help="camera backend (default: automatic, or HW2_RENDERER)")
    parser.add_argument("--odom", action="store_true", help="control from wheel odometry (sim:=false)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the sensor noise and odometry drift")
    parser.add_argument("--detector", choices=["color", "cnn", "none"], default="color",
                        help="stop-sign detector: colour threshold, Problem 4's CNN, or none (P0: pose controller "
                             "alone, no supervisor)")
    parser.add_argument("--detector-hz", type=float, default=0.0,
                        help="run the detector at this rate on the latest image (0: every image; the CNN is slow)")
    parser.add_argument("--model", metavar="PATH", help="--detector cnn: Problem 4's retrained classifier")


def run(args) -> dict:
    from pathlib import Path

    check_seed(args.seed)
    goal, start = parse_pose(args.goal, "--goal"), parse_pose(args.start, "--start")
    check_number(args.seconds, "--seconds", 0.0, MAX_SECONDS)
    camera_hz, lidar_hz = check_rate(args.camera_hz, "--camera-hz"), check_rate(args.lidar_hz, "--lidar-hz")
    if args.bag is not None and not args.bag.strip():
        raise CommandError("--bag '': expected a name for the new bag folder")
    if args.bag and Path(args.bag).exists():
        raise CommandError(f"--bag {args.bag}: already exists; a bag is written to a new folder")
    if args.bag:
        check_output_file(args.bag, "--bag")
    if args.video is not None:
        check_output_file(args.video, "--video", suffixes=(".mp4",))
    if args.video and not camera_hz:
        raise CommandError("--video needs the camera: give --camera-hz > 0")
    select_renderer(args.renderer)
    detector_hz = check_rate(args.detector_hz, "--detector-hz")
    if args.detector != "none" and not (camera_hz and lidar_hz):
        off = "--camera-hz" if not camera_hz else "--lidar-hz"
        raise CommandError(f"--detector {args.detector} needs the camera and the lidar (it could never see the "
                           f"sign with {off} 0): give {off} > 0, or --detector none")
    if args.model and args.detector != "cnn":
        raise CommandError(f"--model is the classifier of --detector cnn, not of --detector {args.detector}")
    options = {"classifier": cnn_classifier(args.model)} if args.detector == "cnn" else {}
    from hw2lib.robot.lab.run import RunSettings

    settings = RunSettings(seed=args.seed, camera_hz=camera_hz, lidar_hz=lidar_hz, renderer=args.renderer,
                           sim_param=not args.odom, video=args.video, bag=args.bag, bag_storage=args.bag_storage)
    try:
        if args.detector == "none":
            from hw2lib.robot.lab.run import run_to_goal

            summary, _ = run_to_goal(goal, args.seconds, start=start, settings=settings)
        else:
            from hw2lib.robot.stop_sign.mission import run_mission

            summary, _ = run_mission(goal, args.seconds, start=start, settings=settings, detector=args.detector,
                                     detector_rate=detector_hz, detector_options=options)
    except (ValueError, FileNotFoundError) as err:  # a renderer that cannot be had here, a missing model, ...
        raise CommandError(str(err)) from None
    if not summary["reached_goal"]:
        print(f"hw2 sim: the run ended after {summary['sim_seconds']:.1f} s of sim time before the goal "
              f"{tuple(summary['goal'])} was reached (final pose {tuple(summary['final_pose'])})", file=sys.stderr)
    return summary


def describe(result: dict) -> str:
    x, y, th = result["final_pose"]
    verdict = "reached the goal" if result["reached_goal"] else "did NOT reach the goal"
    lines = [f"TurtleBot {verdict} {tuple(result['goal'])}: final pose ({x:.3f}, {y:.3f}, {th:.3f}), "
             f"error {result['position_error']:.3f} m / {result['heading_error']:.3f} rad",
             f"{result['sim_seconds']:.1f} s simulated in {result['wall_seconds']:.1f} s "
             f"({result['real_time_factor']:.1f}x real time, renderer {result['renderer']})"]
    for stop in result.get("stops", []):
        lines.append(f"stopped at the sign from t = {stop['t_start']:.1f} s for {stop['duration'] or 0:.1f} s, "
                     f"{stop['distance_to_sign']:.2f} m from its centre")
    if "modes" in result:
        lines.append("modes: " + " -> ".join(f"{m} ({t:.1f} s)" for t, m in result["modes"]))
    for key in ("video", "bag"):
        if key in result:
            lines.append(f"{key}: {result[key]}")
    return "\n".join(lines)
