"""`hw2 grade [P0 ... P5]`: each student part of a tree, solved / not yet / wrong, with a hint."""

from pathlib import Path

HELP = "self-check the student parts of the tree you are in (or --tree DIR): solved / not yet / wrong"
PROBLEMS = ("P0", "P1", "P2", "P3", "P4", "P5")


def add_arguments(parser):
    parser.add_argument("problems", nargs="*", metavar="PROBLEM",
                        help="problems to grade, P0 ... P5 (default: all)")
    parser.add_argument("--tree", type=Path, default=None,
                        help="the workbook tree to grade (default: the one holding the current folder)")
    parser.add_argument("--hidden", action="store_true",
                        help="also run the instructor's hidden tests (from this hw2's own tree) on --tree")
    parser.add_argument("--timeout", type=float, default=None,
                        help="time limit of every part in seconds (default: each part's own)")


def run(args) -> dict:
    from hw2lib.cli import CommandError
    from hw2lib.handout import grade

    unknown = [p for p in args.problems if p not in PROBLEMS]
    if unknown:
        raise CommandError(f"unknown problem {unknown[0]!r}: choose from {', '.join(PROBLEMS)}")
    tree = grade.find_tree(args.tree or Path.cwd())
    if tree is None:
        where = args.tree or Path.cwd()
        raise CommandError(f"{where}: not a workbook tree (no hw2lib/handout/ in it or above it); pass --tree DIR")
    if args.hidden and tree == grade.INSTRUCTOR_ROOT and not args.tree:
        raise CommandError("--hidden grades a submission: pass --tree SUBMISSION")
    results = grade.grade(tree, args.problems, instructor=grade.INSTRUCTOR_ROOT if args.hidden else None,
                          timeout=args.timeout)
    return grade.as_json(results)


def describe(result: dict) -> str:
    from hw2lib.handout.grade import Result, table

    return table([Result(**r) for r in result["parts"]])
