"""`hw2 data [all|chessboards|scans|pedestrians|signs] [--seed N]`: (re)build the workbook's data."""

import importlib
import time
from pathlib import Path

from hw2lib.cli import CommandError, check_seed

HELP = "generate the workbook's datasets (committed scans and chessboards, rendered caches)"

# target -> (module, function). Each function takes (seed: int, out_dir: Path | None), validates
# its arguments before touching anything, writes its folder atomically with a manifest
# (hw2lib.safe_io.atomic_dir + write_manifest) and returns a dict of figures (at least "files":
# number written and "dir": where). out_dir None means its folder under data/.
TARGETS = {
    "scans": ("hw2lib.lines.scans", "write_course_scans"),
    "chessboards": ("hw2lib.calibration.boards", "write_dataset"),
    "pedestrians": ("hw2lib.cli.data", "write_pedestrians"),  # below: P3's file format + the sim's renderer
    "signs": ("hw2lib.datasets.stop_signs", "write_signs"),
}


def add_arguments(parser):
    parser.add_argument("target", nargs="?", default="all", choices=["all", *TARGETS],
                        help="which dataset to build")
    parser.add_argument("--seed", type=int, default=0, help="random seed, an integer >= 0 (same seed, same bytes)")
    parser.add_argument("--data-dir", type=Path, default=None, metavar="DIR",
                        help="scans, chessboards: write into DIR/<target> instead of the workbook's data/ folders")
    parser.add_argument("--from-inria", metavar="DIR", help="pedestrians: convert an INRIA-style folder (pos/, neg/)")
    parser.add_argument("--out", metavar="NPZ", help="pedestrians: where to write the npz")


def _generator(target):
    """The generator function of a target."""
    module_name, func_name = TARGETS[target]
    return getattr(importlib.import_module(module_name), func_name)


def write_pedestrians(seed: int, **options) -> dict:
    """The pedestrians target: `hw2lib.pedestrians.data`'s file and cache, rendered by `hw2lib.sim` (the
    problem package does not import the simulator, so the two meet here)."""
    from hw2lib.datasets import pedestrian_windows
    from hw2lib.pedestrians import data

    return data.write_pedestrians(seed=seed, render=pedestrian_windows.render_dataset,
                                  version=pedestrian_windows.VERSION, **options)


def _options(target, args) -> dict:
    """Target-specific options (pedestrians: --from-inria, --out); errors in them exit with status 2."""
    if target != "pedestrians":
        if getattr(args, "from_inria", None) or getattr(args, "out", None):
            raise CommandError(f"--from-inria and --out are options of the pedestrians target, not {target}")
        return {}
    if args.from_inria and not args.out:
        raise CommandError("--from-inria DIR needs --out NPZ (where to write the dataset)")
    return {"from_inria": args.from_inria, "out": args.out}


def run(args) -> dict:
    check_seed(args.seed)  # before anything is touched
    targets = list(TARGETS) if args.target == "all" else [args.target]
    if args.data_dir is not None and not args.data_dir.is_dir():
        raise CommandError(f"--data-dir {args.data_dir}: no such folder; create it first")
    results = {}
    for target in targets:
        generate = _generator(target)
        start = time.perf_counter()
        options = _options(target, args)
        if args.data_dir is not None:
            if target == "pedestrians":
                raise CommandError("--data-dir is for scans and chessboards; pedestrians takes --out NPZ")
            options["out_dir"] = args.data_dir / target
        try:
            figures = generate(seed=args.seed, **options)
        except ValueError as err:  # bad seed, folder or file (DatasetError is a ValueError): one line, status 2
            if target != "pedestrians":
                raise
            raise CommandError(str(err)) from None
        figures["seconds"] = round(time.perf_counter() - start, 3)
        results[target] = figures
    return {"seed": args.seed, "targets": results}


def describe(result) -> str:
    lines = [f"hw2 data (seed {result['seed']})"]
    for target, figures in result["targets"].items():
        lines.append(f"  {target:<12} {figures.get('files', '?')} files in {figures.get('dir', '?')}"
                     f" ({figures['seconds']:.1f} s)")
    return "\n".join(lines)
