"""Class grading speed: 20 generated submissions that differ from each other (each solves a
different subset of the parts, seeded, and signs its written answers; `--solved-from 1`: every
submission solves every part), graded P0-P5 with the hidden tests as `hw2 grade --hidden
--class` does, at --jobs 2, in submissions per minute; and where one submission's time goes.

The ways of grading run on the same submissions, one after the other, each ``--repeats`` times:
"fresh" (a judge process and a sandbox per submission), "served" (a judge server per job loads
the checks once and forks a fresh judge per submission; a sandbox per submission) and "zygote"
(as served, and each worker is forked by a zygote per job that has imported numpy, torch and cv2
once, in one sandbox reset between submissions: the default of `hw2 grade --class`). Nothing is
cached between submissions: every submission's ground truth is computed by its own judge, and
every worker imports the student's modules afresh. Besides the wall
time (noisy on a shared machine), the CPU time each submission costs: its judge (loading the
checks, then the checks' ground truth and the proxies), its worker (imports and the student's
code) and this process (reading and splicing); on an otherwise idle machine the rate is at most
``60 * cores / CPU seconds per submission``.

    python benchmarks/bench_class.py [--count 20] [--jobs 2] [--seed 0] [--repeats 1] [--ways fresh,zygote]
"""

import argparse
import dataclasses
import math
import os
import random
import statistics
import sys
import tempfile
import time
import zipfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def signed_answer(region, k: int):
    """The written answer `region` with a last line naming submission k (so that no two answers agree)."""
    return dataclasses.replace(region, lines=[*region.lines[:-1], f"(submission {k})\n", region.lines[-1]])


def make_class(folder: Path, count: int, seed: int, solved_from: float = 0.5) -> list[Path]:
    """`count` submissions, each solving a seeded random subset of the code parts (at least
    `solved_from` of them; 1: every part) and answering every written part in words of its own."""
    from hw2lib.handout import build, grade

    base = grade.student_base(REPO)
    rng = random.Random(seed)
    parts = sorted({r.part for r in base.regions if r.kind == "solution"})
    paths = []
    for k in range(count):
        solved = set(rng.sample(parts, rng.randint(math.ceil(len(parts) * solved_from), len(parts))))
        tree = folder / f"tree{k:02d}"
        build.reinsert_tree(base.root, [signed_answer(r, k) if r.kind == "answer" else r for r in base.regions
                                        if r.kind == "answer" or (r.kind == "solution" and r.part in solved)], tree)
        path = folder / f"student{k:02d}.zip"
        with zipfile.ZipFile(path, "w") as zf:
            for name in sorted({r.path for r in base.regions if r.kind != "hidden"}):
                zf.write(tree / name, name)
        paths.append(path)
    return paths


def contents(path: Path) -> tuple:
    """What a submission zip holds: (name, bytes) of each member, without the zip's timestamps."""
    with zipfile.ZipFile(path) as zf:
        return tuple((name, zf.read(name)) for name in sorted(zf.namelist()))


def load_average() -> str:
    return " ".join(f"{x:.1f}" for x in os.getloadavg())


WAYS = {"fresh": dict(serve=False, zygote=False), "served": dict(serve=True, zygote=False),
        "zygote": dict(serve=True, zygote=True)}


def grade_class(paths: list[Path], jobs: int, how: dict) -> dict:
    """Grade ``paths`` one way: the graded submissions, wall seconds and this process's CPU time."""
    from hw2lib.handout import grade

    load_before, own_before = load_average(), os.times()
    start = time.perf_counter()
    graded = grade.grade_many(paths, jobs=jobs, **how)
    seconds = time.perf_counter() - start
    own = os.times()
    assert not [g for g in graded if g.error], [g.error for g in graded if g.error]
    return {"graded": graded, "seconds": seconds, "load": f"{load_before} -> {load_average()}",
            "own_cpu": (own.user + own.system) - (own_before.user + own_before.system)}


def summary(run: dict, jobs: int) -> dict:
    """Per submission means: where its time went."""
    graded, n = run["graded"], len(run["graded"])
    total = {key: sum(g.timings.get(key, 0.0) for g in graded) for key in
             ("judge_cpu", "load_cpu", "worker_cpu", "worker_ready", "worker_starts", "worker_forked",
              "server_load_cpu")}
    per = {key: value / n for key, value in total.items()}
    per["load"] = per["load_cpu"] + per["server_load_cpu"]   # the judge's loading of the checks
    per["checks_cpu"] = per["judge_cpu"] - per["load_cpu"]
    per["own_cpu"] = run["own_cpu"] / n
    per["cpu"] = per["load"] + per["checks_cpu"] + per["worker_cpu"] + per["own_cpu"]
    per["parts"] = statistics.mean(sum(r.seconds for r in g.parts) for g in graded)
    per["rate"] = 60 * n / run["seconds"]
    per["cpu_rate"] = 60 * jobs / per["cpu"]
    return per


def part_times(graded) -> list[tuple[str, float]]:
    by_part: dict[str, list[float]] = {}
    for g in graded:
        for r in g.parts:
            if r.seconds:
                by_part.setdefault(r.part, []).append(r.seconds)
    return sorted(((p, statistics.mean(s)) for p, s in by_part.items()), key=lambda x: -x[1])


def grades(graded) -> list:
    return [[(r.part, r.status, r.hint, r.points) for r in g.parts] + [g.as_json()["score"]] for g in graded]


def report(way: str, run: dict, per: dict) -> None:
    n = len(run["graded"])
    print(f"{way:>6}: {n} submissions in {run['seconds']:.1f} s, {per['rate']:.1f} per minute (load {run['load']}); "
          f"CPU {per['cpu']:.2f} s per submission -> at most {per['cpu_rate']:.1f} per minute on idle cores")
    print(f"        per submission: judge loading the checks {per['load']:.2f} s CPU, the checks' ground truth and "
          f"proxies {per['checks_cpu']:.2f} s CPU, worker (imports + student code) {per['worker_cpu']:.2f} s CPU "
          f"({per['worker_starts']:.1f} starts, {per['worker_forked']:.1f} by a zygote, ready after "
          f"{per['worker_ready']:.2f} s wall), reading and splicing "
          f"{per['own_cpu']:.2f} s CPU; parts {per['parts']:.2f} s wall")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=20)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--solved-from", type=float, default=0.5,
                        help="the least share of code parts a submission solves (1: every part, the costliest class)")
    parser.add_argument("--ways", default="fresh,zygote", help=f"comma-separated, of {', '.join(WAYS)}")
    args = parser.parse_args()
    ways = [(way, WAYS[way]) for way in args.ways.split(",")]
    with tempfile.TemporaryDirectory() as tmp:
        paths = make_class(Path(tmp), args.count, args.seed, args.solved_from)
        assert len({contents(p) for p in paths}) == len(paths), "the generated submissions should differ"
        runs: dict[str, list[dict]] = {way: [] for way, _ in ways}
        for _ in range(args.repeats):
            for way, how in ways:
                run = grade_class(paths, args.jobs, how)
                runs[way].append(run)
                report(way, run, summary(run, args.jobs))
    first = [grades(r[0]["graded"]) for r in runs.values()]
    assert all(g == first[0] for g in first), "the ways graded the same submissions differently"
    scores = [g.as_json()["score"] for g in next(iter(runs.values()))[0]["graded"]]
    print(f"scores {min(scores):.1f}-{max(scores):.1f}; the same statuses, hints and points every way: "
          f"{', '.join(runs)}")
    if "fresh" in runs:
        fresh = [summary(r, args.jobs) for r in runs["fresh"]]
        for way in [w for w in runs if w != "fresh"]:
            other = [summary(r, args.jobs) for r in runs[way]]
            ratio = {key: statistics.mean(s[key] for s in other) / statistics.mean(f[key] for f in fresh)
                     for key in ("rate", "cpu")}
            print(f"{way} / fresh: wall rate x{ratio['rate']:.2f}, CPU per submission x{ratio['cpu']:.2f}")
    graded = next(iter(runs.values()))[-1]["graded"]
    print("slowest parts (mean s wall): " + ", ".join(f"{p} {s:.2f}" for p, s in part_times(graded)[:10]))


if __name__ == "__main__":
    main()
