"""Memory of a long recording: `hw2 sim --video` keeps its peak RSS flat however long it runs.

    python benchmarks/bench_memory.py                 # 600 s simulated with --video (target < 600 MB)
    python benchmarks/bench_memory.py --seconds 60 --bag --json

The goal lies outside the world, so the robot never parks and the run lasts all of --seconds. Each
run is its own process; its peak RSS (VmHWM; the ffmpeg encoder is a separate process with
bounded buffers) is printed beside the run length. Before frames were streamed, the camera alone cost ~2.7 MB per
simulated second (600 s: ~1.6 GB).
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

TARGET_MB = 600.0
ROOT = Path(__file__).resolve().parent.parent

# The child reads its peak from /proc/self/status (VmHWM: this process image's high-water mark).
# ru_maxrss would not do: Linux keeps it across execve, so a child of a big process (pytest) reports
# its parent's size.
_CHILD = """
import json, resource, sys
from hw2lib.cli import main
status = main(sys.argv[1:])
try:
    with open("/proc/self/status") as f:
        kb = next(int(line.split()[1]) for line in f if line.startswith("VmHWM:"))
except (OSError, StopIteration):
    kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"status": status, "peak_rss_mb": kb / 1024}), file=sys.stderr)
sys.exit(status)
"""


def peak_rss(seconds: float, video: bool = True, bag: bool = False) -> dict:
    """Peak RSS (MB) of one `hw2 sim --goal 50,0,0 --seconds SECONDS [--video] [--bag]` process."""
    with tempfile.TemporaryDirectory() as tmp:
        args = ["sim", "--goal", "50,0,0", "--seconds", str(seconds), "--json"]
        if video:
            args += ["--video", str(Path(tmp) / "cam.mp4")]
        if bag:
            args += ["--bag", str(Path(tmp) / "run")]
        env = {**os.environ, "PYTHONPATH": f"{ROOT}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
        proc = subprocess.run([sys.executable, "-c", _CHILD, *args], capture_output=True, text=True, env=env,
                              cwd=tmp)
        if proc.returncode != 0:
            raise RuntimeError(f"hw2 sim failed ({proc.returncode}): {proc.stderr[-800:]}")
        figures = json.loads(proc.stderr.strip().splitlines()[-1])
        run = json.loads(proc.stdout)
        video_mb = (Path(tmp) / "cam.mp4").stat().st_size / 2**20 if video else 0.0
    return {"sim_seconds": run["sim_seconds"], "wall_seconds": run["wall_seconds"],
            "peak_rss_mb": round(figures["peak_rss_mb"], 1),
            "video_mb": round(video_mb, 2), "video": video, "bag": bag}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=600.0, help="simulated seconds of the long run")
    parser.add_argument("--bag", action="store_true", help="also record a bag")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    rows = [peak_rss(10.0, bag=args.bag), peak_rss(args.seconds, bag=args.bag)]
    ok = rows[-1]["peak_rss_mb"] < TARGET_MB
    if args.json:
        print(json.dumps({"runs": rows, "target_mb": TARGET_MB, "ok": ok}))
    else:
        print(f"{'simulated':>10} {'wall':>7} {'peak RSS':>9} {'video':>7}")
        for r in rows:
            print(f"{r['sim_seconds']:>9.0f}s {r['wall_seconds']:>6.1f}s {r['peak_rss_mb']:>6.0f} MB "
                  f"{r['video_mb']:>5.1f} MB")
        print(f"target: peak RSS < {TARGET_MB:.0f} MB at {args.seconds:.0f} s simulated: {'ok' if ok else 'FAILED'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
