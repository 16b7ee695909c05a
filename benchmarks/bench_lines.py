"""Line extraction speed: microseconds per scan against a plain numpy split-and-merge, 90 to 36000 beams.

    python benchmarks/bench_lines.py [--repeat 5]

The reference is a plain port of the handout's loop (its own recursion over array slices, every run
split whole); ours is ExtractLines, which calls the student file's four functions and first cuts runs
longer than LONG_RUN points at their corners. Both run the same split, merge and filter rules (the
default's gap test; not its noise-adaptive threshold or gap cut, switched off in both here). Figures
are medians of `--repeat` runs, printed side by side with their ratio, and the growth of our cost
with n as a log-log slope (n log n gives about 1.1 per decade at these sizes).
"""

import argparse
import time

import numpy as np

from hw2lib.lines.extract import ExtractLines, find_breakpoints, segment_endpoints
from hw2lib.lines.params import line_params
from hw2lib.lines.scans import simulate_scan
from hw2lib.lines.split_merge import FindSplit, FitLine


def reference_extract(theta, rho, params):
    """A plain numpy split-and-merge: FitLine / FindSplit on array slices at every step."""
    params = line_params(params)
    m = params["MIN_POINTS_PER_SEGMENT"]

    def split(i, j):
        if j - i < 2:  # a one-point piece (FindSplit cuts a far end point off): dropped by the filter below
            return [(i, j, 0.0, 0.0)]
        alpha, r = FitLine(theta[i:j], rho[i:j])
        k = FindSplit(theta[i:j], rho[i:j], alpha, r, params) if j - i >= m else -1
        return [(i, j, alpha, r)] if k < 0 else split(i, i + k) + split(i + k, j)

    bounds = np.concatenate([[0], find_breakpoints(theta, rho, params), [len(rho)]])
    segments = []
    for start, end in zip(bounds[:-1], bounds[1:], strict=True):
        if end - start < m:
            continue
        run = split(int(start), int(end))
        merged = [run[0]]
        for nxt in run[1:]:
            i, j = merged[-1][0], nxt[1]
            alpha, r = FitLine(theta[i:j], rho[i:j])
            if FindSplit(theta[i:j], rho[i:j], alpha, r, params) < 0:
                merged[-1] = (i, j, alpha, r)
            else:
                merged.append(nxt)
        segments += merged
    seg = np.array(segments)
    alpha, r, idx = seg[:, 2], seg[:, 3], seg[:, :2].astype(int)
    segend = segment_endpoints(rho * np.cos(theta), rho * np.sin(theta), alpha, r, idx)
    length = np.hypot(segend[:, 2] - segend[:, 0], segend[:, 3] - segend[:, 1])
    keep = (length >= params["MIN_SEG_LENGTH"]) & (idx[:, 1] - idx[:, 0] >= m)
    return alpha[keep], r[keep], segend[keep], idx[keep]


def median_seconds(func, repeat):
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        func()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    params = line_params({"NOISE_K": None, "MAX_GAP_DIST": None})  # what the reference implements
    print(f"{'beams':>7} {'ours [us]':>11} {'plain numpy [us]':>17} {'speed-up':>9} {'lines':>6} {'same lines':>11}"
          f" {'slope':>6}")
    previous = None
    for n in (90, 180, 360, 3600, 36000):
        scan = simulate_scan(4, 9, n, seed=0)
        repeat = args.repeat * (20 if n <= 360 else 1)
        ours_s = median_seconds(lambda s=scan: ExtractLines(s.theta, s.rho, params), repeat)
        ref_s = median_seconds(lambda s=scan: reference_extract(s.theta, s.rho, params), max(args.repeat, 3))
        ours = ExtractLines(scan.theta, scan.rho, params)
        ref = reference_extract(scan.theta, scan.rho, params)
        same = np.array_equal(ours[3], ref[3]) and np.allclose(ours[2], ref[2])
        slope = "" if previous is None else f"{np.log(ours_s / previous[1]) / np.log(n / previous[0]):.2f}"
        print(f"{n:>7} {ours_s * 1e6:>11.0f} {ref_s * 1e6:>17.0f} {ref_s / ours_s:>8.1f}x {len(ours[0]):>6}"
              f" {str(same):>11} {slope:>6}")
        previous = (n, ours_s)
        if n == 360:
            target_360 = ours_s
    verdict = "met" if target_360 < 1e-3 else "MISSED (a loaded machine inflates this; rerun when idle)"
    print(f"\ntarget under 1000 us for a 360-beam scan: {target_360 * 1e6:.0f} us, {verdict}")
    print("growth: the slope per size step should stay near 1 (n log n), never well above it")


if __name__ == "__main__":
    main()
