"""`hw2 sim`: the signs world with Problem 5's nodes: the detector, the supervisor FSM and the pose
controller drive the TurtleBot to a goal, stopping at the stop sign (`--detector none`: Problem 0's
pose controller alone)."""

import math
import os
import sys

from hw2lib import safe_io
from hw2lib.cli import CommandError, check_seed, parse_pose

HELP = "run the TurtleBot in the MuJoCo signs world to --goal: detector, supervisor FSM, pose controller"


def check_rate(value: float, option: str) -> float | None:
    """A sensor rate from the command line: a finite number >= 0 Hz (0: sensor off -> None)."""
    if not math.isfinite(value) or value < 0:
        raise CommandError(f"{option} {value}: expected a rate >= 0 Hz (0 turns the sensor off)")
    return value or None


def check_output_file(path: str, option: str, suffixes=None) -> None:
    """An output file's folder must exist and be writable, the path no folder (checked before a run)."""
    safe_io.check_output_path(path, option, suffixes)


def select_renderer(name: str | None) -> None:
    """Ask for an OpenGL platform before MuJoCo is imported (it reads MUJOCO_GL once, at import)."""
    if name in ("egl", "osmesa") and "mujoco" not in sys.modules:
        os.environ["MUJOCO_GL"] = name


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
    if not (math.isfinite(args.seconds) and args.seconds > 0):
        raise CommandError(f"--seconds {args.seconds}: expected a positive, finite number of seconds")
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
    if args.detector == "cnn" and not camera_hz:
        raise CommandError("--detector cnn needs the camera: give --camera-hz > 0")
    try:
        if args.detector == "none":
            from hw2lib.robot.run import run_to_goal

            summary, _ = run_to_goal(goal, args.seconds, start=start, video=args.video, bag=args.bag,
                                     seed=args.seed, camera_hz=camera_hz, lidar_hz=lidar_hz, renderer=args.renderer,
                                     sim_param=not args.odom, bag_storage=args.bag_storage)
        else:
            from hw2lib.robot.mission import run_mission

            options = {"model": args.model} if args.detector == "cnn" and args.model else {}
            summary, _ = run_mission(goal, args.seconds, video=args.video, start=start, bag=args.bag, seed=args.seed,
                                     camera_hz=camera_hz, lidar_hz=lidar_hz, renderer=args.renderer,
                                     sim_param=not args.odom, bag_storage=args.bag_storage, detector=args.detector,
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
