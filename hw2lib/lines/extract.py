"""Problem 2's pipeline around the handout's four functions (`split_merge`): ExtractLines and what it
adds to the handout's algorithm.

ExtractLines pre-splits a scan into runs (`find_breakpoints`: the handout's range jumps, the gap
test, the adaptive breakpoint), hands each run to the student's SplitLinesRecursive and
MergeColinearNeighbors (which call FitLine and FindSplit), filters, and cuts lines at gaps
(`cut_at_gaps`). With NOISE_K set it first raises the split threshold to the scan's own noise
(`adapted_params`). Two things keep it fast on dense scans while every fit still goes through the
student's functions: runs longer than LONG_RUN points are cut at their corners first
(`presplit_long_run`), and the recursion limit is raised for the duration of one run (`deep_recursion`).
"""

import contextlib
import math
import sys

import numpy as np

from hw2lib import validate
from hw2lib.angles import wrap_angle
from hw2lib.lines import split_merge
from hw2lib.lines.params import LineParams, line_params


def beam_steps(theta) -> tuple[np.ndarray, float]:
    """Angle steps |theta_{i+1} - theta_i| wrapped to [0, pi] (clockwise scans too) and the beam
    spacing: the 10th percentile of the non-zero steps (0 when every angle is the same), which
    scattered dropped beams (steps of 2 or 3 spacings) leave alone."""
    dphi = np.abs(wrap_angle(np.diff(theta)))
    nonzero = dphi[dphi > 1e-12]
    return dphi, float(np.percentile(nonzero, 10)) if nonzero.size else 0.0


def find_breakpoints(theta, rho, params=None) -> np.ndarray:
    """Indices i where a new run of points starts, before any line is fitted.

    A run breaks where the range jumps by more than MAX_P2P_DIST (the handout's pre-split); where
    two consecutive returns are farther apart than the gap test allows,
        g_i = |p_i+1 - p_i| > MAX_GAP_BEAMS max(rho_i, rho_i+1) dphi_beam   and   g_i > GAP_RATIO median(g_i-3..g_i+3)
    (dphi_beam = BEAM_SPACING, else estimated from theta; the returns are the valid ones, so a run of
    invalid beams between two returns is a gap, and a single one, doubling one gap, is not); and, with
    ADAPTIVE_LAMBDA set, where neighbours are farther apart than the adaptive distance of Borges &
    Aldon (2004), eq. (4): D_max = rho_{i-1} sin(dphi) / sin(lambda - dphi) + 3 sigma_r.
    """
    params = line_params(params)
    theta, rho = np.asarray(theta, dtype=float), np.asarray(rho, dtype=float)
    if len(rho) < 2:
        return np.zeros(0, dtype=int)
    dphi, step = beam_steps(theta)
    breaks = np.abs(np.diff(rho)) > params["MAX_P2P_DIST"]
    p = np.stack([rho * np.cos(theta), rho * np.sin(theta)], axis=1)
    gap = np.linalg.norm(np.diff(p, axis=0), axis=1)
    if params["MAX_GAP_BEAMS"] is not None:
        spacing = params["BEAM_SPACING"] or step
        hole = gap > params["MAX_GAP_BEAMS"] * np.maximum(rho[:-1], rho[1:]) * spacing
        if params["GAP_RATIO"] is not None and len(gap) >= 7:  # the gaps around it, itself included
            local = np.median(np.lib.stride_tricks.sliding_window_view(np.pad(gap, 3, mode="edge"), 7), axis=1)
            hole &= gap > params["GAP_RATIO"] * local
        breaks |= hole
    lam = params["ADAPTIVE_LAMBDA"]
    if lam is not None:
        d_max = rho[:-1] * np.sin(dphi) / np.sin(np.maximum(lam - dphi, 1e-9)) + 3 * params["RANGE_SIGMA"]
        breaks |= gap > d_max
    return np.flatnonzero(breaks) + 1


def range_noise(theta, rho, spacing: float | None = None, max_gap_beams: float = 3.0) -> float:
    """The scan's own range noise sigma_hat (m), for the noise-adaptive threshold (NOISE_K).

    Each return p_i is compared with the chord of its neighbours p_i-1, p_i+1: on a straight surface
    with independent perpendicular noise sigma its signed distance e_i to the chord has variance
    1.5 sigma^2. Only smooth triplets count (both gaps within max_gap_beams beam spacings at the range
    and within a factor 2 of each other), so corners, range jumps and clutter are mostly left out, and
    sigma_hat = 1.4826 MAD(e) / sqrt(1.5) (robust to the rest). Quantised ranges count as noise (5 cm
    steps alone give sigma_hat ~ 2.3 cm, between q / sqrt(12) and q / 2). 0 when fewer than 10 smooth triplets.
    """
    theta, rho = np.asarray(theta, dtype=float), np.asarray(rho, dtype=float)
    if len(rho) < 12:
        return 0.0
    x = rho * np.cos(theta)  # the returns in Cartesian coordinates
    y = rho * np.sin(theta)
    gap = np.hypot(np.diff(x), np.diff(y))
    step = spacing or beam_steps(theta)[1]
    g1, g2 = gap[:-1], gap[1:]
    smooth = (np.maximum(g1, g2) <= max_gap_beams * rho[1:-1] * step) & (np.maximum(g1, g2) <= 2 * np.minimum(g1, g2))
    tx, ty = x[2:] - x[:-2], y[2:] - y[:-2]
    e = ((x[1:-1] - x[:-2]) * ty - (y[1:-1] - y[:-2]) * tx) / np.maximum(np.hypot(tx, ty), 1e-12)
    e = e[smooth]
    if len(e) < 10:
        return 0.0
    return float(1.4826 * np.median(np.abs(e - np.median(e))) / np.sqrt(1.5))


def adapted_params(theta, rho, params=None) -> LineParams:
    """`params` with the noise-adaptive split threshold applied (NOISE_K; the handout's threshold is
    the floor): LINE_POINT_DIST_THRESHOLD = max(LINE_POINT_DIST_THRESHOLD, NOISE_K range_noise)."""
    params = line_params(params)
    if params["NOISE_K"] is None:
        return params
    sigma = range_noise(theta, rho, params["BEAM_SPACING"])
    adapted = LineParams(params)
    adapted["LINE_POINT_DIST_THRESHOLD"] = max(params["LINE_POINT_DIST_THRESHOLD"], params["NOISE_K"] * sigma)
    adapted["NOISE_K"] = None  # applied once
    return adapted


def segment_endpoints(x, y, alpha, r, pointIdx) -> np.ndarray:
    """Endpoints of each line: its first and last point projected orthogonally onto the line."""
    n = np.stack([np.cos(alpha), np.sin(alpha)], axis=1)
    ends = []
    for idx in (pointIdx[:, 0], pointIdx[:, 1] - 1):
        p = np.stack([x[idx], y[idx]], axis=1)
        ends.append(p - (np.sum(p * n, axis=1) - r)[:, None] * n)
    return np.hstack(ends)


def cut_at_gaps(theta, x, y, pointIdx, params) -> tuple[np.ndarray, np.ndarray]:
    """Cut lines where two consecutive returns are farther apart than the largest gap allowed.

    The gap allowed is MAX_GAP_DIST for beams 1 degree apart or closer and MAX_GAP_DIST dphi / 1 degree
    for sparser scans (dphi = BEAM_SPACING, else estimated from the angles). A line of points [i, j)
    becomes the pieces between its large gaps; pieces of a single return are dropped. Returns
    (owner, pieceIdx): the line each piece belongs to (it keeps that line's alpha, r) and [start, end).
    """
    lines = np.arange(len(pointIdx))
    if params["MAX_GAP_DIST"] is None or len(pointIdx) == 0:
        return lines, pointIdx
    spacing = params["BEAM_SPACING"] or beam_steps(theta)[1]
    cap = params["MAX_GAP_DIST"] * max(1.0, spacing / np.deg2rad(1.0))
    after_gap = np.flatnonzero(np.hypot(np.diff(x), np.diff(y)) > cap) + 1  # first return after a gap
    # the gaps inside each line [i, j): after_gap[lo:hi]
    lo, hi = np.searchsorted(after_gap, pointIdx[:, 0], "right"), np.searchsorted(after_gap, pointIdx[:, 1], "left")
    owner, pieces = [], []
    for line, (i, j), a, b in zip(lines, pointIdx, lo, hi, strict=True):
        if a == b and j - i >= 2:  # no gap: the line is one piece (most lines; a loop over the others only)
            owner.append([line])
            pieces.append([[i, j]])
            continue
        bounds = np.concatenate([[i], after_gap[a:b], [j]])
        keep = np.diff(bounds) >= 2  # a piece keeps its line's fit (on >= MIN_POINTS_PER_SEGMENT returns)
        pieces.append(np.stack([bounds[:-1], bounds[1:]], axis=1)[keep].tolist())
        owner.append([line] * int(keep.sum()))
    owner = [k for o in owner for k in o]
    return np.array(owner, dtype=int), np.array([p for ps in pieces for p in ps], dtype=int).reshape(-1, 2)


# Runs longer than this are first cut at their corners (`presplit_long_run`); shorter runs, the course
# scans' and the real CARMEN logs' among them (90-361 beams), go to SplitLinesRecursive whole, exactly
# as the handout does. On dense noise-free scans (36000 beams) the cut moves a few segment ends by a
# point or two and keeps every line and the coverage (tests/lines); it is what keeps the student's
# O(n)-per-call functions within about 2x of prefix-sum fits there.
LONG_RUN = 1000


def presplit_long_run(x, y, start: int, end: int, params) -> list[tuple[int, int]]:
    """The run of points (x, y)[start:end] cut at its corners until no piece longer than LONG_RUN
    points has one: a piece is cut at the point farthest from the chord through its end points when
    that point is farther than LINE_POINT_DIST_THRESHOLD (Douglas & Peucker 1973), and kept whole
    when none is (a straight wall, one fit). O(n log n).

    Why: FindSplit splits at the farthest point among those that leave MIN_POINTS_PER_SEGMENT on both
    sides. A long run that starts with the far end of another wall has its farthest points there, so
    every split peels MIN_POINTS_PER_SEGMENT points off the end and the merge glues them back: O(n^2)
    (minutes on 1e6 noise-free beams). Cut at the corners first, no piece is long enough for that."""
    todo, pieces = [(start, end)], []
    while todo:
        i, j = todo.pop()
        if j - i <= LONG_RUN:
            pieces.append((i, j))
            continue
        px, py = x[i:j], y[i:j]
        dx, dy = px[-1] - px[0], py[-1] - py[0]
        d = np.abs((px - px[0]) * dy - (py - py[0]) * dx) / max(math.hypot(dx, dy), 1e-300)
        m = params["MIN_POINTS_PER_SEGMENT"]
        k = int(d[m:-m].argmax()) + m
        if d[k] <= params["LINE_POINT_DIST_THRESHOLD"]:
            pieces.append((i, j))
            continue
        todo += [(i + k, j), (i, i + k)]
    return pieces


@contextlib.contextmanager
def deep_recursion(n: int):
    """Let the student's SplitLinesRecursive recurse as deep as a run of n points needs: each split
    peels at least one point off, so at most n nested calls. Python's recursion limit is raised by
    that for the duration (since Python 3.11 nested Python calls do not use the C stack) and restored
    after it."""
    old = sys.getrecursionlimit()
    sys.setrecursionlimit(old + 2 * int(n))  # 2: room for a wrapper around each call
    try:
        yield
    finally:
        sys.setrecursionlimit(old)


def split_run(theta, rho, start: int, end: int, params) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The student's SplitLinesRecursive on the points [start, end), with the recursion it needs
    (`deep_recursion`): alpha (L,), r (L,) float arrays and pointIdx (L, 2) int."""
    with deep_recursion(end - start):
        alpha, r, pointIdx = split_merge.SplitLinesRecursive(theta, rho, start, end, params)
    return (np.asarray(alpha, dtype=float).ravel(), np.asarray(r, dtype=float).ravel(),
            np.asarray(pointIdx, dtype=int).reshape(-1, 2))


def merge_run(theta, rho, alpha, r, pointIdx, params) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The student's MergeColinearNeighbors on one run's lines, as arrays (a single line is left alone)."""
    if len(alpha) > 1:
        alpha, r, pointIdx = split_merge.MergeColinearNeighbors(theta, rho, alpha, r, pointIdx, params)
    return (np.asarray(alpha, dtype=float).ravel(), np.asarray(r, dtype=float).ravel(),
            np.asarray(pointIdx, dtype=int).reshape(-1, 2))


def ExtractLines(theta, rho, params=None):
    """Split-and-merge line extraction from valid range returns (theta, rho), robot-centred.

    0. With NOISE_K set, raise the split threshold to NOISE_K times the scan's own range noise
       (adapted_params; the handout's LINE_POINT_DIST_THRESHOLD is the floor).
    1. Pre-split the scan at breakpoints (find_breakpoints: range jumps > MAX_P2P_DIST, ...).
    2. SplitLinesRecursive on every run (runs longer than LONG_RUN points first cut at their corners,
       `presplit_long_run`; `split_run`), then MergeColinearNeighbors within the run.
    3. Drop lines with fewer than MIN_POINTS_PER_SEGMENT points; with MAX_GAP_DIST set, cut the others
       where consecutive returns are too far apart (cut_at_gaps); drop segments shorter than MIN_SEG_LENGTH.

    Returns alpha (L,), r (L,), segend (L, 4) rows x1, y1, x2, y2 and pointIdx (L, 2) rows [start, end).
    """
    params = line_params(params)
    # Input checks: valid returns only, as the handout's ExtractLines.
    theta, rho = validate.arrays("ExtractLines", finite=False, theta=theta, rho=rho)
    validate.array("ExtractLines", "theta", theta)
    if not np.all(np.isfinite(rho) & (rho > 0)):
        raise validate.InputError("ExtractLines takes valid returns only (finite, > 0); drop the others first "
                                  "(extract_scan_lines does)")
    params = adapted_params(theta, rho, params)
    x = rho * np.cos(theta)  # the returns in Cartesian coordinates
    y = rho * np.sin(theta)
    bounds = np.concatenate([[0], find_breakpoints(theta, rho, params), [len(rho)]])
    runs = []
    for start, end in zip(bounds[:-1], bounds[1:], strict=True):
        if end - start < params["MIN_POINTS_PER_SEGMENT"]:
            continue
        pieces = [split_run(theta, rho, i, j, params) for i, j in presplit_long_run(x, y, int(start), int(end), params)]
        run = pieces[0] if len(pieces) == 1 else [np.concatenate([p[k] for p in pieces]) for k in range(3)]
        runs.append(merge_run(theta, rho, *run, params))
    alpha = np.concatenate([np.zeros(0)] + [a for a, _, _ in runs])
    r = np.concatenate([np.zeros(0)] + [d for _, d, _ in runs])
    pointIdx = np.concatenate([np.zeros((0, 2), dtype=int)] + [idx for _, _, idx in runs]).astype(int)
    enough = pointIdx[:, 1] - pointIdx[:, 0] >= params["MIN_POINTS_PER_SEGMENT"]
    owner, pointIdx = cut_at_gaps(theta, x, y, pointIdx[enough], params)
    alpha, r = alpha[enough][owner], r[enough][owner]
    segend = segment_endpoints(x, y, alpha, r, pointIdx)
    keep = np.hypot(segend[:, 2] - segend[:, 0], segend[:, 3] - segend[:, 1]) >= params["MIN_SEG_LENGTH"]
    return alpha[keep], r[keep], segend[keep], pointIdx[keep]
