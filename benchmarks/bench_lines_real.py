"""Problem 2 on real lidar: the two quality figures per CARMEN log, the handout's algorithm against ours.

    python benchmarks/bench_lines_real.py [--per-log 25]

Reads the five logs of ../shared/data/lidar_real_dev (HW2_REAL_LIDAR), takes --per-log scans spread
over each log, and judges the segments against the scan's own valid returns:
    on: the share of the valid returns within 5 cm of a segment (median over the scans);
    unsupported: the share of segments with a stretch farther than 15 cm from every return.
Bars: on >= 75%, unsupported <= 5%, over all scans. Sets: the handout's algorithm; the
default (noise-adaptive threshold, gap test, segments cut at gaps over 0.3 m); the default without
that cut (MAX_GAP_DIST None). Also prints the course scans' figures against the true room with each
set. Not a test.
"""

import argparse

from hw2lib.lines import HANDOUT_PARAMS, extract_scan_lines, line_params
from hw2lib.lines.quality import assess_lines, scan_returns_quality, summarise_returns_quality
from hw2lib.lines.scans import course_scan_paths, read_carmen_log, read_scan_csv
from hw2lib.paths import REAL_LIDAR_DIR

SETS = {"handout": HANDOUT_PARAMS, "default": line_params(), "default, no cut": line_params({"MAX_GAP_DIST": None})}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--per-log", type=int, default=25, help="scans per log, spread over the log")
    args = parser.parse_args()
    logs = sorted(REAL_LIDAR_DIR.glob("*.log.gz"))
    if not logs:
        print(f"no CARMEN logs in {REAL_LIDAR_DIR} (set HW2_REAL_LIDAR); skipped")
        return 0
    print(f"{'log':<32}{'beams':>6}{'scans':>6}" + "".join(f"{name + ' on':>20}{'unsup.':>8}" for name in SETS))
    pooled = {name: [] for name in SETS}
    for path in logs:
        scans = read_carmen_log(path)
        scans = scans[:: max(1, len(scans) // args.per_log)][: args.per_log]
        row = f"{path.name:<32}{len(scans[0]):>6}{len(scans):>6}"
        for name, params in SETS.items():
            qs = [scan_returns_quality(extract_scan_lines(s, params)) for s in scans]
            pooled[name] += qs
            fig = summarise_returns_quality(qs)
            row += f"{fig['median_returns_on_segments']:>20.1%}{fig['unsupported_segments']:>8.1%}"
        print(row)
    row = f"{'all logs':<32}{'':>6}{len(pooled['handout']):>6}"
    for name in SETS:
        fig = summarise_returns_quality(pooled[name])
        row += f"{fig['median_returns_on_segments']:>20.1%}{fig['unsupported_segments']:>8.1%}"
    print(row + "   (bars: on >= 75%, unsupported <= 5%)")
    print("\ncourse scans against the true room (on boundary, coverage, bridging):")
    for path in course_scan_paths():
        scan = read_scan_csv(path)
        cells = []
        for name, params in SETS.items():
            L = extract_scan_lines(scan, params)
            q = assess_lines(L.segend, scan.x_r, scan.y_r, L.theta)
            cells.append(f"{name}: {q.on_boundary:.0%} / {q.coverage:.1%} / {q.n_bridging}")
        print(f"  {path.name:<24} " + "   ".join(cells))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
