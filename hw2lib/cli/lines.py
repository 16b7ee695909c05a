"""`hw2 lines [SCAN.csv ... | --carmen LOG | --bag DIR --topic /scan]`: split-and-merge line extraction
on range scans (Problem 2).

Course CSV scans are judged against the known room (on boundary, coverage, bridging); real scans
(CARMEN logs, ROS 2 bags) against their own returns (share of returns within 5 cm of a segment,
segments with a stretch farther than 15 cm from every return).
"""

import math
from pathlib import Path

WARM_UP_MAX_BEAMS = 20_000
# The quality figures ray-cast every beam through the room (17 s at 1e6 beams): above this many beams a
# scan's lines are extracted (n log n) but not judged.
QUALITY_MAX_BEAMS = 50_000
HELP = "extract line segments from range scans by split-and-merge (Problem 2)"


def add_arguments(parser):
    parser.add_argument("scans", nargs="*", type=Path,
                        help="scan CSV files in the course format (default: the three scans in hw2lib/data/scans/)")
    source = parser.add_mutually_exclusive_group()
    source.add_argument("--carmen", type=Path, default=None, metavar="LOG",
                        help="a CARMEN log (.log or .log.gz): its FLASER scans, no-returns dropped")
    source.add_argument("--bag", type=Path, default=None, metavar="DIR",
                        help="a ROS 2 bag (what `hw2 sim --bag` writes): its sensor_msgs/LaserScan messages")
    parser.add_argument("--topic", default="/scan", help="the LaserScan topic of --bag")
    parser.add_argument("--every", type=int, default=1, metavar="N",
                        help="with --carmen or --bag: every N-th scan only")
    parser.add_argument("--threshold", type=float, default=0.02,
                        help="LINE_POINT_DIST_THRESHOLD: largest point-to-line distance in a line (m)")
    parser.add_argument("--min-points", type=int, default=4,
                        help="MIN_POINTS_PER_SEGMENT: fewest points a segment may have")
    parser.add_argument("--min-length", type=float, default=0.05,
                        help="MIN_SEG_LENGTH: shortest segment kept (m)")
    parser.add_argument("--max-p2p", type=float, default=1.0,
                        help="MAX_P2P_DIST: a range jump larger than this pre-splits the scan (m)")
    parser.add_argument("--gap-beams", type=float, default=2.0, metavar="B",
                        help="MAX_GAP_BEAMS of the gap test: no segment spans two consecutive returns farther "
                             "apart than B beam spacings at their range and 2.5x their neighbours' spacing "
                             "(doorways, runs of invalid beams); 0 switches it off (the handout's algorithm)")
    parser.add_argument("--max-gap", type=float, default=0.3, metavar="M",
                        help="MAX_GAP_DIST: cut every segment where two consecutive returns are more than M "
                             "metres apart (for beams 1 degree apart or closer; sparser scans scale M with "
                             "their beam spacing), so along its line no segment is farther than M/2 from a "
                             "return; 0 switches it off")
    parser.add_argument("--noise-k", type=float, default=5.0, metavar="K",
                        help="NOISE_K: the split threshold is max(--threshold, K x the range noise estimated "
                             "from the scan itself); 0 switches it off (the handout's fixed threshold)")
    parser.add_argument("--adaptive-lambda", type=float, default=None, metavar="DEG",
                        help="switch on the range-adaptive breakpoint test of Borges & Aldon (2004) with "
                             "this grazing angle in degrees: about 10 for 1-degree beams, 30 for 4-degree "
                             "beams (larger values cut walls seen at grazing angles); off by default")
    parser.add_argument("--plot", type=Path, default=None, metavar="OUT.png",
                        help="also draw the scans (at most the first three) and their segments into this PNG")


def _params(args):
    from hw2lib.cli import CommandError
    from hw2lib.lines import LineParamsError, line_params

    if args.adaptive_lambda is not None and not 0 < args.adaptive_lambda < 90:
        raise CommandError(f"--adaptive-lambda is an angle in degrees in (0, 90), got {args.adaptive_lambda}")
    for flag, value in (("--gap-beams", args.gap_beams), ("--max-gap", args.max_gap), ("--noise-k", args.noise_k)):
        if not value >= 0:  # 0 switches the feature off; a negative value is a mistake, not "off"
            raise CommandError(f"{flag} must be >= 0 (0 switches it off), got {value}")
    try:
        return line_params({
            "LINE_POINT_DIST_THRESHOLD": args.threshold, "MIN_POINTS_PER_SEGMENT": args.min_points,
            "MIN_SEG_LENGTH": args.min_length, "MAX_P2P_DIST": args.max_p2p,
            "MAX_GAP_BEAMS": args.gap_beams if args.gap_beams > 0 else None,
            "MAX_GAP_DIST": args.max_gap if args.max_gap > 0 else None,
            "NOISE_K": args.noise_k if args.noise_k > 0 else None,
            "ADAPTIVE_LAMBDA": None if args.adaptive_lambda is None else math.radians(args.adaptive_lambda)})
    except LineParamsError as err:
        raise CommandError(str(err)) from None


def _load(args):
    """(scans, real): the scans to extract, and whether they are real (judged against their returns)."""
    from hw2lib.cli import CommandError
    from hw2lib.lines.scans import (
        ScanFormatError,
        course_scan_paths,
        read_carmen_log,
        read_laserscan_bag,
        read_scan_csv,
    )

    if args.every < 1:
        raise CommandError(f"--every {args.every}: expected a positive number of scans")
    try:
        if args.carmen is not None:
            return read_carmen_log(args.carmen, every=args.every), True
        if args.bag is not None:
            return read_laserscan_bag(args.bag, args.topic, every=args.every), True
        scans = []
        for path in args.scans or course_scan_paths():
            if not Path(path).exists():
                raise CommandError(f"{path}: no such scan file")
            scans.append(read_scan_csv(path))
        return scans, False
    except ScanFormatError as err:
        raise CommandError(str(err)) from None


def run(args) -> dict:
    from hw2lib import safe_io
    from hw2lib.lines import extract_scan_lines
    from hw2lib.lines.quality import assess_lines, scan_returns_quality, summarise_returns_quality

    if args.plot is not None:  # before the work, so a bad name does not throw the results away
        safe_io.check_output_path(args.plot, "--plot", safe_io.FIGURE_SUFFIXES)
    params = _params(args)
    scans, real = _load(args)
    if len(scans[0]) <= WARM_UP_MAX_BEAMS:  # warm-up, so "seconds" is the steady-state cost, not numpy's
        extract_scan_lines(scans[0], params)  # first calls (negligible on big scans, where it doubled the time)
    results, extracted, qualities = [], [], []
    for scan in scans:
        lines = extract_scan_lines(scan, params)
        if len(scan) > QUALITY_MAX_BEAMS:
            q = None
        elif real:
            q = scan_returns_quality(lines)
        else:
            q = assess_lines(lines.segend, lines.x_r, lines.y_r, lines.theta)
        extracted.append(lines)
        qualities.append(q)
        results.append({
            "file": scan.source, "n_points": len(scan), "n_invalid": lines.n_invalid, "n_lines": lines.n_lines,
            "quality": None if q is None else q.as_dict(),
            "segments": [[round(float(v), 5) for v in seg] for seg in lines.segend],
            "alpha": [round(float(a), 6) for a in lines.alpha], "r": [round(float(r), 5) for r in lines.r],
            "seconds": round(lines.seconds, 6)})
    result = {"scans": results, "real": real}
    if real:
        result["summary"] = {k: round(v, 4) if isinstance(v, float) else v
                             for k, v in summarise_returns_quality([q for q in qualities if q]).items()}
    if args.plot:
        from hw2lib.lines.plots import plot_real_scan_lines, plot_scan_lines

        plot = plot_real_scan_lines if real else plot_scan_lines
        plot(extracted[:3], params, qualities[:3], out=args.plot.expanduser())
        result["plot"] = str(args.plot.expanduser())  # the name written, exactly
    return result


def describe(result) -> str:
    lines = []
    for scan in result["scans"]:
        q = scan["quality"]
        if q is None:
            judged = f"quality not assessed (more than {QUALITY_MAX_BEAMS} beams)"
        elif result["real"]:
            judged = (f"{q['returns_on_segments']:.0%} of returns on a segment, {q['n_unsupported']} unsupported "
                      "segments")
        else:
            judged = f"on boundary {q['on_boundary']:.0%}, coverage {q['coverage']:.1%}, bridging {q['n_bridging']}"
        lines.append(f"{scan['file']}: {scan['n_points']} points ({scan['n_invalid']} invalid), "
                     f"{scan['n_lines']} lines in {scan['seconds'] * 1e3:.2f} ms; {judged}")
        if not result["real"]:
            for seg in scan["segments"]:
                lines.append("    ({:.3f}, {:.3f}) -> ({:.3f}, {:.3f})".format(*seg))
    if result["real"]:
        s = result["summary"]
        lines.append(f"{s['n_scans']} scans: median {s['median_returns_on_segments']:.1%} of the valid returns within "
                     f"5 cm of a segment; {s['unsupported_segments']:.1%} of the segments have a stretch farther "
                     "than 15 cm from every return")
    if "plot" in result:
        lines.append(f"plot written to {result['plot']}")
    return "\n".join(lines)
