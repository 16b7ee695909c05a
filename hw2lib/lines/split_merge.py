"""Problem 2's student file (the original's ExtractLines.py): line extraction from a 2-D range scan
by split-and-merge.

A line is x cos(alpha) + y sin(alpha) = r with r >= 0 and alpha in (-pi, pi]. Points are given in
polar coordinates (theta_i, rho_i) in the robot-centred frame. The student writes the handout's four
functions (part (i)):

    FitLine(theta, rho)                                             the least-squares line, eq. (3)
    FindSplit(theta, rho, alpha, r, params)                         where a line splits, or -1
    SplitLinesRecursive(theta, rho, startIdx, endIdx, params)       split a run until each piece fits
    MergeColinearNeighbors(theta, rho, alpha, r, pointIdx, params)  merge neighbours that fit one line

`params` is a parameter dict (`hw2lib.lines.line_params`): LINE_POINT_DIST_THRESHOLD and
MIN_POINTS_PER_SEGMENT are the two these functions use. ExtractLines (`hw2lib.lines.extract`, given)
pre-splits a scan at its breakpoints, calls SplitLinesRecursive and MergeColinearNeighbors on every
run and filters the lines; every figure, check and command of Problem 2 runs through these four
functions.
"""

import numpy as np

from hw2lib import validate
from hw2lib.lines.params import line_params


def FitLine(theta, rho):
    """Least-squares polar line through the points (theta_i, rho_i), eq. (3) of the handout:

        alpha = 1/2 atan2( sum_i rho_i^2 sin 2theta_i - 2/n sum_i sum_j rho_i rho_j cos theta_i sin theta_j,
                           sum_i rho_i^2 cos 2theta_i - 1/n sum_i sum_j rho_i rho_j cos(theta_i + theta_j) )
                + pi/2,
        r = 1/n sum_i rho_i cos(theta_i - alpha).

    With x = rho cos(theta), y = rho sin(theta): rho^2 sin 2theta = 2xy, rho^2 cos 2theta = x^2 - y^2,
    and the double sums factor, sum_ij x_i y_j = X Y and sum_ij rho_i rho_j cos(theta_i + theta_j)
    = X^2 - Y^2 with X = sum x, Y = sum y: five single sums, O(n). (One point: eq. (3) gives a line
    through it.)

    Returns (alpha, r) with r >= 0 and alpha in (-pi, pi].
    """
    theta, rho = validate.arrays("FitLine", min_count=1, theta=theta, rho=rho)
    ### BEGIN SOLUTION [P2 (i) FitLine] fit the polar line of eq. (3) to the points; return alpha in (-pi, pi], r >= 0
    n = len(rho)
    x, y = rho * np.cos(theta), rho * np.sin(theta)
    X, Y = float(x.sum()), float(y.sum())
    num = float((2 * x * y).sum()) - 2.0 * X * Y / n
    den = float((x * x - y * y).sum()) - (X * X - Y * Y) / n
    alpha = 0.5 * np.arctan2(num, den) + np.pi / 2
    r = (X * np.cos(alpha) + Y * np.sin(alpha)) / n
    if r < 0:
        alpha, r = alpha + np.pi, -r
    if alpha > np.pi:
        alpha -= 2 * np.pi
    return float(alpha), float(r)
    ### END SOLUTION


def FindSplit(theta, rho, alpha, r, params) -> int:
    """Where to split the points (theta_i, rho_i) fitted by (alpha, r), or -1 for no split.

    The distance of point i to the line is |rho_i cos(theta_i - alpha) - r|. As in the handout, the
    split is at the farthest point among those that leave MIN_POINTS_PER_SEGMENT on each side, when
    it is farther than LINE_POINT_DIST_THRESHOLD; pieces are [0, split) and [split, n). Unlike the
    handout, a line with a point beyond the tolerance is never accepted: when only points near the
    ends are too far, the split is at the farthest point anyway (kept within [1, n - 1]) and the short
    piece is dropped later by ExtractLines' MIN_POINTS_PER_SEGMENT filter.
    """
    theta, rho = validate.arrays("FindSplit", theta=theta, rho=rho)
    alpha, r = validate.numbers("FindSplit", alpha=alpha, r=r)
    params = line_params(params)
    ### BEGIN SOLUTION [P2 (i) FindSplit] return the index of the farthest point beyond the threshold (-1 if none)
    dist = np.abs(rho * np.cos(theta - alpha) - r)
    threshold, m = params["LINE_POINT_DIST_THRESHOLD"], params["MIN_POINTS_PER_SEGMENT"]
    n = len(dist)
    if n - 2 * m + 1 > 0:  # a split at k makes the pieces [0, k) and [k, n)
        k = int(dist[m:n - m + 1].argmax()) + m
        if dist[k] > threshold:
            return k
    k = int(dist.argmax()) if n else 0
    if n < 2 or dist[k] <= threshold:
        return -1
    return min(max(k, 1), n - 1)
    ### END SOLUTION


def SplitLinesRecursive(theta, rho, startIdx, endIdx, params):
    """Recursively split the points [startIdx, endIdx) until each piece fits one line: FitLine the run,
    FindSplit it, and if it splits at k, SplitLinesRecursive both pieces [startIdx, startIdx + k) and
    [startIdx + k, endIdx). Runs shorter than MIN_POINTS_PER_SEGMENT are not split.

    Returns alpha (L,), r (L,) and pointIdx (L, 2) with each line's points [start, end) (indices
    into the whole scan), in order.
    """
    theta, rho = validate.arrays("SplitLinesRecursive", finite=False, theta=theta, rho=rho)
    if not 0 <= startIdx < endIdx <= len(rho):
        raise validate.InputError(f"SplitLinesRecursive: need 0 <= startIdx < endIdx <= {len(rho)}, got "
                                  f"{startIdx}, {endIdx}")
    params = line_params(params)
    ### BEGIN SOLUTION [P2 (i) SplitLinesRecursive] fit the run, find a split, and recurse on both pieces
    alpha, r = FitLine(theta[startIdx:endIdx], rho[startIdx:endIdx])
    k = -1
    if endIdx - startIdx >= params["MIN_POINTS_PER_SEGMENT"]:
        k = FindSplit(theta[startIdx:endIdx], rho[startIdx:endIdx], alpha, r, params)
    if k < 0:
        return np.array([alpha]), np.array([r]), np.array([[startIdx, endIdx]])
    alpha1, r1, idx1 = SplitLinesRecursive(theta, rho, startIdx, startIdx + k, params)
    alpha2, r2, idx2 = SplitLinesRecursive(theta, rho, startIdx + k, endIdx, params)
    return np.concatenate([alpha1, alpha2]), np.concatenate([r1, r2]), np.vstack([idx1, idx2])
    ### END SOLUTION


def MergeColinearNeighbors(theta, rho, alpha, r, pointIdx, params):
    """Merge neighbouring lines whose union fits one line: FitLine the union of a line and the next,
    and keep the union when the two are contiguous and FindSplit finds no split in it.

    Returns alpha (L',), r (L',) and pointIdx (L', 2), L' <= L.
    """
    theta, rho = validate.arrays("MergeColinearNeighbors", finite=False, theta=theta, rho=rho)
    pointIdx = np.asarray(pointIdx, dtype=int).reshape(-1, 2)
    if not (len(alpha) == len(r) == len(pointIdx)):
        raise validate.InputError(f"MergeColinearNeighbors: alpha, r and pointIdx must have one length, got "
                                  f"{len(alpha)}, {len(r)}, {len(pointIdx)}")
    params = line_params(params)
    ### BEGIN SOLUTION [P2 (i) MergeColinearNeighbors] merge neighbours while their union fits one line
    lines = []  # [start, end, alpha, r] of the lines so far
    for (start, end), a, d in zip(pointIdx.tolist(), alpha, r, strict=True):
        if lines and lines[-1][1] == start:
            i = lines[-1][0]
            a_union, r_union = FitLine(theta[i:end], rho[i:end])
            if FindSplit(theta[i:end], rho[i:end], a_union, r_union, params) < 0:
                lines[-1] = [i, end, a_union, r_union]
                continue
        lines.append([start, end, float(a), float(d)])
    lines = np.array(lines, dtype=float).reshape(-1, 4)
    return lines[:, 2], lines[:, 3], lines[:, :2].astype(int)
    ### END SOLUTION
