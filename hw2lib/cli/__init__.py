"""`hw2 <command>`: the original course's commands, one module per command in this package.

Each command module defines HELP (one line), `add_arguments(parser)` and `run(args) -> dict`; the
dict is what `--json` prints. A module may define `describe(result) -> str` for the human-readable
output. Heavy imports happen inside `run`, so `hw2 --help` stays fast.
"""

import argparse
import importlib
import json
import math
import sys

COMMANDS = {
    "data": "hw2lib.cli.data",
    "calibrate": "hw2lib.cli.calibrate",
    "lines": "hw2lib.cli.lines",
    "svm": "hw2lib.cli.svm",
    "retrain": "hw2lib.cli.retrain",
    "classify": "hw2lib.cli.classify",
    "detect": "hw2lib.cli.detect",
    "sim": "hw2lib.cli.sim",
    "teleop": "hw2lib.cli.teleop",
    "handout": "hw2lib.cli.handout",
    "grade": "hw2lib.cli.grade",
}


class CommandError(Exception):
    """A problem with the user's input: printed as one clear line, exit status 2."""


def parse_pose(text: str, option: str = "--goal") -> tuple[float, float, float]:
    """'X,Y,TH' -> (x, y, th) of finite numbers; anything else is a CommandError naming `option`."""
    parts = [p.strip() for p in text.split(",")]
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) != 3:
        raise CommandError(f"{option} {text!r}: expected X,Y,TH (three numbers, e.g. 1.5,-4,0)")
    if not all(math.isfinite(v) for v in values):
        raise CommandError(f"{option} {text!r}: expected X,Y,TH as finite numbers (no nan or inf)")
    return values


def _load(name: str):
    return importlib.import_module(COMMANDS[name])


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hw2",
        description="AA274 Problem Set 2 (Perception) workbook: data, algorithms and the simulated robot.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMANDS:
        module = _load(name)
        help_text = module.HELP if not hasattr(module, "help_for") else module.help_for(name)
        p = sub.add_parser(name, help=help_text, description=help_text,
                           formatter_class=argparse.ArgumentDefaultsHelpFormatter)
        if hasattr(module, "add_arguments_for"):
            module.add_arguments_for(name, p)
        else:
            module.add_arguments(p)
        p.add_argument("--json", action="store_true", help="print one JSON object with the results")
        p.set_defaults(_module=module)
    return parser


def _describe(result: dict) -> str:
    lines = []
    for key, value in result.items():
        text = json.dumps(value) if isinstance(value, (list, dict)) else str(value)
        if len(text) > 100:
            text = text[:97] + "..."
        lines.append(f"{key}: {text}")
    return "\n".join(lines)


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    module = args._module
    try:
        result = module.run(args)
    except (CommandError, NotImplementedError) as err:
        # NotImplementedError: a student part of the handout not written yet ("P2 (i): fit ...").
        message = str(err) if isinstance(err, CommandError) else f"not written yet: {str(err).splitlines()[0]}"
        if args.json:
            print(json.dumps({"error": message}))
        print(f"hw2 {args.command}: error: {message}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(result, default=float))
    else:
        describe = getattr(module, "describe", _describe)
        print(describe(result))
    return int(result.get("exit_status", 0)) if isinstance(result, dict) else 0


if __name__ == "__main__":
    sys.exit(main())
