"""`hw2 handout OUTDIR`: the student version of the workbook."""

import sys
from pathlib import Path

HELP = "build the student version (solutions taken out, answer boxes empty; students hand in with hw2 submit)"


def add_arguments(parser):
    parser.add_argument("outdir", type=Path, help="where to write the student tree (must not exist or be empty)")
    parser.add_argument("--src", type=Path, default=None,
                        help="the solution tree (default: the tree of the current folder, else hw2lib's own)")
    parser.add_argument("--key", type=Path, default=None,
                        help="also write the regions as JSON here (the instructor's key; keep it private)")


def check_args(args) -> None:
    """OUTDIR and --key checked before anything is built (one line naming which and what is wrong)."""
    from hw2lib import safe_io
    from hw2lib.cli import CommandError

    out = safe_io.check_output_path(args.outdir, "OUTDIR", folder=True, make_parents=True)
    if out.is_dir() and any(out.iterdir()):
        raise CommandError(f"OUTDIR {out}: exists and is not empty (remove it first, or give a new folder)")
    if args.key is not None:
        safe_io.check_output_path(args.key, "--key", (".json",), not_inside={"OUTDIR (the student tree)": out})


def run(args) -> dict:
    from hw2lib.cli import CommandError
    from hw2lib.handout import build, grade
    from hw2lib.handout.markers import MarkerError

    check_args(args)
    src = grade.find_tree(args.src or Path.cwd()) or (None if args.src else grade.INSTRUCTOR_ROOT)
    if src is None:
        raise CommandError(f"{args.src}: not a workbook tree (no hw2lib/handout/ in it or above it)")
    known, errors = grade.registered_parts(src)
    if errors:
        raise CommandError("the checks do not load: " + "; ".join(f"{e['module']}: {e['error']}" for e in errors))
    try:
        handout = build.build(src, args.outdir, known_parts=set(known), key=args.key)
    except MarkerError as err:
        raise CommandError(str(err)) from None
    untracked = build.untracked_files(src)
    if untracked:
        print(f"hw2 handout: warning: not shipped, git does not know them: {', '.join(untracked)}", file=sys.stderr)
    return {"out": str(handout.out), "src": str(src), "files": len(handout.files),
            "code_parts": handout.parts("solution"), "written_parts": handout.parts("answer"),
            "hidden_regions": sum(r.kind == "hidden" for r in handout.regions)}


def describe(result: dict) -> str:
    return (f"student tree: {result['out']} ({result['files']} files from {result['src']})\n"
            f"{len(result['code_parts'])} code parts stubbed, {len(result['written_parts'])} answer boxes emptied, "
            f"{result['hidden_regions']} hidden-test regions removed")
