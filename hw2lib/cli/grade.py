"""`hw2 grade [P0 ... P5]`: each student part, solved / not yet / wrong / missing, with a hint.

Two uses: a student's self-check of their own tree (the tree holding the current folder, or
``--tree DIR``), and the instructor's grade of submissions with the hidden tests (``--hidden
--submission ZIP_OR_DIR ...``), judged by the checks of the tree of the `hw2` that runs, with the
student's code in a sandbox.
"""

import math
from pathlib import Path

HELP = ("self-check the student parts of your tree (or --tree DIR), or grade submissions with the hidden "
        "tests (--hidden --submission ZIP_OR_DIR ...)")
PROBLEMS = ("P0", "P1", "P2", "P3", "P4", "P5")


def add_arguments(parser):
    parser.add_argument("problems", nargs="*", metavar="PROBLEM",
                        help="problems to grade, P0 ... P5 (default: all)")
    parser.add_argument("--tree", type=Path, default=None,
                        help="the workbook tree to self-check (default: the one holding the current folder)")
    parser.add_argument("--submission", type=Path, action="append", default=None, metavar="ZIP_OR_DIR",
                        help="a submission to grade with --hidden: a zip (hw2 submit) or a folder laid out like the "
                             "student tree (repeat for several)")
    parser.add_argument("--hidden", action="store_true",
                        help="grade --submission with the instructor's checks, hidden tests included, sandboxed")
    parser.add_argument("--class", dest="klass", type=Path, default=None, metavar="DIR",
                        help="with --hidden: grade every *.zip and folder in DIR (a class), in parallel")
    parser.add_argument("--jobs", type=int, default=None,
                        help="submissions graded at once with --class (default: the number of cores)")
    parser.add_argument("--csv", type=Path, default=None, help="with --hidden: write the gradebook CSV here")
    parser.add_argument("--feedback", type=Path, default=None,
                        help="with --hidden: write one Markdown file per submission into this folder")
    parser.add_argument("--marks", type=Path, default=None,
                        help="a TA's marks of the written parts, CSV with columns id, part, points")
    parser.add_argument("--timeout", type=float, default=None,
                        help="time limit of every part in seconds (default: each part's own)")


def _check(args):
    from hw2lib.cli import CommandError

    unknown = [p for p in args.problems if p not in PROBLEMS]
    if unknown:
        raise CommandError(f"unknown problem {unknown[0]!r}: choose from {', '.join(PROBLEMS)}")
    if args.timeout is not None and not (math.isfinite(args.timeout) and args.timeout > 0):
        raise CommandError(f"--timeout {args.timeout}: expected a finite number of seconds > 0")
    if args.hidden and args.tree is not None:
        raise CommandError("--hidden grades submissions, never a tree in place: pass --submission "
                           f"{args.tree} instead")
    if (args.submission or args.klass) and not args.hidden:
        raise CommandError("--submission and --class are graded with the instructor's checks: add --hidden")
    if args.hidden and not (args.submission or args.klass):
        raise CommandError("--hidden needs --submission ZIP_OR_DIR (one or more) or --class DIR")
    if args.submission and args.klass:
        raise CommandError("--submission and --class: give one or the other")
    if not args.hidden and (args.csv or args.feedback or args.marks or args.jobs):
        raise CommandError("--csv, --feedback, --marks and --jobs go with --hidden")
    for path in args.submission or []:
        if not (path.is_file() or path.is_dir()):
            raise CommandError(f"--submission {path}: no such zip or folder")
    if args.klass is not None and not args.klass.is_dir():
        raise CommandError(f"--class {args.klass}: not a folder")
    if args.jobs is not None and not 1 <= args.jobs <= 64:
        raise CommandError(f"--jobs {args.jobs}: expected a whole number from 1 to 64")
    if args.marks is not None and not args.marks.is_file():
        raise CommandError(f"--marks {args.marks}: no such file")
    from hw2lib import safe_io

    if args.csv is not None:
        safe_io.check_output_path(args.csv, "--csv")
        if args.csv.suffix.lower() != ".csv":
            raise CommandError(f"--csv {args.csv}: expected a .csv file")
    if args.feedback is not None and args.feedback.exists() and not args.feedback.is_dir():
        raise CommandError(f"--feedback {args.feedback}: a file is in the way (expected a folder)")


def run(args) -> dict:
    from hw2lib.cli import CommandError
    from hw2lib.handout import grade

    _check(args)
    if args.hidden:
        return _hidden(args)
    if args.tree is not None:
        tree = args.tree.resolve()
        if grade.find_tree(tree) != tree:
            raise CommandError(f"--tree {args.tree}: not a workbook tree (no hw2lib/handout/ in it)")
    else:
        tree = grade.find_tree(Path.cwd())
        if tree is None:
            raise CommandError(f"{Path.cwd()}: not a workbook tree (no hw2lib/handout/ in it or above it); "
                               "pass --tree DIR")
    results = grade.grade(tree, args.problems, timeout=args.timeout)
    code = [r for r in results if r.status not in ("to mark", "marked") and not (r.status == "not yet" and
                                                                                 r.hint.startswith("write your"))]
    status = 0 if all(r.status == "solved" for r in code) else 1
    return {"tree": str(tree), **grade.as_json(results), "notes": grade.self_check_notes(tree), "exit_status": status}


def _hidden(args) -> dict:
    import os

    from hw2lib.cli import CommandError
    from hw2lib.handout import grade, points, sandbox

    why = sandbox.unavailable()
    if why:
        raise CommandError(f"hw2 grade --hidden refuses to run student code unsandboxed: {why}")
    try:
        marks = points.read_marks(args.marks) if args.marks else {}
    except points.MarksError as err:
        raise CommandError(str(err)) from None
    paths = grade.class_submissions(args.klass) if args.klass else list(args.submission)
    if args.klass and not paths:
        raise CommandError(f"--class {args.klass}: no *.zip or folder in it")
    jobs = args.jobs or (os.cpu_count() or 1) if args.klass else 1
    graded = grade.grade_many(paths, args.problems, jobs=jobs, timeout=args.timeout, progress=bool(args.klass))
    rows = [g.as_json(marks) for g in graded]
    if not args.klass and rows[0].get("error"):
        raise CommandError(rows[0]["error"])
    if args.csv:
        grade.write_csv(rows, args.csv)
    if args.feedback:
        args.feedback.mkdir(parents=True, exist_ok=True)
        for g, row in zip(graded, rows, strict=True):
            grade._atomic_write(args.feedback / f"{g.id}.md", grade.feedback_markdown(row, g.answers))
    ok = [r for r in rows if not r.get("error")]
    solved = all(p["status"] == "solved" for r in ok for p in r["parts"] if p["part"] not in _written(graded))
    status = 2 if not ok else 0 if solved and len(ok) == len(rows) else 1
    result = rows[0] if len(rows) == 1 and not args.klass else {"submissions": rows}
    return {**result, "exit_status": status}


def _written(graded) -> set[str]:
    return set().union(*(g.written for g in graded)) if graded else set()


def _one(result: dict) -> str:
    from hw2lib.handout.grade import Result, table

    head = [f"submission {result['id']}"] if "id" in result else [f"tree {result['tree']}"] if "tree" in result else []
    if result.get("error"):
        return "\n".join(head + [f"error: {result['error']}"])
    notes = [f"note: {n}" for n in result.get("notes", [])]
    score = ([f"score {result['score']} / {result['max_score']} (code parts); written parts {result['written_max']} "
              f"points to mark; total {result['total']}"] if "score" in result else [])
    return "\n".join(head + [table([Result(**r) for r in result["parts"]])] + score + notes)


def describe(result: dict) -> str:
    if "submissions" in result:
        return "\n\n".join(_one(r) for r in result["submissions"])
    return _one(result)
