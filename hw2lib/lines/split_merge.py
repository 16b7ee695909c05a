"""Problem 2's student file (the original's ExtractLines.py): line extraction from a 2-D range scan
by split-and-merge.

A line is x cos(alpha) + y sin(alpha) = r with r >= 0 and alpha in (-pi, pi]. The steps keep the
handout's names: FitLine (eq. 3), FindSplit, SplitLinesRecursive, MergeColinearNeighbors and
ExtractLines. Points are in the robot-centred frame; `hw2lib.lines.pipeline.extract_scan_lines`
runs the whole pipeline on a `Scan` and returns segments in the room frame.

The student writes FitLine, FindSplit, SplitLinesRecursive and MergeColinearNeighbors (part (i));
ExtractLines, the breakpoints and the parameters are given, and every figure, check and command of
Problem 2 runs through these four functions.

Speed: the handout's double sums factor into products of single sums (see FitLine), so a fit needs
only five sums. ExtractLines keeps prefix sums of them (`PointSums`) and hands each function the
sums and the Cartesian points of its run through optional arguments, which makes every fit O(1);
only FindSplit touches the points, once per candidate segment. A solution that ignores those
arguments gives the same lines, only slower.
"""

import functools
import math
import sys
from collections.abc import Mapping

import numpy as np

from hw2lib import validate
from hw2lib.angles import wrap_angle

DEFAULT_PARAMS = {
    "LINE_POINT_DIST_THRESHOLD": 0.02,  # m: a point farther than this from the fitted line splits it
    "MIN_POINTS_PER_SEGMENT": 4,        # fewest points a segment may have
    "MIN_SEG_LENGTH": 0.05,             # m: shorter segments are dropped
    "MAX_P2P_DIST": 1.0,                # m: a range jump larger than this pre-splits the scan
    # Optional range-adaptive breakpoint test (Borges & Aldon 2004): break between neighbours whose
    # distance exceeds rho sin(dphi) / sin(lambda - dphi) + 3 sigma. None switches it off.
    "ADAPTIVE_LAMBDA": None,            # rad, e.g. np.deg2rad(10): smallest incidence angle kept
    "RANGE_SIGMA": 0.005,               # m: range noise for the adaptive test
    # Gap test (beyond the handout; find_breakpoints): no line spans two consecutive returns farther
    # apart than MAX_GAP_BEAMS beam spacings at their range and GAP_RATIO times the median gap of
    # their neighbours: a doorway, an occlusion gap or a run of invalid beams ends a segment; a
    # scattered invalid beam, a sparse scan (the course's 90 beams) or a wall seen at a grazing angle
    # (whose returns thin out smoothly) does not. MAX_GAP_BEAMS None switches it off.
    "MAX_GAP_BEAMS": 2.0,
    "GAP_RATIO": 2.5,                   # None: the beam-spacing bound alone
    "BEAM_SPACING": None,               # rad between neighbouring beams; None: from the angles
    # Largest gap a segment may span (beyond the handout; cut_at_gaps), in metres for beams 1 degree
    # apart or closer; sparser scans scale it with their beam spacing (MAX_GAP_DIST dphi / 1 degree:
    # the course's 2-degree scan 0.6 m, its 4-degree scan 1.2 m), so a wall a sparse scan sees head-on
    # is not cut. Every line found is cut where two consecutive returns of it are farther apart, and
    # the pieces with at least 2 returns are kept (with their line's fit, so a piece may have fewer
    # returns than MIN_POINTS_PER_SEGMENT): along its line no segment is farther than MAX_GAP_DIST / 2
    # = 15 cm from a return (returns off the line add their distance). None switches it off.
    "MAX_GAP_DIST": 0.3,
    # Noise-adaptive split threshold (beyond the handout; ExtractLines): the threshold used is
    # max(LINE_POINT_DIST_THRESHOLD, NOISE_K sigma_hat), sigma_hat the range noise estimated from the
    # scan itself (`range_noise`), so a real scan with 1-3 cm noise or 5 cm range steps is not cut into
    # pieces too short to keep; the handout's threshold stays the floor. 5 sigma: Gaussian noise puts
    # a point that far from its line with p ~ 6e-7, so a 1000-return wall is split by noise alone with
    # p < 1e-3 (at 3 sigma, 93%). None switches it off.
    "NOISE_K": 5.0,
}


# The original handout's algorithm: the defaults without the gap test and the adaptive threshold.
HANDOUT_PARAMS = {**DEFAULT_PARAMS, "MAX_GAP_BEAMS": None, "MAX_GAP_DIST": None, "NOISE_K": None}


class LineParamsError(validate.InputError):
    """Unknown or out-of-range line extraction parameter."""


class LineParams(dict):
    """Parameters already checked by `line_params` (so the functions below check them once)."""


def line_params(params: Mapping | None = None) -> LineParams:
    """The defaults of DEFAULT_PARAMS updated by `params`; unknown keys and bad values are errors."""
    if isinstance(params, LineParams):
        return params
    merged = LineParams(DEFAULT_PARAMS)
    for key, value in (params or {}).items():
        if key not in DEFAULT_PARAMS:
            raise LineParamsError(f"unknown line extraction parameter {key!r}; known: "
                                  f"{', '.join(DEFAULT_PARAMS)}")
        merged[key] = value
    for key in ("LINE_POINT_DIST_THRESHOLD", "MIN_SEG_LENGTH", "MAX_P2P_DIST", "RANGE_SIGMA"):
        if not merged[key] >= 0:
            raise LineParamsError(f"{key} must be >= 0, got {merged[key]}")
    for key in ("MAX_GAP_BEAMS", "BEAM_SPACING", "GAP_RATIO", "MAX_GAP_DIST", "NOISE_K"):
        if merged[key] is not None and not merged[key] > 0:
            raise LineParamsError(f"{key} must be > 0 or None, got {merged[key]}")
    if int(merged["MIN_POINTS_PER_SEGMENT"]) < 2:
        raise LineParamsError(f"MIN_POINTS_PER_SEGMENT must be >= 2, got {merged['MIN_POINTS_PER_SEGMENT']}")
    merged["MIN_POINTS_PER_SEGMENT"] = int(merged["MIN_POINTS_PER_SEGMENT"])
    lam = merged["ADAPTIVE_LAMBDA"]
    if lam is not None and not 0 < lam < np.pi / 2:
        raise LineParamsError(f"ADAPTIVE_LAMBDA must be in (0, pi/2) rad or None, got {lam}")
    return merged


class PointSums:
    """Prefix sums of x, y, x^2 - y^2 and 2xy over a scan's points (x, y) = rho (cos theta, sin theta).

    `run(i, j)` gives the five sums of FitLine's eq. (3) for the points [i, j) in O(1); `xy(i, j)` their
    Cartesian coordinates (views, no copy) for FindSplit's distances.
    """

    def __init__(self, theta, rho):
        theta, rho = np.asarray(theta, dtype=float), np.asarray(rho, dtype=float)
        self.x = rho * np.cos(theta)
        self.y = rho * np.sin(theta)
        terms = np.stack([self.x, self.y, self.x**2 - self.y**2, 2 * self.x * self.y], axis=1)
        self.prefix = np.concatenate([np.zeros((1, 4)), np.cumsum(terms, axis=0)])

    def run(self, i: int, j: int) -> tuple:
        """(n, sum x, sum y, sum (x^2 - y^2), sum 2xy) of the points [i, j)."""
        s = (self.prefix[j] - self.prefix[i]).tolist()  # (not .tolist() of the whole table: 2 s at 1e6 points)
        return j - i, s[0], s[1], s[2], s[3]

    def xy(self, i: int, j: int) -> tuple:
        return self.x[i:j], self.y[i:j]


def FitLine(theta, rho, sums=None):
    """Least-squares polar line through the points (theta_i, rho_i), eq. (3) of the handout:

        alpha = 1/2 atan2( sum_i rho_i^2 sin 2theta_i - 2/n sum_i sum_j rho_i rho_j cos theta_i sin theta_j,
                           sum_i rho_i^2 cos 2theta_i - 1/n sum_i sum_j rho_i rho_j cos(theta_i + theta_j) )
                + pi/2,
        r = 1/n sum_i rho_i cos(theta_i - alpha).

    With x = rho cos(theta), y = rho sin(theta): rho^2 sin 2theta = 2xy, rho^2 cos 2theta = x^2 - y^2,
    and the double sums factor, sum_ij x_i y_j = X Y and sum_ij rho_i rho_j cos(theta_i + theta_j)
    = X^2 - Y^2 with X = sum x, Y = sum y: five single sums, O(n). `sums`, optional, are those five
    sums (n, X, Y, sum x^2 - y^2, sum 2xy) already known (`PointSums.run`): the fit is then O(1).

    Returns (alpha, r) with r >= 0 and alpha in (-pi, pi].
    """
    if sums is None:  # input checks, kept in the student version (ExtractLines' inner calls are checked)
        theta, rho = validate.arrays("FitLine", min_count=2, theta=theta, rho=rho)
    ### BEGIN SOLUTION [P2 (i) FitLine] fit the polar line of eq. (3) to the points; return alpha in (-pi, pi], r >= 0
    if sums is None:
        theta, rho = np.asarray(theta, dtype=float), np.asarray(rho, dtype=float)
        x, y = rho * np.cos(theta), rho * np.sin(theta)
        sums = (len(rho), float(x.sum()), float(y.sum()), float((x * x - y * y).sum()), float((2 * x * y).sum()))
    n, sum_x, sum_y, sum_x2_minus_y2, sum_2xy = sums
    num = sum_2xy - 2.0 * sum_x * sum_y / n
    den = sum_x2_minus_y2 - (sum_x * sum_x - sum_y * sum_y) / n
    alpha = 0.5 * math.atan2(num, den) + math.pi / 2
    r = (sum_x * math.cos(alpha) + sum_y * math.sin(alpha)) / n
    if r < 0:
        alpha, r = alpha + math.pi, -r
    if alpha > math.pi:
        alpha -= 2 * math.pi
    return alpha, r
    ### END SOLUTION


def FindSplit(theta, rho, alpha, r, params=None, xy=None) -> int:
    """Where to split the points (theta_i, rho_i) fitted by (alpha, r), or -1 for no split.

    The distance of point i to the line is |rho_i cos(theta_i - alpha) - r| (= |x_i cos alpha +
    y_i sin alpha - r|; `xy`, optional, are the points' x, y already known). As in the handout, the
    split is at the farthest point among those that leave MIN_POINTS_PER_SEGMENT on each side, when
    it is farther than LINE_POINT_DIST_THRESHOLD; pieces are [0, split) and [split, n). Unlike the
    handout, a line with a point beyond the tolerance is never accepted: when only points near the
    ends are too far, the split is at the farthest point anyway and the short piece is dropped later
    by ExtractLines' MIN_POINTS filter.
    """
    if xy is None:  # input checks, kept in the student version (ExtractLines' inner calls are checked)
        theta, rho = validate.arrays("FindSplit", theta=theta, rho=rho)
        validate.array("FindSplit", "(alpha, r)", [alpha, r], shape=(2,))
    ### BEGIN SOLUTION [P2 (i) FindSplit] return the index of the farthest point beyond the threshold (-1 if none)
    params = line_params(params)
    if xy is None:
        dist = np.abs(np.asarray(rho, dtype=float) * np.cos(np.asarray(theta, dtype=float) - alpha) - r)
    else:
        dist = np.abs(xy[0] * math.cos(alpha) + xy[1] * math.sin(alpha) - r)
    tol = params["LINE_POINT_DIST_THRESHOLD"]
    m = params["MIN_POINTS_PER_SEGMENT"]
    n = len(dist)
    if n - 2 * m + 1 > 0:  # a split at k makes the pieces [0, k) and [k, n)
        k = int(dist[m:n - m + 1].argmax()) + m
        if dist[k] > tol:
            return k
    k = int(dist.argmax()) if n else 0
    if n < 2 or dist[k] <= tol:
        return -1
    return min(max(k, 1), n - 1)
    ### END SOLUTION


def deep_recursion(func):
    """Let a recursive splitter go as deep as its run is long, and give its caller arrays.

    Each split peels at least one point off, so a run of n points needs at most n nested calls: the
    outermost call raises Python's recursion limit to that for its duration (since Python 3.11 nested
    Python calls do not use the C stack), so a 36000-beam scan cannot hit RecursionError. Inner calls
    may return lists (cheap to join); the outermost call returns alpha (L,), r (L,) float arrays and
    pointIdx (L, 2) int."""
    active = [False]

    @functools.wraps(func)
    def wrapper(theta, rho, startIdx, endIdx, params=None, sums=None):
        if active[0]:
            return func(theta, rho, startIdx, endIdx, params, sums)
        old = sys.getrecursionlimit()
        sys.setrecursionlimit(max(old, 2 * int(endIdx - startIdx) + 1000))  # the wrapper doubles the frames
        active[0] = True
        try:
            alpha, r, pointIdx = func(theta, rho, startIdx, endIdx, params, sums)
        finally:
            active[0] = False
            sys.setrecursionlimit(old)
        return (np.asarray(alpha, dtype=float), np.asarray(r, dtype=float),
                np.asarray(pointIdx, dtype=int).reshape(-1, 2))

    return wrapper


@deep_recursion
def SplitLinesRecursive(theta, rho, startIdx, endIdx, params=None, sums=None):
    """Recursively split the points [startIdx, endIdx) until each piece fits one line: FitLine the run,
    FindSplit it, and if it splits at k, SplitLinesRecursive both pieces [startIdx, startIdx + k) and
    [startIdx + k, endIdx). Runs shorter than MIN_POINTS_PER_SEGMENT are not split. `sums`, optional,
    is the `PointSums` of the whole scan (for O(1) fits).

    Returns alpha (L,), r (L,) and pointIdx (L, 2) with each line's points [start, end), in order
    (arrays or lists: the outermost call hands its caller arrays, see `deep_recursion`).
    """
    if sums is None:  # input checks, kept in the student version (ExtractLines' inner calls are checked)
        theta, rho = validate.arrays("SplitLinesRecursive", theta=theta, rho=rho)
        if not 0 <= startIdx <= endIdx <= len(rho):
            raise validate.InputError(f"SplitLinesRecursive: need 0 <= startIdx <= endIdx <= {len(rho)}, got "
                                      f"{startIdx}, {endIdx}")
    ### BEGIN SOLUTION [P2 (i) SplitLinesRecursive] fit the run, find a split, and recurse on both pieces
    params = line_params(params)
    sums = PointSums(theta, rho) if sums is None else sums
    i, j = int(startIdx), int(endIdx)
    theta_run, rho_run = theta[i:j], rho[i:j]
    alpha, r = FitLine(theta_run, rho_run, sums.run(i, j))
    k = FindSplit(theta_run, rho_run, alpha, r, params, sums.xy(i, j)) \
        if j - i >= params["MIN_POINTS_PER_SEGMENT"] else -1
    if k < 0:
        return [alpha], [r], [(i, j)]
    alpha1, r1, idx1 = SplitLinesRecursive(theta, rho, i, i + k, params, sums)
    alpha2, r2, idx2 = SplitLinesRecursive(theta, rho, i + k, j, params, sums)
    return alpha1 + alpha2, r1 + r2, idx1 + idx2
    ### END SOLUTION


def MergeColinearNeighbors(theta, rho, alpha, r, pointIdx, params=None, sums=None):
    """Merge neighbouring lines whose union fits one line: FitLine the union of a line and the next,
    and keep the union when it is contiguous and FindSplit finds no split in it. `sums`, optional, is
    the `PointSums` of the whole scan.

    Returns alpha (L',), r (L',) and pointIdx (L', 2), L' <= L.
    """
    if sums is None:  # input checks, kept in the student version (ExtractLines' inner calls are checked)
        theta, rho = validate.arrays("MergeColinearNeighbors", theta=theta, rho=rho)
    ### BEGIN SOLUTION [P2 (i) MergeColinearNeighbors] merge neighbours while their union fits one line
    params = line_params(params)
    sums = PointSums(theta, rho) if sums is None else sums
    merged = []
    for (start, end), a, d in zip(np.asarray(pointIdx, dtype=int).tolist(), alpha, r, strict=True):
        if merged:
            i = merged[-1][0]
            a_union, d_union = FitLine(theta[i:end], rho[i:end], sums.run(i, end))
            if merged[-1][1] == start and FindSplit(theta[i:end], rho[i:end], a_union, d_union, params,
                                                    sums.xy(i, end)) < 0:
                merged[-1] = (i, end, a_union, d_union)
                continue
        merged.append((start, end, float(a), float(d)))
    seg = np.array(merged, dtype=float).reshape(-1, 4)
    return seg[:, 2], seg[:, 3], seg[:, :2].astype(int)
    ### END SOLUTION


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
    x, y = rho * np.cos(theta), rho * np.sin(theta)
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
    owner, pieces = [], []
    for line, (i, j) in zip(lines, pointIdx, strict=True):
        cuts = after_gap[(after_gap > i) & (after_gap < j)]
        bounds = np.concatenate([[i], cuts, [j]])
        keep = np.diff(bounds) >= 2  # a piece keeps its line's fit (on >= MIN_POINTS_PER_SEGMENT returns)
        pieces.append(np.stack([bounds[:-1], bounds[1:]], axis=1)[keep])
        owner.append(np.full(int(keep.sum()), line))
    return np.concatenate(owner).astype(int), np.concatenate(pieces).astype(int).reshape(-1, 2)


# Runs longer than this are first cut at their corners (`presplit_long_run`); shorter runs, the course
# scans' among them (90-360 beams; real 2-D lidars give up to a few thousand), go to
# SplitLinesRecursive whole, exactly as the handout does.
LONG_RUN = 5000


def presplit_long_run(sums: PointSums, start: int, end: int, params) -> list[tuple[int, int]]:
    """[start, end) cut into pieces of at most LONG_RUN points, at the point farthest from the chord
    through a piece's end points when it is farther than LINE_POINT_DIST_THRESHOLD (a corner;
    Douglas & Peucker 1973), else in the middle (a straight wall: MergeColinearNeighbors joins it
    again). O(n log n).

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
        x, y = sums.xy(i, j)
        dx, dy = x[-1] - x[0], y[-1] - y[0]
        d = np.abs((x - x[0]) * dy - (y - y[0]) * dx) / max(math.hypot(dx, dy), 1e-300)
        m = params["MIN_POINTS_PER_SEGMENT"]
        k = int(d[m:-m].argmax()) + m
        if d[k] <= params["LINE_POINT_DIST_THRESHOLD"]:
            k = (j - i) // 2
        todo += [(i + k, j), (i, i + k)]
    return pieces


def ExtractLines(theta, rho, params=None):
    """Split-and-merge line extraction from valid range returns (theta, rho), robot-centred.

    0. With NOISE_K set, raise the split threshold to NOISE_K times the scan's own range noise
       (adapted_params; the handout's LINE_POINT_DIST_THRESHOLD is the floor).
    1. Pre-split the scan at breakpoints (find_breakpoints: range jumps > MAX_P2P_DIST, ...).
    2. SplitLinesRecursive on every run (runs longer than LONG_RUN points first cut at their corners,
       `presplit_long_run`), then MergeColinearNeighbors within the run.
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
    sums = PointSums(theta, rho)
    bounds = np.concatenate([[0], find_breakpoints(theta, rho, params), [len(rho)]])
    runs = []
    for start, end in zip(bounds[:-1], bounds[1:], strict=True):
        if end - start < params["MIN_POINTS_PER_SEGMENT"]:
            continue
        pieces = [SplitLinesRecursive(theta, rho, i, j, params, sums)
                  for i, j in presplit_long_run(sums, int(start), int(end), params)]
        run = tuple(np.concatenate([p[k] for p in pieces]) for k in range(3))
        runs.append(MergeColinearNeighbors(theta, rho, *run, params, sums) if len(run[0]) > 1 else run)
    alpha = np.concatenate([np.zeros(0)] + [a for a, _, _ in runs])
    r = np.concatenate([np.zeros(0)] + [d for _, d, _ in runs])
    pointIdx = np.concatenate([np.zeros((0, 2), dtype=int)] + [idx for _, _, idx in runs]).astype(int)
    enough = pointIdx[:, 1] - pointIdx[:, 0] >= params["MIN_POINTS_PER_SEGMENT"]
    owner, pointIdx = cut_at_gaps(theta, sums.x, sums.y, pointIdx[enough], params)
    alpha, r = alpha[enough][owner], r[enough][owner]
    segend = segment_endpoints(sums.x, sums.y, alpha, r, pointIdx)
    keep = np.hypot(segend[:, 2] - segend[:, 0], segend[:, 3] - segend[:, 1]) >= params["MIN_SEG_LENGTH"]
    return alpha[keep], r[keep], segend[keep], pointIdx[keep]
