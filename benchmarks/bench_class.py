"""Class grading speed: 20 generated submissions that differ from each other (each solves a
different subset of the parts, seeded), graded P0-P5 with the hidden tests by `hw2 grade --hidden
--class` at --jobs 2, in submissions per minute; and where one submission's time goes.

    python benchmarks/bench_class.py [--count 20] [--jobs 2] [--seed 0]
"""

import argparse
import random
import statistics
import sys
import tempfile
import time
import zipfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def make_class(folder: Path, count: int, seed: int) -> list[Path]:
    from hw2lib.handout import build, grade

    base = grade.student_base(REPO)
    rng = random.Random(seed)
    parts = sorted({r.part for r in base.regions if r.kind == "solution"})
    paths = []
    for k in range(count):
        solved = set(rng.sample(parts, rng.randint(len(parts) // 2, len(parts))))
        tree = folder / f"tree{k:02d}"
        build.reinsert_tree(base.root, [r for r in base.regions if r.kind != "hidden" and
                                        (r.kind == "answer" or r.part in solved)], tree)
        path = folder / f"student{k:02d}.zip"
        with zipfile.ZipFile(path, "w") as zf:
            for name in sorted({r.path for r in base.regions if r.kind != "hidden"}):
                zf.write(tree / name, name)
        paths.append(path)
    return paths


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=20)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    from hw2lib.handout import grade

    with tempfile.TemporaryDirectory() as tmp:
        paths = make_class(Path(tmp), args.count, args.seed)
        start = time.perf_counter()
        graded = grade.grade_many(paths, jobs=args.jobs)
        seconds = time.perf_counter() - start
    assert not [g for g in graded if g.error], [g.error for g in graded if g.error]
    scores = [g.as_json()["score"] for g in graded]
    assert len(set(scores)) > 1, "the generated submissions should differ"
    parts = [sum(r.seconds for r in g.parts) for g in graded]
    per = seconds * args.jobs / len(graded)
    print(f"{len(graded)} submissions (scores {min(scores):.1f}-{max(scores):.1f}) at --jobs {args.jobs}: "
          f"{seconds:.1f} s, {60 * len(graded) / seconds:.1f} submissions per minute")
    print(f"per submission and job: {per:.1f} s, of which the checks' parts {statistics.mean(parts):.1f} s and "
          f"start-up (the judge's imports, the worker's sandbox and imports), reading and splicing "
          f"{per - statistics.mean(parts):.1f} s")


if __name__ == "__main__":
    main()
