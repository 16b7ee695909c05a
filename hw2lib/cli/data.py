"""`hw2 data [all|chessboards|scans|pedestrians|signs] [--seed N]`: (re)build the workbook's data."""

import importlib
import time

HELP = "generate the workbook's datasets (committed scans and chessboards, rendered caches)"

# target -> (module, function). Each function takes (seed: int) and returns a dict of figures
# (at least "files": number written and "dir": where).
TARGETS = {
    "scans": ("hw2lib.lidar", "write_course_scans"),
    "chessboards": ("hw2lib.chessboard", "write_dataset"),
    "pedestrians": ("hw2lib.datasets", "write_pedestrians"),
    "signs": ("hw2lib.datasets", "write_signs"),
}


def add_arguments(parser):
    parser.add_argument("target", nargs="?", default="all", choices=["all", *TARGETS],
                        help="which dataset to build")
    parser.add_argument("--seed", type=int, default=0, help="random seed (same seed, same bytes)")


def _generator(target):
    module_name, func_name = TARGETS[target]
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as err:
        if err.name != module_name:
            raise
        return None
    return getattr(module, func_name, None)


def run(args) -> dict:
    targets = list(TARGETS) if args.target == "all" else [args.target]
    results = {}
    for target in targets:
        generate = _generator(target)
        if generate is None:
            results[target] = {"status": "not yet built"}
            continue
        start = time.perf_counter()
        figures = generate(seed=args.seed)
        figures["seconds"] = round(time.perf_counter() - start, 3)
        results[target] = figures
    return {"seed": args.seed, "targets": results}


def describe(result) -> str:
    lines = [f"hw2 data (seed {result['seed']})"]
    for target, figures in result["targets"].items():
        if figures.get("status") == "not yet built":
            lines.append(f"  {target:<12} not yet built")
        else:
            lines.append(f"  {target:<12} {figures.get('files', '?')} files in {figures.get('dir', '?')}"
                         f" ({figures['seconds']:.1f} s)")
    return "\n".join(lines)
