"""Run benchmarks and print their output as Markdown entries for benchmarks/README.md.

    python benchmarks/summarise.py                      # every bench_*.py
    python benchmarks/summarise.py bench_sim bench_hog  # some of them, in that order
    python benchmarks/summarise.py bench_sim --args "--cnn-scenarios 0"  # with arguments (named in the entry)

Each entry is a heading line with the benchmark, the date, the commit and the machine's load average
(1 minute) when it started, then the benchmark's own output verbatim in a code block, so a recorded
figure is always what a benchmark printed. Paste an entry under that benchmark's "Recorded" list in
benchmarks/README.md, newest first. A benchmark that fails is reported with its exit status and the
last lines of its error output, and the others still run.
"""

import argparse
import datetime
import os
import shlex
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def commit() -> str:
    result = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=HERE, capture_output=True, text=True)
    return result.stdout.strip() or "unknown"


def entry(name: str, output: str, status: int, started: datetime.datetime, load: float,
          args: tuple[str, ...] = ()) -> str:
    """One Markdown entry: a heading line, then the output in a code block."""
    verdict = "" if status == 0 else f", exit status {status}"
    return (f"- `{' '.join([name, *args])}`, {started:%Y-%m-%d %H:%M} UTC, commit {commit()}, load {load:.1f} on "
            f"{os.cpu_count()} cores{verdict}:\n\n  ```text\n"
            + "".join(f"  {line}\n" for line in output.rstrip("\n").splitlines()) + "  ```\n")


def run(name: str, args: tuple[str, ...] = ()) -> str:
    script = HERE / f"{name.removesuffix('.py')}.py"
    if not script.is_file():
        raise SystemExit(f"summarise: {script}: no such benchmark")
    started, load = datetime.datetime.now(datetime.UTC), os.getloadavg()[0]
    result = subprocess.run([sys.executable, str(script), *args], capture_output=True, text=True)
    output = result.stdout if result.returncode == 0 else result.stdout + "\n".join(result.stderr.splitlines()[-5:])
    return entry(script.stem, output, result.returncode, started, load, args)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("benchmarks", nargs="*", help="bench_NAME (default: every bench_*.py)")
    parser.add_argument("--args", default="", help="arguments passed to each benchmark run")
    args = parser.parse_args(argv)
    names = args.benchmarks or sorted(p.stem for p in HERE.glob("bench_*.py"))
    for name in names:
        print(run(name, tuple(shlex.split(args.args))), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
