"""Time of one full hidden grade (P0-P5) of a solved submission, against the same checks run in one
process over the solution tree (the in-process design the judge/worker split replaced), in one run.

    python benchmarks/bench_grade.py [--repeat 3]

Prints both times, their ratio, and where the sandboxed grade's time goes: building the student
version, reading and splicing the submission, the judge's start-up (imports and the warm worker's),
and the parts themselves (the slowest named).
"""

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

IN_PROCESS = """
import time, sys
start = time.perf_counter()
from hw2lib.handout import checks
checks.load_all()
failed = []
for part, cs in checks.REGISTRY.items():
    for c in cs:
        try:
            c.func()
        except Exception as err:
            failed.append((part, repr(err)))
print(time.perf_counter() - start, len(failed))
"""


def in_process_seconds() -> float:
    done = subprocess.run([sys.executable, "-c", IN_PROCESS], cwd=REPO, capture_output=True, text=True, check=True,
                          env={"PYTHONPATH": str(REPO), "MPLBACKEND": "Agg", "OMP_NUM_THREADS": "1",
                               "PATH": "/usr/bin:/bin", "TQDM_DISABLE": "1"})
    seconds, failed = done.stdout.split()
    assert int(failed) == 0, "the solution tree does not pass its own checks"
    return float(seconds)


def solved_zip(folder: Path) -> Path:
    from hw2lib.handout import build, grade

    base = grade.student_base(REPO)
    handout = build.Handout(base.root, base.files, base.regions)
    build.reinsert_tree(handout.out, handout.regions, folder / "solved")
    path = folder / "solved.zip"
    with zipfile.ZipFile(path, "w") as zf:
        for name in sorted({r.path for r in handout.regions if r.kind != "hidden"}):
            zf.write(folder / "solved" / name, name)
    return path


def sandboxed_grade(path: Path) -> tuple[float, dict]:
    from hw2lib.handout import grade

    start = time.perf_counter()
    graded = grade.grade_submission(path)
    seconds = time.perf_counter() - start
    assert {r.status for r in graded.parts} == {"solved", "to mark"}, [(r.part, r.hint) for r in graded.parts
                                                                        if r.status not in ("solved", "to mark")]
    return seconds, {r.part: r.seconds for r in graded.parts}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    from hw2lib.handout import grade

    start = time.perf_counter()
    grade.student_base(REPO)
    base_seconds = time.perf_counter() - start
    with tempfile.TemporaryDirectory() as tmp:
        path = solved_zip(Path(tmp))
        ref, new, parts = [], [], {}
        for _ in range(args.repeat):
            ref.append(in_process_seconds())
            seconds, parts = sandboxed_grade(path)
            new.append(seconds)
    r, n = statistics.median(ref), statistics.median(new)
    in_parts = sum(parts.values())
    print(f"in one process (checks and student code together): {r:6.2f} s  (median of {args.repeat})")
    print(f"judge + sandboxed worker (hw2 grade --hidden):      {n:6.2f} s  (median of {args.repeat})")
    print(f"ratio: {n / r:.2f}x")
    print(f"where the sandboxed grade's time goes: student version built once per run {base_seconds:.2f} s; "
          f"parts {in_parts:.2f} s; start-up, reading and splicing {n - in_parts:.2f} s")
    for part, s in sorted(parts.items(), key=lambda kv: -kv[1])[:5]:
        print(f"  {s:6.2f} s  {part}")


if __name__ == "__main__":
    main()
