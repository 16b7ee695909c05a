"""`hw2 autograder OUT.zip`: the Gradescope autograder bundle of this hw2's own tree."""

from pathlib import Path

HELP = "write a Gradescope autograder bundle (setup.sh, run_autograder and this tree) to OUT.zip"


def add_arguments(parser):
    parser.add_argument("out", type=Path, help="the bundle to write (a .zip)")


def run(args) -> dict:
    from hw2lib import safe_io
    from hw2lib.cli import CommandError
    from hw2lib.handout import autograder, grade

    if args.out.suffix.lower() != ".zip":
        raise CommandError(f"{args.out}: expected a .zip file")
    out = safe_io.check_output_path(args.out, "OUT.zip")
    if out.resolve().is_relative_to(grade.INSTRUCTOR_ROOT) and not out.resolve().is_relative_to(
            grade.INSTRUCTOR_ROOT / "build"):
        raise CommandError(f"{args.out}: inside the tree being bundled (write it elsewhere, or into build/)")
    members = autograder.write_bundle(grade.INSTRUCTOR_ROOT, out.resolve())
    return {"out": str(out.resolve()), "tree": str(grade.INSTRUCTOR_ROOT), "files": len(members)}


def describe(result: dict) -> str:
    return (f"wrote {result['out']} ({result['files']} files from {result['tree']}): upload it as the autograder "
            "of a Gradescope programming assignment")
