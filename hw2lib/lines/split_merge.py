"""Problem 2's student file (the original's ExtractLines.py): line extraction from a 2-D range scan
by split-and-merge.

A line is x cos(alpha) + y sin(alpha) = r with r >= 0 and alpha in (-pi, pi]. The steps keep the
handout's names: FitLine (eq. 3), FindSplit, SplitLinesRecursive, MergeColinearNeighbors and
ExtractLines. Points are in the robot-centred frame; `hw2lib.lines.pipeline.extract_scan_lines`
runs the whole pipeline on a `Scan` and returns segments in the room frame.

Speed: the handout's double sums factor into products of single sums (see `line_from_sums`), so a
fit needs only five sums. ExtractLines keeps prefix sums of them, which makes every fit of a run of
points O(1); only FindSplit touches the points, once per candidate segment.
"""

import math
from collections.abc import Mapping

import numpy as np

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
}


class LineParamsError(ValueError):
    """Unknown or out-of-range line extraction parameter."""


def line_params(params: Mapping | None = None) -> dict:
    """The defaults of DEFAULT_PARAMS updated by `params`; unknown keys and bad values are errors."""
    merged = dict(DEFAULT_PARAMS)
    for key, value in (params or {}).items():
        if key not in DEFAULT_PARAMS:
            raise LineParamsError(f"unknown line extraction parameter {key!r}; known: "
                                  f"{', '.join(DEFAULT_PARAMS)}")
        merged[key] = value
    for key in ("LINE_POINT_DIST_THRESHOLD", "MIN_SEG_LENGTH", "MAX_P2P_DIST", "RANGE_SIGMA"):
        if not merged[key] >= 0:
            raise LineParamsError(f"{key} must be >= 0, got {merged[key]}")
    if int(merged["MIN_POINTS_PER_SEGMENT"]) < 2:
        raise LineParamsError(f"MIN_POINTS_PER_SEGMENT must be >= 2, got {merged['MIN_POINTS_PER_SEGMENT']}")
    merged["MIN_POINTS_PER_SEGMENT"] = int(merged["MIN_POINTS_PER_SEGMENT"])
    lam = merged["ADAPTIVE_LAMBDA"]
    if lam is not None and not 0 < lam < np.pi / 2:
        raise LineParamsError(f"ADAPTIVE_LAMBDA must be in (0, pi/2) rad or None, got {lam}")
    return merged


def line_from_sums(n, sum_x, sum_y, sum_x2_minus_y2, sum_2xy):
    """Polar line (alpha, r) of least squares from the five sums of the n points (x_i, y_i).

    The handout's eq. (3),

        alpha = 1/2 atan2( sum_i rho_i^2 sin 2theta_i - 2/n sum_i sum_j rho_i rho_j cos theta_i sin theta_j,
                           sum_i rho_i^2 cos 2theta_i - 1/n sum_i sum_j rho_i rho_j cos(theta_i + theta_j) )
                + pi/2,
        r = 1/n sum_i rho_i cos(theta_i - alpha),

    with x = rho cos(theta), y = rho sin(theta): rho^2 sin 2theta = 2xy, rho^2 cos 2theta = x^2 - y^2,
    and the double sums factor, sum_ij x_i y_j = X Y and sum_ij cos(theta_i + theta_j) rho_i rho_j
    = X^2 - Y^2, with X = sum x, Y = sum y. Scalars in, scalars out (math, not numpy: this runs
    once per candidate line). Returns r >= 0 and alpha in (-pi, pi].
    """
    num = sum_2xy - 2.0 * sum_x * sum_y / n
    den = sum_x2_minus_y2 - (sum_x * sum_x - sum_y * sum_y) / n
    alpha = 0.5 * math.atan2(num, den) + math.pi / 2
    r = (sum_x * math.cos(alpha) + sum_y * math.sin(alpha)) / n
    if r < 0:
        alpha, r = alpha + math.pi, -r
    if alpha > math.pi:
        alpha -= 2 * math.pi
    return alpha, r


def FitLine(theta, rho):
    """Least-squares polar line through the points (theta_i, rho_i), eq. (3) of the handout, in O(n).

    Returns (alpha, r) with r >= 0 and alpha in (-pi, pi].
    """
    theta, rho = np.asarray(theta, dtype=float), np.asarray(rho, dtype=float)
    x, y = rho * np.cos(theta), rho * np.sin(theta)
    return line_from_sums(len(rho), float(x.sum()), float(y.sum()), float((x * x - y * y).sum()),
                          float((2 * x * y).sum()))


def _split_index(dist: np.ndarray, params: Mapping) -> int:
    """Where to split points at distances `dist` from their line; -1 when all are within tolerance.

    As in the handout, the split is at the farthest point among those that leave
    MIN_POINTS_PER_SEGMENT on each side. Unlike the handout, a line with a point beyond the
    tolerance is never accepted: when only points near the ends are too far, the split is at the
    farthest point anyway and the short piece is dropped later by the MIN_POINTS filter.
    """
    tol = params["LINE_POINT_DIST_THRESHOLD"]
    m = params["MIN_POINTS_PER_SEGMENT"]
    n = len(dist)
    if n - 2 * m + 1 > 0:  # a split at k makes the pieces [0, k) and [k, n)
        k = int(dist[m:n - m + 1].argmax()) + m
        if dist[k] > tol:
            return k
    k = int(dist.argmax())
    if dist[k] <= tol or n < 2:
        return -1
    return min(max(k, 1), n - 1)


def FindSplit(theta, rho, alpha, r, params=None) -> int:
    """Where to split the points (theta_i, rho_i) fitted by (alpha, r), or -1 for no split.

    The distance of point i to the line is |rho_i cos(theta_i - alpha) - r|. The split is at the
    farthest point if it is farther than LINE_POINT_DIST_THRESHOLD, preferring splits that leave at
    least MIN_POINTS_PER_SEGMENT points on both sides; pieces are [0, split) and [split, n).
    """
    params = line_params(params)
    dist = np.abs(np.asarray(rho) * np.cos(np.asarray(theta) - alpha) - r)
    return _split_index(dist, params)


class _PointSums:
    """Prefix sums of the five line-fit sums over a run of points: any [i, j) is fitted in O(1)."""

    def __init__(self, theta, rho):
        self.x = rho * np.cos(theta)
        self.y = rho * np.sin(theta)
        terms = np.stack([self.x, self.y, self.x**2 - self.y**2, 2 * self.x * self.y], axis=1)
        self.prefix = np.concatenate([np.zeros((1, 4)), np.cumsum(terms, axis=0)]).tolist()

    def fit(self, i, j):
        a, b = self.prefix[i], self.prefix[j]
        return line_from_sums(j - i, b[0] - a[0], b[1] - a[1], b[2] - a[2], b[3] - a[3])

    def split(self, i, j, alpha, r, params) -> int:
        dist = np.abs(self.x[i:j] * np.cos(alpha) + self.y[i:j] * np.sin(alpha) - r)
        k = _split_index(dist, params)
        return -1 if k < 0 else i + k


def _split_lines(sums: _PointSums, startIdx, endIdx, params):
    """Split-and-merge's split step over [startIdx, endIdx); returns segments [start, end, alpha, r]."""
    segments, todo = [], [(startIdx, endIdx)]
    while todo:  # an explicit stack in place of recursion: deep splits cannot hit Python's limit
        i, j = todo.pop()
        alpha, r = sums.fit(i, j)
        k = sums.split(i, j, alpha, r, params) if j - i >= params["MIN_POINTS_PER_SEGMENT"] else -1
        if k < 0:
            segments.append((i, j, alpha, r))
        else:
            todo += [(k, j), (i, k)]
    segments.sort()
    return segments


def SplitLinesRecursive(theta, rho, startIdx, endIdx, params=None):
    """Recursively split the points [startIdx, endIdx) until each piece fits one line (FindSplit).

    Returns alpha (L,), r (L,) and pointIdx (L, 2) with each line's points [start, end).
    """
    params = line_params(params)
    sums = _PointSums(np.asarray(theta, dtype=float), np.asarray(rho, dtype=float))
    return _as_arrays(_split_lines(sums, startIdx, endIdx, params))


def _merge_neighbors(sums: _PointSums, segments, params):
    merged = [segments[0]]
    for nxt in segments[1:]:
        i = merged[-1][0]
        j = nxt[1]
        alpha, r = sums.fit(i, j)
        if merged[-1][1] == nxt[0] and sums.split(i, j, alpha, r, params) < 0:
            merged[-1] = (i, j, alpha, r)
        else:
            merged.append(nxt)
    return merged


def MergeColinearNeighbors(theta, rho, alpha, r, pointIdx, params=None):
    """Merge neighbouring lines whose union fits one line (FindSplit finds no split in it)."""
    params = line_params(params)
    sums = _PointSums(np.asarray(theta, dtype=float), np.asarray(rho, dtype=float))
    segments = [(int(a), int(b), float(al), float(rr)) for (a, b), al, rr in zip(pointIdx, alpha, r, strict=True)]
    return _as_arrays(_merge_neighbors(sums, segments, params) if segments else [])


def _as_arrays(segments):
    if not segments:
        return np.zeros(0), np.zeros(0), np.zeros((0, 2), dtype=int)
    seg = np.array(segments, dtype=float)
    return seg[:, 2], seg[:, 3], seg[:, :2].astype(int)


def beam_steps(theta) -> tuple[np.ndarray, float]:
    """Angle steps |theta_{i+1} - theta_i| wrapped to [0, pi] (clockwise scans too) and the beam
    spacing: their median over the non-zero steps (0 when every angle is the same)."""
    dphi = np.abs(wrap_angle(np.diff(theta)))
    nonzero = dphi[dphi > 1e-12]
    return dphi, float(np.median(nonzero)) if nonzero.size else 0.0


def find_breakpoints(theta, rho, params=None) -> np.ndarray:
    """Indices i where a new run of points starts, before any line is fitted.

    A run breaks where the range jumps by more than MAX_P2P_DIST, where the beam angle steps by more
    than 1.5 beam spacings (dropped returns or a partial scan), and, with ADAPTIVE_LAMBDA set, where
    neighbours are farther apart than the adaptive distance of Borges & Aldon (2004), eq. (4):
    D_max = rho_{i-1} sin(dphi) / sin(lambda - dphi) + 3 sigma_r.
    """
    params = line_params(params)
    theta, rho = np.asarray(theta, dtype=float), np.asarray(rho, dtype=float)
    if len(rho) < 2:
        return np.zeros(0, dtype=int)
    dphi, step = beam_steps(theta)
    breaks = (np.abs(np.diff(rho)) > params["MAX_P2P_DIST"]) | ((step > 0) & (dphi > 1.5 * step))
    lam = params["ADAPTIVE_LAMBDA"]
    if lam is not None:
        p = np.stack([rho * np.cos(theta), rho * np.sin(theta)], axis=1)
        gap = np.linalg.norm(np.diff(p, axis=0), axis=1)
        d_max = rho[:-1] * np.sin(dphi) / np.sin(np.maximum(lam - dphi, 1e-9)) + 3 * params["RANGE_SIGMA"]
        breaks |= gap > d_max
    return np.flatnonzero(breaks) + 1


def segment_endpoints(x, y, alpha, r, pointIdx) -> np.ndarray:
    """Endpoints of each line: its first and last point projected orthogonally onto the line."""
    n = np.stack([np.cos(alpha), np.sin(alpha)], axis=1)
    ends = []
    for idx in (pointIdx[:, 0], pointIdx[:, 1] - 1):
        p = np.stack([x[idx], y[idx]], axis=1)
        ends.append(p - (np.sum(p * n, axis=1) - r)[:, None] * n)
    return np.hstack(ends)


def ExtractLines(theta, rho, params=None):
    """Split-and-merge line extraction from valid range returns (theta, rho), robot-centred.

    1. Pre-split the scan at breakpoints (find_breakpoints: range jumps > MAX_P2P_DIST, ...).
    2. SplitLinesRecursive on every run, then MergeColinearNeighbors within the run.
    3. Drop lines shorter than MIN_SEG_LENGTH or with fewer than MIN_POINTS_PER_SEGMENT points.

    Returns alpha (L,), r (L,), segend (L, 4) rows x1, y1, x2, y2 and pointIdx (L, 2) rows [start, end).
    """
    params = line_params(params)
    theta, rho = np.asarray(theta, dtype=float), np.asarray(rho, dtype=float)
    if theta.shape != rho.shape or theta.ndim != 1:
        raise ValueError(f"theta and rho must be 1-D and of one length, got {theta.shape} and {rho.shape}")
    if not np.all(np.isfinite(rho) & (rho > 0)):
        raise ValueError("ExtractLines takes valid returns only (finite, > 0); drop the others first "
                         "(extract_scan_lines does)")
    sums = _PointSums(theta, rho)
    bounds = np.concatenate([[0], find_breakpoints(theta, rho, params), [len(rho)]])
    segments = []
    for start, end in zip(bounds[:-1], bounds[1:], strict=True):
        if end - start < params["MIN_POINTS_PER_SEGMENT"]:
            continue
        run = _split_lines(sums, int(start), int(end), params)
        segments += _merge_neighbors(sums, run, params) if len(run) > 1 else run
    alpha, r, pointIdx = _as_arrays(segments)
    segend = segment_endpoints(sums.x, sums.y, alpha, r, pointIdx)
    seglen = np.hypot(segend[:, 2] - segend[:, 0], segend[:, 3] - segend[:, 1])
    keep = (seglen >= params["MIN_SEG_LENGTH"]) & (pointIdx[:, 1] - pointIdx[:, 0] >= params["MIN_POINTS_PER_SEGMENT"])
    return alpha[keep], r[keep], segend[keep], pointIdx[keep]
