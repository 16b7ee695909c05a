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
    if args.submission and not args.hidden:
        raise CommandError("--submission is graded with the instructor's checks: add --hidden")
    if args.hidden and not args.submission:
        raise CommandError("--hidden needs --submission ZIP_OR_DIR (one or more)")
    for path in args.submission or []:
        if not (path.is_file() or path.is_dir()):
            raise CommandError(f"--submission {path}: no such zip or folder")


def run(args) -> dict:
    from hw2lib.cli import CommandError
    from hw2lib.handout import grade

    _check(args)
    if args.hidden:
        graded = []
        for path in args.submission:
            try:
                graded.append(grade.grade_submission(path, args.problems, timeout=args.timeout).as_json())
            except grade.GradeError as err:
                raise CommandError(str(err)) from None
        return graded[0] if len(graded) == 1 else {"submissions": graded}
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
    return {"tree": str(tree), **grade.as_json(results), "notes": grade.self_check_notes(tree)}


def _one(result: dict) -> str:
    from hw2lib.handout.grade import Result, table

    head = [f"submission {result['id']}"] if "id" in result else [f"tree {result['tree']}"] if "tree" in result else []
    notes = [f"note: {n}" for n in result.get("notes", [])]
    return "\n".join(head + [table([Result(**r) for r in result["parts"]])] + notes)


def describe(result: dict) -> str:
    if "submissions" in result:
        return "\n\n".join(_one(r) for r in result["submissions"])
    return _one(result)
