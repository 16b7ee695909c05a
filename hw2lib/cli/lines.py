"""`hw2 lines [SCAN.csv ...]`: split-and-merge line extraction on range scans (Problem 2)."""

import math
from pathlib import Path

HELP = "extract line segments from range scans by split-and-merge (Problem 2)"


def add_arguments(parser):
    parser.add_argument("scans", nargs="*", type=Path,
                        help="scan CSV files in the course format (default: the three scans in data/scans/)")
    parser.add_argument("--threshold", type=float, default=0.02,
                        help="LINE_POINT_DIST_THRESHOLD: largest point-to-line distance in a line (m)")
    parser.add_argument("--min-points", type=int, default=4,
                        help="MIN_POINTS_PER_SEGMENT: fewest points a segment may have")
    parser.add_argument("--min-length", type=float, default=0.05,
                        help="MIN_SEG_LENGTH: shortest segment kept (m)")
    parser.add_argument("--max-p2p", type=float, default=1.0,
                        help="MAX_P2P_DIST: a range jump larger than this pre-splits the scan (m)")
    parser.add_argument("--adaptive-lambda", type=float, default=None, metavar="DEG",
                        help="switch on the range-adaptive breakpoint test of Borges & Aldon (2004) with "
                             "this grazing angle in degrees: about 10 for 1-degree beams, 30 for 4-degree "
                             "beams (larger values cut walls seen at grazing angles); off by default")
    parser.add_argument("--plot", type=Path, default=None, metavar="OUT.png",
                        help="also draw the scans and their segments into this PNG")


def run(args) -> dict:
    from hw2lib.cli import CommandError
    from hw2lib.lines import LineParamsError, extract_scan_lines, line_params
    from hw2lib.lines.scans import ScanFormatError, course_scan_paths, read_scan_csv

    paths = args.scans or course_scan_paths()
    if args.adaptive_lambda is not None and not 0 < args.adaptive_lambda < 90:
        raise CommandError(f"--adaptive-lambda is an angle in degrees in (0, 90), got {args.adaptive_lambda}")
    try:
        params = line_params({
            "LINE_POINT_DIST_THRESHOLD": args.threshold, "MIN_POINTS_PER_SEGMENT": args.min_points,
            "MIN_SEG_LENGTH": args.min_length, "MAX_P2P_DIST": args.max_p2p,
            "ADAPTIVE_LAMBDA": None if args.adaptive_lambda is None else math.radians(args.adaptive_lambda)})
    except LineParamsError as err:
        raise CommandError(str(err)) from None
    results, extracted = [], []
    for path in paths:
        if not Path(path).exists():
            raise CommandError(f"{path}: no such scan file")
        try:
            scan = read_scan_csv(path)
        except ScanFormatError as err:
            raise CommandError(str(err)) from None
        if not extracted:  # warm-up, so "seconds" is the steady-state cost, not numpy's first calls
            extract_scan_lines(scan, params)
        lines = extract_scan_lines(scan, params)
        extracted.append(lines)
        results.append({
            "file": str(path), "n_points": len(scan), "n_invalid": lines.n_invalid, "n_lines": lines.n_lines,
            "segments": [[round(float(v), 5) for v in seg] for seg in lines.segend],
            "alpha": [round(float(a), 6) for a in lines.alpha], "r": [round(float(r), 5) for r in lines.r],
            "seconds": round(lines.seconds, 6)})
    result = {"scans": results}
    if args.plot:
        from hw2lib.lines.plots import plot_scan_lines

        plot_scan_lines(extracted, params, out=args.plot)
        result["plot"] = str(args.plot)
    return result


def describe(result) -> str:
    lines = []
    for scan in result["scans"]:
        lines.append(f"{scan['file']}: {scan['n_points']} points ({scan['n_invalid']} invalid), "
                     f"{scan['n_lines']} lines in {scan['seconds'] * 1e3:.2f} ms")
        for seg in scan["segments"]:
            lines.append("    ({:.3f}, {:.3f}) -> ({:.3f}, {:.3f})".format(*seg))
    if "plot" in result:
        lines.append(f"plot written to {result['plot']}")
    return "\n".join(lines)
