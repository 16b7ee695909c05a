"""Problem 2 on a whole scan: drop invalid returns, roll the scan to a breakpoint, ExtractLines,
and the lines in the room frame.
"""

import time
from dataclasses import dataclass

import numpy as np

from hw2lib.angles import wrap_angle
from hw2lib.lines.extract import ExtractLines, beam_steps
from hw2lib.lines.params import LineParams, line_params


def start_at_breakpoint(theta, rho):
    """Roll a full-circle scan to start at its largest range jump, so no wall is cut at the 2 pi seam.

    Scans that do not close the circle (a gap of more than 1.5 beam spacings between the last and
    the first beam) are returned as they are.
    """
    if len(rho) < 3:
        return theta, rho
    _, step = beam_steps(theta)
    if step == 0 or abs(wrap_angle(theta[0] - theta[-1])) > 1.5 * step:
        return theta, rho
    jumps = np.abs(rho - np.roll(rho, 1))  # jumps[k]: between beam k - 1 and beam k, cyclically
    k = int(np.argmax(jumps))
    return np.roll(theta, -k), np.roll(rho, -k)


def lines_to_world(alpha, r, x_r, y_r):
    """Robot-centred lines (alpha, r) in the room frame: r' = r + x_r cos(alpha) + y_r sin(alpha)."""
    r_world = np.asarray(r) + x_r * np.cos(alpha) + y_r * np.sin(alpha)
    alpha_world = np.where(r_world < 0, np.asarray(alpha) + np.pi, alpha)
    return wrap_angle(alpha_world), np.abs(r_world)


@dataclass
class ScanLines:
    """Lines of one scan in the room frame. `pointIdx` indexes the valid returns `theta`, `rho`."""

    source: str
    x_r: float
    y_r: float
    theta: np.ndarray
    rho: np.ndarray
    alpha: np.ndarray
    r: np.ndarray
    segend: np.ndarray
    pointIdx: np.ndarray
    n_invalid: int
    seconds: float

    @property
    def n_lines(self) -> int:
        return len(self.alpha)


def extract_scan_lines(scan, params=None, range_min: float | None = None,
                       range_max: float | None = None) -> ScanLines:
    """ExtractLines on a `hw2lib.lines.scans.Scan`, dropping invalid returns first as ROS LaserScan does.

    NaN, inf, zero and negative ranges, and those outside (range_min, range_max) (the scan's own
    limits unless given) are dropped and counted in `n_invalid`, before any breakpoint is looked
    for: a scattered invalid return leaves its neighbours in one run. A scan with too few valid points
    yields no lines, not an error. A
    full-circle scan is first rolled to start at its largest range jump (`start_at_breakpoint`), so
    `theta`, `rho` of the result are the valid returns in the order used, which `pointIdx` indexes.
    """
    params = LineParams(line_params(params))  # a copy: the caller's parameters are not changed
    if params["BEAM_SPACING"] is None:  # the spacing of all beams, before invalid ones are dropped
        params["BEAM_SPACING"] = scan.spacing or None
    start = time.perf_counter()
    valid = scan.valid(range_min, range_max)
    theta, rho = start_at_breakpoint(scan.theta[valid], scan.rho[valid])
    if len(rho) >= params["MIN_POINTS_PER_SEGMENT"]:
        alpha, r, segend, pointIdx = ExtractLines(theta, rho, params)
    else:
        alpha, r, segend, pointIdx = np.zeros(0), np.zeros(0), np.zeros((0, 4)), np.zeros((0, 2), dtype=int)
    alpha_w, r_w = lines_to_world(alpha, r, scan.x_r, scan.y_r)
    segend = segend + np.array([scan.x_r, scan.y_r, scan.x_r, scan.y_r])
    return ScanLines(scan.source, scan.x_r, scan.y_r, theta, rho, alpha_w, r_w, segend, pointIdx,
                     int((~valid).sum()), time.perf_counter() - start)
