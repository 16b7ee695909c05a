"""Speed of the MuJoCo TurtleBot world: figures printed, not timed tests.

    python benchmarks/bench_sim.py            # every backend found on this machine
    python benchmarks/bench_sim.py --json

Targets (2-core CPU): physics alone >= 100x real time; the closed loop (pose controller, camera
300x300 at 10 Hz, lidar at 5 Hz) >= 8x real time, and >= 5x while keeping the frames for --video
(MP4 encoding after the run counted too). The ray-cast camera also runs with one ray per pixel
(HW2_RAY_STRIDE=1, the renderer before rays were shared by 2 x 2 pixels) in the same process, as a
reference for the speed-up on a machine whose load changes. Each renderer backend runs in its own
process, because MuJoCo fixes its OpenGL platform (MUJOCO_GL) at import.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

TARGET_PHYSICS, TARGET_LOOP, TARGET_VIDEO = 100.0, 8.0, 5.0


def measure(backend: str) -> dict:
    """All figures for one backend, in this process (HW2_RENDERER already set by the caller)."""
    import numpy as np

    from hw2lib.robot.run import run_to_goal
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
    if used == "raycast":  # the reference in the same process: one ray per pixel
        os.environ["HW2_RAY_STRIDE"] = "1"
        ref, _ = run_to_goal(goal, seconds=40, camera_hz=10, lidar_hz=5, stop_when_parked=False)
        del os.environ["HW2_RAY_STRIDE"]
        out["closed_loop_ray_per_pixel_x_real_time"] = ref["real_time_factor"]
    return out


def available_backends() -> list[str]:
    import ctypes.util

    found = [b for b, lib in (("egl", "EGL"), ("osmesa", "OSMesa")) if ctypes.util.find_library(lib)]
    return found + ["raycast"]


def run_child(backend: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"} | {"HW2_RENDERER": backend}
    proc = subprocess.run([sys.executable, __file__, "--child", backend], capture_output=True, text=True,
                          env=env, timeout=600)
    if proc.returncode != 0:
        return {"backend": backend, "error": (proc.stderr.strip().splitlines() or ["failed"])[-1]}
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(measure(args.child)))
        return 0
    rows = [run_child(b) for b in available_backends()]
    for r in rows:
        if "error" not in r:
            r["closed_loop_target_met"] = (r["closed_loop_x_real_time"] >= TARGET_LOOP
                                           and r["closed_loop_video_with_encoding_x_real_time"] >= TARGET_VIDEO)
    if args.json:
        print(json.dumps({"backends": rows, "targets": {"physics": TARGET_PHYSICS, "closed_loop": TARGET_LOOP,
                                                         "closed_loop_video": TARGET_VIDEO},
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
    return 0


if __name__ == "__main__":
    sys.exit(main())
