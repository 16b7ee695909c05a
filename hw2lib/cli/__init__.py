"""`hw2 <command>`: the original course's commands, one module per command in this package.

Each command module defines HELP (one line), `add_arguments(parser)` and `run(args) -> dict`; the
dict is what `--json` prints. A module may define `describe(result) -> str` for the human-readable
output. Heavy imports happen inside `run`, so `hw2 --help` stays fast.
"""

import argparse
import contextlib
import importlib
import json
import math
import os
import signal
import sys

from hw2lib.safe_io import interrupts_raise
from hw2lib.validate import InputError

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
    "submit": "hw2lib.cli.submit",
    "autograder": "hw2lib.cli.autograder",
}


class CommandError(InputError):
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
# What the top level turns into one line + exit status 2. Anything else is a bug and keeps its
# traceback (HW2_TRACEBACK=1 shows the traceback of these too).
# OSError: whatever the operating system refuses at the boundary (a file in the way, a full disk)
# is one line naming the file (`_error_line`), never a traceback.
EXPECTED_ERRORS = (InputError, OSError)
MAX_SEED = 2**32 - 1  # numpy's legacy generators and torch.manual_seed both take it


def check_seed(seed: int, option: str = "--seed") -> int:
    """A seed from the command line: an integer >= 0 and <= MAX_SEED, else a CommandError naming the option.
    Every command's --seed goes through here."""
    if not 0 <= seed <= MAX_SEED:
        raise CommandError(f"{option} {seed}: expected an integer >= 0 and <= {MAX_SEED}")
    return seed


def check_number(value: float, option: str, low: float = 0.0, high: float = math.inf, low_inclusive=False) -> float:
    """A number from the command line: finite, > low (>= low with `low_inclusive`) and <= high, else a
    CommandError naming the option and the bounds."""
    above = value >= low if low_inclusive else value > low
    if not (math.isfinite(value) and above and value <= high):
        bound = f"{'>=' if low_inclusive else '>'} {low:g}" + (f" and <= {high:g}" if math.isfinite(high) else "")
        raise CommandError(f"{option} {value}: expected a finite number {bound}")
    return value


def check_count(value: int, option: str, high: int, low: int = 1) -> int:
    """An integer count from the command line in [low, high] (bounded, so memory stays bounded)."""
    if not low <= value <= high:
        raise CommandError(f"{option} {value}: expected an integer from {low} to {high}")
    return value


def finite_json(value):
    """`value` with every NaN or infinite float replaced by None (JSON has no NaN or Infinity)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: finite_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite_json(v) for v in value]
    if hasattr(value, "tolist"):  # numpy scalars and arrays
        return finite_json(value.tolist())
    return value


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
        p = sub.add_parser(name, help=module.HELP, description=module.HELP,
                           formatter_class=argparse.ArgumentDefaultsHelpFormatter)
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


def _print_result(args, module, result) -> None:
    if args.json:
        print(json.dumps(finite_json(result), default=float, allow_nan=False))
    else:
        describe = getattr(module, "describe", _describe)
        print(describe(result))
    sys.stdout.flush()


def _error_line(err: BaseException) -> str:
    if isinstance(err, OSError) and err.filename is not None and not isinstance(err, InputError):
        return f"{err.filename}: {err.strerror}"
    return str(err).splitlines()[0] if str(err) else type(err).__name__


def main(argv=None) -> int:
    """Run one command. Expected errors (EXPECTED_ERRORS) are one line on stderr and exit status 2;
    Ctrl-C and SIGTERM are one line and 128 + signal; a closed stdout (`| head`) exits quietly."""
    args = build_parser().parse_args(argv)  # --help and bad flags: argparse exits (status 0 / 2)
    module = args._module
    try:
        with interrupts_raise():
            result = module.run(args)
            _print_result(args, module, result)
    except BrokenPipeError:  # the reader went away (`hw2 lines | head -1`): not an error of ours
        with contextlib.suppress(OSError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except (*EXPECTED_ERRORS, NotImplementedError) as err:
        if os.environ.get("HW2_TRACEBACK"):
            raise
        # NotImplementedError: a student part of the handout not written yet ("P2 (i): fit ...").
        message = (f"not written yet: {str(err).splitlines()[0]}" if isinstance(err, NotImplementedError)
                   else _error_line(err))
        if args.json:
            print(json.dumps({"error": message}))
        print(f"hw2 {args.command}: error: {message}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as err:
        signum = getattr(err, "signum", signal.SIGINT)
        print(f"hw2 {args.command}: interrupted by {signal.Signals(signum).name}; stopped cleanly "
              "(open recordings were closed)", file=sys.stderr)
        return 128 + signum
    return int(result.get("exit_status", 0)) if isinstance(result, dict) else 0


if __name__ == "__main__":
    sys.exit(main())
