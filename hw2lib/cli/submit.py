"""`hw2 submit`: hand in the student tree you are in as one zip (the self-grade first)."""

from pathlib import Path

HELP = "hand in: grade your tree, then write hw2_submission.zip (student files, notebooks) at its root"


def add_arguments(parser):
    parser.add_argument("--out", type=Path, default=None,
                        help="where to write the zip (default: hw2_submission.zip at the tree's root)")
    parser.add_argument("--timeout", type=float, default=None,
                        help="time limit of every part of the self-grade in seconds (default: each part's own)")


def run(args) -> dict:
    import math
    import sys

    from hw2lib import safe_io
    from hw2lib.cli import CommandError
    from hw2lib.handout import grade, submit

    tree = grade.find_tree(Path.cwd())
    if tree is None:
        raise CommandError(f"{Path.cwd()}: not a workbook tree (no hw2lib/handout/ in it or above it): run hw2 submit "
                           "in your student tree")
    if args.timeout is not None and not (math.isfinite(args.timeout) and args.timeout > 0):
        raise CommandError(f"--timeout {args.timeout}: expected a finite number of seconds > 0")
    out = (args.out or tree / submit.DEFAULT_NAME).resolve()
    if out.suffix.lower() != ".zip":
        raise CommandError(f"--out {args.out}: expected a .zip file")
    safe_io.check_output_path(out, "--out")
    names = submit.members(tree)
    results = grade.grade(tree, timeout=args.timeout)
    warnings = submit.warnings(tree, results, names)
    if not args.json:
        print(f"tree {tree}\n{grade.table(results)}", flush=True)
        for line in warnings:
            print(f"hw2 submit: warning: {line}", file=sys.stderr)
    submit.write_zip(tree, names, out)
    return {"tree": str(tree), "out": str(out), "files": names, **grade.as_json(results), "warnings": warnings}


def describe(result: dict) -> str:
    return f"wrote {result['out']} ({len(result['files'])} files): hand this file in"
