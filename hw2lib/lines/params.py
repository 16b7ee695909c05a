"""Problem 2's parameters: the handout's four knobs and the library's additions, checked once.

`line_params(params)` merges a caller's dict into DEFAULT_PARAMS and checks every value;
HANDOUT_PARAMS is the original handout's algorithm (the library's additions switched off).
"""

from collections.abc import Mapping

import numpy as np

from hw2lib import validate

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
