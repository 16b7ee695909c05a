"""`hw2 teleop`: drive the TurtleBot from the keyboard (turtlebot3_teleop_key's keys), or a script."""

import sys
import time

from hw2lib.cli import CommandError, parse_pose

HELP = "drive the TurtleBot in the signs world with the keyboard (w/x/a/d/s), or scripted with --keys"


def add_arguments(parser):
    parser.add_argument("--keys", help="scripted keys, one per 0.1 s tick ('.' = no key), e.g. wwwww.....aad; "
                                       "needed when there is no terminal")
    parser.add_argument("--seconds", type=float, default=None,
                        help="sim time to run (default: the script's length plus 2 s; interactive: until q)")
    parser.add_argument("--start", default="0,0,0", help="start pose X,Y,TH")
    parser.add_argument("--realtime", action="store_true", help="pace a scripted run at wall-clock speed")


def _interactive_ok() -> bool:
    return sys.stdin.isatty() and sys.stdout.isatty()


def _read_keys(timeout: float) -> str:
    """Every key waiting on stdin (unbuffered, so select and read agree), or '' after `timeout`."""
    import os
    import select

    ready, _, _ = select.select([sys.stdin], [], [], timeout)
    return os.read(sys.stdin.fileno(), 64).decode(errors="ignore") if ready else ""


def run(args) -> dict:
    from hw2lib.robot.lab import teleop as T

    start = parse_pose(args.start, "--start")
    if args.keys is not None:
        try:
            T.check_script(args.keys)
        except ValueError as err:
            raise CommandError(f"--keys: {err}") from None
    elif not _interactive_ok():
        raise CommandError("no terminal to read keys from: run `hw2 teleop` in a terminal, "
                           "or script it, e.g. `hw2 teleop --keys wwwwwwwwww..........s`")
    if args.seconds is not None and not (args.seconds > 0 and args.seconds != float("inf")):
        raise CommandError(f"--seconds {args.seconds}: expected a positive, finite number")
    from hw2lib.robot.lab.run import Robot

    robot = Robot(camera_hz=None, lidar_hz=5.0, start=start)
    teleop = robot.add(T.Teleop(args.keys or ""))
    wall = time.perf_counter()
    try:
        if args.keys is not None:
            seconds = args.seconds if args.seconds is not None else len(args.keys) / T.RATE + 2.0
            if args.realtime:
                _run_paced(robot, seconds)
            else:
                robot.run(seconds)
        else:
            _run_terminal(robot, teleop, args.seconds)
    finally:
        robot.close()
    x, y, th = robot.pose()
    return {"final_pose": [round(float(x), 4), round(float(y), 4), round(float(th), 4)],
            "final_cmd": [teleop.v, teleop.omega], "sim_seconds": round(robot.sim.time, 3),
            "wall_seconds": round(time.perf_counter() - wall, 3), "keys": len(args.keys or "")}


def _run_paced(robot, seconds, step=0.1, on_step=None):
    start = time.perf_counter()
    t = 0.0
    while t < seconds - 1e-9:
        robot.run(step)
        t += step
        if on_step is not None and on_step() is False:
            break
        delay = start + t - time.perf_counter()
        if delay > 0:
            time.sleep(delay)


def _run_terminal(robot, teleop, seconds):
    import termios
    import tty

    from hw2lib.robot.lab.teleop import HELP as KEY_HELP

    print(f"TurtleBot teleop in the signs world. {KEY_HELP}", file=sys.stderr)
    fd = sys.stdin.fileno()
    saved = termios.tcgetattr(fd)
    try:
        tty.setcbreak(fd)

        def on_step():
            for key in _read_keys(0.0):
                if key == "q":
                    return False
                teleop.press(key)
            x, y, th = robot.pose()
            sys.stderr.write(f"\r  v={teleop.v:+.2f} m/s  om={teleop.omega:+.2f} rad/s  "
                             f"pose=({x:+.2f}, {y:+.2f}, {th:+.2f})   ")
            sys.stderr.flush()
            return True

        _run_paced(robot, seconds if seconds is not None else float("inf"), on_step=on_step)
    finally:
        termios.tcsetattr(fd, termios.TCSADRAIN, saved)
        sys.stderr.write("\n")
