"""Problem 2, line extraction by split-and-merge. The student file is `split_merge.py` (the
original's ExtractLines.py); the package exports the handout's names and the pipeline:

    from hw2lib import lines
    alpha, r = lines.FitLine(theta, rho)

Modules: split_merge (the handout's four functions), params (their parameters), extract
(ExtractLines: breakpoints, gap cut, noise-adaptive threshold), pipeline (a whole `Scan` to room-frame lines), scans
(the Scan type, the course CSV format, simulated scans), quality (segments judged against the true
room), plots (the figures; the only module that imports matplotlib).
"""

from hw2lib.lines.extract import ExtractLines
from hw2lib.lines.params import DEFAULT_PARAMS, HANDOUT_PARAMS, LineParamsError, line_params
from hw2lib.lines.pipeline import ScanLines, extract_scan_lines
from hw2lib.lines.split_merge import FindSplit, FitLine, MergeColinearNeighbors, SplitLinesRecursive

__all__ = ["DEFAULT_PARAMS", "HANDOUT_PARAMS", "ExtractLines", "FindSplit", "FitLine", "LineParamsError",
           "MergeColinearNeighbors", "ScanLines", "SplitLinesRecursive", "extract_scan_lines", "line_params"]
