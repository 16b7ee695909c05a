"""Speed of the MuJoCo TurtleBot world: figures printed, not timed tests.

    python benchmarks/bench_sim.py            # every backend found on this machine
    python benchmarks/bench_sim.py --json

Targets (2-core CPU): physics alone >= 100x real time; the closed loop (pose controller, camera
300x300 at 10 Hz, lidar at 5 Hz) >= 8x real time, and >= 5x while keeping the frames for --video
(MP4 encoding after the run counted too). Beside that steady state, the user's path: the command
`hw2 sim --detector none --renderer raycast --goal 1.5,-4,0` (and with --video) timed end to end in
its own process (start-up, world building, first frames, encoding, exit), its simulated seconds over
its wall time, the best of --repeats runs, with the same targets. The ray-cast camera also runs with one ray per pixel
(HW2_RAY_STRIDE=1, the renderer before rays were shared by 2 x 2 pixels) in the same process, as a
reference for the speed-up on a machine whose load changes. Each renderer backend runs in its own
process, because MuJoCo fixes its OpenGL platform (MUJOCO_GL) at import.

Problem 5: the demo (detector, supervisor and pose controller; 40 s of robot time, camera 300x300 at
10 Hz, lidar 5 Hz, colour detector) on every backend, target >= 5x real time with EGL; the CNN
detector (Problem 4's retrained classifier, conv scheme, at --cnn-hz) on the first GL backend: the
demo and its pass count on the first --cnn-scenarios scenarios of the robustness suite.

    python benchmarks/bench_sim.py --cnn-hz 2 --cnn-scenarios 53 [--model DIR]
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGET_PHYSICS, TARGET_LOOP, TARGET_VIDEO = 100.0, 8.0, 5.0
TARGET_P5 = 5.0  # Problem 5's demo with EGL


def measure(backend: str) -> dict:
    """All figures for one backend, in this process (HW2_RENDERER already set by the caller)."""
    import numpy as np

    from hw2lib.robot.lab.run import run_to_goal
    from hw2lib.sim.simulator import TurtleBotSim

    sim = TurtleBotSim()
    sim.reset()
    sim.set_cmd_vel(0.15, 0.4)
    seconds = 20.0
    start = time.perf_counter()
    sim.step(seconds)
    physics = seconds / (time.perf_counter() - start)

    start = time.perf_counter()
    for _ in range(200):
        sim.scan()
    scan_ms = (time.perf_counter() - start) / 200 * 1e3

    sim.image()  # context creation, first upload
    frames = 60
    start = time.perf_counter()
    for i in range(frames):
        sim.reset((0.0, 0.0, 0.1 * i))
        sim.image()
    fps = frames / (time.perf_counter() - start)
    used = sim.camera.backend
    sim.close()

    goal = (1.5, -4.0, 0.0)
    loop, _ = run_to_goal(goal, seconds=40, camera_hz=10, lidar_hz=5, stop_when_parked=False)
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        video, _ = run_to_goal(goal, seconds=40, camera_hz=10, lidar_hz=5, stop_when_parked=False,
                               video=f"{tmp}/run.mp4")
        video_total = video["sim_seconds"] / (time.perf_counter() - start)
    no_camera, _ = run_to_goal(goal, seconds=40, camera_hz=None, lidar_hz=5, stop_when_parked=False)
    out = {"backend": used, "physics_x_real_time": round(physics, 1), "lidar_scan_ms": round(scan_ms, 3),
           "render_fps_300": round(fps, 1), "closed_loop_x_real_time": loop["real_time_factor"],
           "closed_loop_video_x_real_time": video["real_time_factor"],
           "closed_loop_video_with_encoding_x_real_time": round(video_total, 2),
           "closed_loop_no_camera_x_real_time": no_camera["real_time_factor"],
           "reached_goal": bool(loop["reached_goal"] and no_camera["reached_goal"] and video["reached_goal"]),
           "numpy": np.__version__}
    p5 = p5_demo("color")
    out |= {"p5_demo_x_real_time": p5["real_time_factor"], "p5_demo_wall_s": p5["wall_seconds"],
            "p5_demo_sim_s": p5["sim_seconds"], "p5_stops": p5["stops"], "p5_reached_goal": p5["reached_goal"]}
    if used == "raycast":  # the reference in the same process: one ray per pixel
        os.environ["HW2_RAY_STRIDE"] = "1"
        ref, _ = run_to_goal(goal, seconds=40, camera_hz=10, lidar_hz=5, stop_when_parked=False)
        del os.environ["HW2_RAY_STRIDE"]
        out["closed_loop_ray_per_pixel_x_real_time"] = ref["real_time_factor"]
    return out


def p5_demo(detector: str, detector_rate=None, seconds: float = 40.0, options=None) -> dict:
    """Problem 5's demo for `seconds` of robot time (it does not stop at the goal: a fixed amount of work)."""
    from hw2lib.robot.stop_sign.mission import build_mission, summarise

    mission = build_mission((1.5, -4.0, 0.0), detector=detector, detector_rate=detector_rate, camera_hz=10,
                            lidar_hz=5, detector_options=options)
    mission.robot.run(1.0)  # renderer context, first upload, model load: not part of the rate
    mission.robot.wall_seconds = 0.0
    sim = mission.robot.run(seconds - 1.0)
    summary = summarise(mission, sim - 1.0)
    mission.robot.close()
    return summary


def measure_cnn(cnn_hz: float, n_scenarios: int, model=None) -> dict:
    """The CNN detector: the demo at cnn_hz and the scenario suite's pass count (first n scenarios)."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "robot"))
    from scenarios import run_scenario, scenario_suite  # the robustness suite's harness, kept with its tests

    options = {"model": model} if model else {}
    demo = p5_demo("cnn", detector_rate=cnn_hz, options=options)
    suite = scenario_suite(0)[:n_scenarios]
    failures = []
    for scenario in suite:
        _, problems = run_scenario(scenario, detector="cnn", detector_rate=cnn_hz, detector_options=options)
        if problems:
            failures.append(f"{scenario.name}: {'; '.join(problems)}")
    return {"cnn_hz": cnn_hz, "demo_x_real_time": demo["real_time_factor"], "demo_wall_s": demo["wall_seconds"],
            "demo_stops": demo["stops"], "scenarios_passed": len(suite) - len(failures), "scenarios": len(suite),
            "failures": failures}


USER_COMMAND = ["sim", "--detector", "none", "--renderer", "raycast", "--goal", "1.5,-4,0", "--json"]


def user_path(repeats: int, video: bool) -> dict:
    """The ray-cast command as a user runs it, timed end to end in a fresh process: the best (lowest
    wall time) of `repeats` runs, its sim seconds / wall seconds, and its CPU seconds (children too)."""
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "HW2_RENDERER", "HW2_GL_AUTO")}
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        command = [sys.executable, "-m", "hw2lib.cli", *USER_COMMAND, *(["--video", f"{tmp}/run.mp4"] if video else [])]
        for _ in range(repeats):
            before, start = os.times(), time.perf_counter()
            proc = subprocess.run(command, capture_output=True, text=True, env=env, timeout=3600)
            wall, after = time.perf_counter() - start, os.times()
            if proc.returncode != 0:
                return {"error": (proc.stderr.strip().splitlines() or ["failed"])[-1]}
            summary = json.loads(proc.stdout)
            cpu = (after.children_user + after.children_system) - (before.children_user + before.children_system)
            runs.append({"wall_s": round(wall, 2), "cpu_s": round(cpu, 2), "sim_s": summary["sim_seconds"],
                         "loop_wall_s": summary["wall_seconds"], "load": round(os.getloadavg()[0], 1)})
    best = min(runs, key=lambda r: r["wall_s"])
    return {"x_real_time": round(best["sim_s"] / best["wall_s"], 2), "best": best, "runs": runs,
            "target": TARGET_VIDEO if video else TARGET_LOOP}


def print_user_path(user: dict) -> None:
    for name, r in user.items():
        if "error" in r:
            print(f"user path {name}: failed: {r['error']}")
            continue
        b = r["best"]
        print(f"user path {name:8s} `hw2 {' '.join(USER_COMMAND[:-1])}{' --video' if name == 'video' else ''}`: "
              f"{r['x_real_time']:.1f}x real time end to end ({b['sim_s']:.1f} s simulated in {b['wall_s']:.2f} s "
              "wall, "
              f"{b['cpu_s']:.2f} s CPU, of which the loop {b['loop_wall_s']:.2f} s; load {b['load']}; best of "
              f"{len(r['runs'])}), target {r['target']:.0f}x: {'ok' if r['x_real_time'] >= r['target'] else 'LOW'}")


def available_backends() -> list[str]:
    import ctypes.util

    found = [b for b, lib in (("egl", "EGL"), ("osmesa", "OSMesa")) if ctypes.util.find_library(lib)]
    return found + ["raycast"]


def run_child(backend: str, *extra) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"} | {"HW2_RENDERER": backend}
    proc = subprocess.run([sys.executable, __file__, "--child", backend, *extra], capture_output=True, text=True,
                          env=env, timeout=3600)
    if proc.returncode != 0:
        return {"backend": backend, "error": (proc.stderr.strip().splitlines() or ["failed"])[-1]}
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--cnn-hz", type=float, default=2.0, help="rate of the CNN detector (Hz)")
    parser.add_argument("--cnn-scenarios", type=int, default=53, help="scenarios run with the CNN (0: none)")
    parser.add_argument("--model", help="Problem 4's retrained model folder (default: the last `hw2 retrain`)")
    parser.add_argument("--repeats", type=int, default=3, help="runs of the user's command (the best is kept)")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    parser.add_argument("--cnn", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(measure_cnn(args.cnn_hz, args.cnn_scenarios, args.model) if args.cnn else measure(args.child)))
        return 0
    user = {"no video": user_path(args.repeats, video=False), "video": user_path(args.repeats, video=True)}
    rows = [run_child(b) for b in available_backends()]
    for r in rows:
        if "error" not in r:
            r["closed_loop_target_met"] = (r["closed_loop_x_real_time"] >= TARGET_LOOP
                                           and r["closed_loop_video_with_encoding_x_real_time"] >= TARGET_VIDEO)
    gl = next((r["backend"] for r in rows if "error" not in r and r["backend"] != "raycast"), "raycast")
    cnn = run_child(gl, "--cnn", "--cnn-hz", str(args.cnn_hz), "--cnn-scenarios", str(args.cnn_scenarios),
                    *(["--model", args.model] if args.model else []))
    if args.json:
        print(json.dumps({"backends": rows, "p5_cnn": cnn, "user_path_raycast": user,
                          "targets": {"physics": TARGET_PHYSICS, "closed_loop": TARGET_LOOP,
                                      "closed_loop_video": TARGET_VIDEO, "p5_demo_egl": TARGET_P5},
                          "load_average": os.getloadavg()}))
        return 0
    print(f"MuJoCo TurtleBot world on {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} "
          f"(targets: physics >= {TARGET_PHYSICS:.0f}x, closed loop >= {TARGET_LOOP:.0f}x real time, "
          f">= {TARGET_VIDEO:.0f}x with --video)")
    print(f"{'backend':8s} {'physics':>9s} {'render fps':>11s} {'loop cam10+lidar5':>18s} "
          f"{'+video (+mp4)':>16s} {'loop lidar only':>16s} {'scan ms':>8s}")
    for r in rows:
        if "error" in r:
            print(f"{r['backend']:8s} unavailable: {r['error']}")
            continue
        ok = lambda v, t: "ok" if v >= t else "LOW"  # noqa: E731
        print(f"{r['backend']:8s} {r['physics_x_real_time']:>7.0f}x {r['render_fps_300']:>11.0f} "
              f"{r['closed_loop_x_real_time']:>16.1f}x {r['closed_loop_video_x_real_time']:>6.1f}x "
              f"({r['closed_loop_video_with_encoding_x_real_time']:>4.1f}x) "
              f"{r['closed_loop_no_camera_x_real_time']:>15.1f}x "
              f"{r['lidar_scan_ms']:>8.3f}   physics {ok(r['physics_x_real_time'], TARGET_PHYSICS)}, "
              f"loop {ok(r['closed_loop_x_real_time'], TARGET_LOOP)}")
    for r in rows:
        if "closed_loop_ray_per_pixel_x_real_time" in r:
            ref = r["closed_loop_ray_per_pixel_x_real_time"]
            print(f"{r['backend']}: one ray per pixel (reference, same process) {ref:.1f}x real time; 2 x 2 "
                  f"pixels per ray {r['closed_loop_x_real_time']:.1f}x: {r['closed_loop_x_real_time'] / ref:.1f} times "
                  "faster")
    for r in rows:
        if "error" not in r and not r["closed_loop_target_met"]:
            short = TARGET_LOOP - r["closed_loop_x_real_time"]
            print(f"SHORTFALL: {r['backend']} closed loop {r['closed_loop_x_real_time']:.1f}x real time, target "
                  f"{TARGET_LOOP:.0f}x: {short:.1f}x ({short / TARGET_LOOP:.0%}) short")
    print_user_path(user)
    print_p5(rows, cnn, gl)
    return 0


def print_p5(rows, cnn, gl) -> None:
    """Problem 5's figures: the demo per backend (target with EGL), the CNN detector's demo and pass count."""
    for r in rows:
        if "error" in r:
            continue
        stops = ", ".join(f"{s['duration']:.1f} s at {s['distance_to_sign']:.3f} m" for s in r["p5_stops"])
        print(f"P5 demo {r['backend']:8s} {r['p5_demo_x_real_time']:5.1f}x real time ({r['p5_demo_sim_s']:.0f} s of "
              f"robot time in {r['p5_demo_wall_s']:.1f} s), stops: {stops or 'none'}, goal "
              f"{'reached' if r['p5_reached_goal'] else 'NOT reached'}")
        if r["backend"] == "egl" and r["p5_demo_x_real_time"] < TARGET_P5:
            print(f"SHORTFALL: P5 demo on EGL {r['p5_demo_x_real_time']:.1f}x real time, target {TARGET_P5:.0f}x")
    if "error" in cnn:
        print(f"P5 CNN detector ({gl}): unavailable: {cnn['error']}")
        return
    print(f"P5 CNN detector ({gl}) at {cnn['cnn_hz']:g} Hz: demo {cnn['demo_x_real_time']:.1f}x real time "
          f"({cnn['demo_wall_s']:.1f} s), stops {[round(s['distance_to_sign'], 3) for s in cnn['demo_stops']]}; "
          f"scenarios passed {cnn['scenarios_passed']}/{cnn['scenarios']}")
    for line in cnn["failures"]:
        print(f"  CNN failure: {line}")


if __name__ == "__main__":
    sys.exit(main())
