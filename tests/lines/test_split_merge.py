"""hw2lib.lines (split-and-merge) and hw2lib.lines.quality, against the known room."""

import sys

import numpy as np
import pytest

from hw2lib.angles import wrap_angle
from hw2lib.lines import (
    ExtractLines,
    FindSplit,
    FitLine,
    LineParamsError,
    MergeColinearNeighbors,
    SplitLinesRecursive,
    extract_scan_lines,
    line_params,
)
from hw2lib.lines.extract import find_breakpoints
from hw2lib.lines.params import HANDOUT_PARAMS
from hw2lib.lines.quality import assess_lines
from hw2lib.lines.scans import COURSE_SCANS, Scan, beam_angles, course_scan_name, course_scan_paths, read_scan_csv

# With the handout's parameters one corner return of the sparse 90-beam scan bridges a box and the
# wall behind it; part (ii) of the handout tunes the knobs per scan (see the P2 notebook).
SCAN_PARAMS = {360: {}, 180: {}, 90: {"MAX_P2P_DIST": 0.3}}
# The library's default cuts every segment at gaps over 0.3 m (MAX_GAP_DIST, 1-degree beams), and
# from (4, 9) the rotated box's face 6.58,8.52-9.21,7.56 is seen by five 1-degree beams 0.35-0.81 m
# apart: it has no segment. Coverage counts every face the returns hit, also the many that only two or
# three beams see (no segment of 4 points there). Measured with the default: 78.5% / 81.1% / 62.8%
# (the handout's algorithm 93.0% / 81.4% / 63.0%); these floors guard that.
MIN_COVERAGE_DEFAULT = {360: 0.75, 180: 0.78, 90: 0.58}


def _polar(points):
    return np.arctan2(points[:, 1], points[:, 0]), np.hypot(points[:, 0], points[:, 1])


def test_fitline_matches_total_least_squares_by_svd():
    rng = np.random.default_rng(0)
    for _ in range(20):
        alpha, r = rng.uniform(-np.pi, np.pi), rng.uniform(0.5, 5)
        t = rng.uniform(-2, 2, 50)
        pts = r * np.array([np.cos(alpha), np.sin(alpha)]) + t[:, None] * np.array([-np.sin(alpha), np.cos(alpha)])
        pts += rng.normal(0, 0.01, pts.shape)
        a_fit, r_fit = FitLine(*_polar(pts))
        # Reference: the normal is the smallest singular vector of the centred points.
        centred = pts - pts.mean(axis=0)
        normal = np.linalg.svd(centred)[2][-1]
        r_ref = pts.mean(axis=0) @ normal
        if r_ref < 0:
            normal, r_ref = -normal, -r_ref
        assert r_fit == pytest.approx(r_ref, abs=1e-9)
        assert wrap_angle(a_fit - np.arctan2(normal[1], normal[0])) == pytest.approx(0, abs=1e-9)
        assert -np.pi < a_fit <= np.pi and r_fit >= 0


def test_fitline_factored_sums_equal_the_handouts_double_sums():
    rng = np.random.default_rng(1)
    theta, rho = rng.uniform(0, 1, 30), rng.uniform(1, 3, 30)
    n = len(rho)
    # Eq. (3) literally, with the O(n^2) double sums.
    num = np.sum(rho**2 * np.sin(2 * theta)) - 2 / n * np.sum(np.outer(rho * np.cos(theta), rho * np.sin(theta)))
    den = np.sum(rho**2 * np.cos(2 * theta)) - 1 / n * np.sum(np.outer(rho, rho) * np.cos(np.add.outer(theta, theta)))
    alpha = 0.5 * np.arctan2(num, den) + np.pi / 2
    r = np.mean(rho * np.cos(theta - alpha))
    if r < 0:
        alpha, r = alpha + np.pi, -r
    a_fit, r_fit = FitLine(theta, rho)
    assert r_fit == pytest.approx(r, abs=1e-12)
    assert wrap_angle(a_fit - alpha) == pytest.approx(0, abs=1e-12)


def _corner_points():
    # An L: 10 points along x = 2 (y from -1 to 0.9) then 10 along y = 1 (x from 1.9 down to 1.0).
    leg1 = np.stack([np.full(10, 2.0), np.linspace(-1, 0.9, 10)], axis=1)
    leg2 = np.stack([np.linspace(1.9, 1.0, 10), np.full(10, 1.0)], axis=1)
    return _polar(np.vstack([leg1, leg2]))


def test_findsplit_finds_the_corner_and_accepts_a_straight_line():
    theta, rho = _corner_points()
    alpha, r = FitLine(theta, rho)
    assert FindSplit(theta, rho, alpha, r, line_params()) in (9, 10, 11)
    a1, r1 = FitLine(theta[:10], rho[:10])
    assert FindSplit(theta[:10], rho[:10], a1, r1, line_params()) == -1
    assert (a1, r1) == pytest.approx((0.0, 2.0), abs=1e-9)


def test_split_then_merge_gives_the_two_legs():
    theta, rho = _corner_points()
    alpha, r, idx = SplitLinesRecursive(theta, rho, 0, len(rho), line_params())
    alpha, r, idx = MergeColinearNeighbors(theta, rho, alpha, r, idx, line_params())
    assert len(alpha) == 2
    assert idx.tolist() == [[0, 10], [10, 20]]
    assert r == pytest.approx([2.0, 1.0], abs=1e-9)
    # Two halves of one straight line merge back into one.
    a, rr = FitLine(theta[:10], rho[:10])
    merged = MergeColinearNeighbors(theta[:10], rho[:10], [a, a], [rr, rr], np.array([[0, 5], [5, 10]]), line_params())
    assert merged[2].tolist() == [[0, 10]]


@pytest.mark.parametrize("source", ["ours", "original"])
@pytest.mark.parametrize("x_r,y_r,n", COURSE_SCANS)
def test_quality_against_the_known_room(shared_data, source, x_r, y_r, n):
    path = (course_scan_paths()[COURSE_SCANS.index((x_r, y_r, n))] if source == "ours"
            else shared_data("range_scans", course_scan_name(x_r, y_r, n)))
    scan = read_scan_csv(path)
    lines = extract_scan_lines(scan, SCAN_PARAMS[n])
    q = assess_lines(lines.segend, scan.x_r, scan.y_r, lines.theta)
    assert q.on_boundary == 1.0, f"segments off the boundary: max error {q.max_error.max():.3f} m"
    assert q.coverage >= MIN_COVERAGE_DEFAULT[n], q.as_dict()
    assert q.n_bridging == 0


def test_handout_parameters_bridge_once_on_the_sparse_scan_and_the_gap_test_or_adaptive_breakpoints_fix_it():
    scan = read_scan_csv(course_scan_paths()[2])
    handout = extract_scan_lines(scan, HANDOUT_PARAMS)
    assert assess_lines(handout.segend, 7, 2, handout.theta).n_bridging == 1
    default = extract_scan_lines(scan)  # with the gap test
    q = assess_lines(default.segend, 7, 2, default.theta)
    assert q.n_bridging == 0 and q.on_boundary == 1.0 and q.coverage >= MIN_COVERAGE_DEFAULT[90], q.as_dict()
    adaptive = extract_scan_lines(scan, {**HANDOUT_PARAMS, "ADAPTIVE_LAMBDA": np.deg2rad(30)})
    q = assess_lines(adaptive.segend, 7, 2, adaptive.theta)
    assert q.n_bridging == 0 and q.on_boundary == 1.0 and q.coverage >= MIN_COVERAGE_DEFAULT[90], q.as_dict()


def test_clockwise_scans_work_with_and_without_adaptive_breakpoints():
    for path in course_scan_paths():
        scan = read_scan_csv(path)
        cw = Scan(scan.x_r, scan.y_r, scan.theta[::-1], scan.rho[::-1])
        for params in ({}, {"ADAPTIVE_LAMBDA": np.deg2rad(10)}):
            ccw_lines, cw_lines = extract_scan_lines(scan, params), extract_scan_lines(cw, params)
            q_ccw = assess_lines(ccw_lines.segend, scan.x_r, scan.y_r, ccw_lines.theta)
            q_cw = assess_lines(cw_lines.segend, cw.x_r, cw.y_r, cw_lines.theta)
            assert q_cw.on_boundary == 1.0 and abs(q_cw.coverage - q_ccw.coverage) < 0.05, (path.name, params)
            assert abs(cw_lines.n_lines - ccw_lines.n_lines) <= 1
            if not params:
                assert q_cw.coverage >= MIN_COVERAGE_DEFAULT[len(scan)], (path.name, q_cw.as_dict())


def test_the_2pi_seam_does_not_cut_a_wall():
    scan = read_scan_csv(course_scan_paths()[0])
    results = []
    for shift in (0, 7, 90, 200):
        rolled = Scan(scan.x_r, scan.y_r, np.roll(scan.theta, shift), np.roll(scan.rho, shift))
        lines = extract_scan_lines(rolled)
        results.append((lines.n_lines, assess_lines(lines.segend, 4, 9, lines.theta).coverage))
    assert len({n for n, _ in results}) == 1, results
    assert max(c for _, c in results) - min(c for _, c in results) < 1e-9


def test_duplicated_angles_do_not_silence_the_scan():
    scan = read_scan_csv(course_scan_paths()[1])
    theta, rho = np.repeat(scan.theta, 2), np.repeat(scan.rho, 2)  # every beam reported twice
    lines = extract_scan_lines(Scan(5, 5, theta, rho))
    q = assess_lines(lines.segend, 5, 5, lines.theta)
    assert lines.n_lines >= 10 and q.coverage >= 0.9


def test_default_parameters_are_the_handouts():
    p = line_params()
    assert (p["LINE_POINT_DIST_THRESHOLD"], p["MIN_POINTS_PER_SEGMENT"], p["MIN_SEG_LENGTH"],
            p["MAX_P2P_DIST"]) == (0.02, 4, 0.05, 1.0)
    assert p["ADAPTIVE_LAMBDA"] is None


def test_partial_scans_and_offset_angles_work():
    # Beams need not start at 0 nor span 2 pi. Over random poses about one scan in three has one
    # bridge between collinear-by-chance objects (notebook part (ii)), hence <= 1 here.
    from hw2lib.room import cast_scan

    full_theta = beam_angles(360)
    for theta in (full_theta[:180] - np.pi / 2, full_theta + 1.234):
        rho = cast_scan((4, 9), theta) + np.random.default_rng(0).normal(0, 0.005, len(theta))
        scan = Scan(4, 9, theta, rho)
        lines = extract_scan_lines(scan)
        q = assess_lines(lines.segend, 4, 9, lines.theta)
        # (the half scan facing the rotated box: its grazing face, lost to the gap cut, weighs more)
        assert q.on_boundary >= 0.9 and q.coverage >= 0.70 and q.n_bridging <= 1, q.as_dict()


def test_invalid_returns_are_dropped_and_counted():
    scan = read_scan_csv(course_scan_paths()[1])
    rho = scan.rho.copy()
    rho[[3, 50, 51, 52, 120]] = [np.nan, np.inf, 0.0, -1.0, np.nan]
    lines = extract_scan_lines(Scan(scan.x_r, scan.y_r, scan.theta, rho))
    assert lines.n_invalid == 5 and len(lines.rho) == len(rho) - 5
    q = assess_lines(lines.segend, scan.x_r, scan.y_r, lines.theta)
    assert q.on_boundary == 1.0 and q.coverage >= MIN_COVERAGE_DEFAULT[180], q.as_dict()


def test_a_dropout_gap_breaks_the_scan():
    theta = np.linspace(0, 1, 11)
    keep = np.r_[0:5, 8:11]
    assert find_breakpoints(theta[keep], np.ones(8)).tolist() == [5]


def test_too_few_points_give_no_lines_not_an_error():
    lines = extract_scan_lines(Scan(0, 0, [0.0, 0.1, 0.2], [1.0, 1.0, 1.0]))
    assert lines.n_lines == 0 and lines.segend.shape == (0, 4)
    assert extract_scan_lines(Scan(0, 0, [0.0, 0.1], [np.nan, np.inf])).n_invalid == 2


def test_bad_parameters_and_inputs_are_clear():
    with pytest.raises(LineParamsError, match="unknown line extraction parameter 'THRESHOLD'"):
        line_params({"THRESHOLD": 0.1})
    with pytest.raises(LineParamsError, match="MIN_POINTS_PER_SEGMENT"):
        line_params({"MIN_POINTS_PER_SEGMENT": 1})
    with pytest.raises(ValueError, match="valid returns only"):
        ExtractLines(np.array([0.0, 0.1, 0.2, 0.3]), np.array([1.0, np.nan, 1.0, 1.0]))


def test_segments_and_lines_agree_in_the_room_frame():
    scan = read_scan_csv(course_scan_paths()[0])
    lines = extract_scan_lines(scan)
    for (x1, y1, x2, y2), a, r in zip(lines.segend, lines.alpha, lines.r, strict=True):
        for x, y in ((x1, y1), (x2, y2)):
            assert x * np.cos(a) + y * np.sin(a) == pytest.approx(r, abs=1e-9)


def _counting_splitter(monkeypatch):
    """Wrap the student's SplitLinesRecursive so every (recursive) call is counted with its nesting depth
    (its recursion calls the module's name, so the inner calls are counted too)."""
    from hw2lib.lines import split_merge as sm

    inner = sm.SplitLinesRecursive
    state = {"depth": 0, "max_depth": 0, "calls": 0}

    def counted(theta, rho, startIdx, endIdx, params):
        state["depth"] += 1
        state["calls"] += 1
        state["max_depth"] = max(state["max_depth"], state["depth"])
        try:
            return inner(theta, rho, startIdx, endIdx, params)
        finally:
            state["depth"] -= 1

    monkeypatch.setattr(sm, "SplitLinesRecursive", counted)
    return sm, state


def test_split_lines_recursive_recurses_and_survives_a_deep_run(monkeypatch):
    # Points on y = exp(x): the farthest point from each fitted line is near the steep end, so every
    # split peels a few points off and the recursion goes thousands of calls deep; split_run lets it.
    from hw2lib.lines.extract import split_run

    _, state = _counting_splitter(monkeypatch)
    n = 12000
    x, y = np.linspace(1, 30, n), np.exp(np.linspace(0, 12, n))
    theta, rho = np.arctan2(y, x), np.hypot(x, y)
    limit = sys.getrecursionlimit()
    alpha, r, idx = split_run(theta, rho, 0, n, line_params({"LINE_POINT_DIST_THRESHOLD": 0.02}))
    assert sys.getrecursionlimit() == limit, "the recursion limit is restored"
    assert state["max_depth"] > 2 * limit, f"only {state['max_depth']} nested calls: not a deep case"
    assert state["calls"] == 2 * len(alpha) - 1, "one call per line and one per split: a binary recursion"
    assert idx[0, 0] == 0 and idx[-1, 1] == n and np.array_equal(idx[1:, 0], idx[:-1, 1]), "pieces tile the run"
    assert alpha.dtype == float and idx.dtype.kind == "i" and idx.shape == (len(alpha), 2)


def test_extract_lines_goes_through_the_handouts_functions(monkeypatch):
    """ExtractLines calls the student's four functions (so a student's solution changes every figure)."""
    from hw2lib.lines import split_merge as sm

    calls = {}
    for name in ("FitLine", "FindSplit", "MergeColinearNeighbors"):
        original = getattr(sm, name)

        def counted(*args, _original=original, _name=name, **kwargs):
            calls[_name] = calls.get(_name, 0) + 1
            return _original(*args, **kwargs)

        monkeypatch.setattr(sm, name, counted)
    _, state = _counting_splitter(monkeypatch)
    extract_scan_lines(read_scan_csv(course_scan_paths()[0]))
    missing = [n for n in ("FitLine", "FindSplit", "MergeColinearNeighbors") if not calls.get(n)]
    assert state["calls"] > 1 and not missing, f"calls: {calls}, SplitLinesRecursive {state['calls']}"


def test_the_student_file_has_the_handouts_signatures_only():
    """The four functions take the handout's arguments and nothing else (no speed-only arguments)."""
    import inspect

    from hw2lib.lines import split_merge as sm

    expected = {"FitLine": ["theta", "rho"], "FindSplit": ["theta", "rho", "alpha", "r", "params"],
                "SplitLinesRecursive": ["theta", "rho", "startIdx", "endIdx", "params"],
                "MergeColinearNeighbors": ["theta", "rho", "alpha", "r", "pointIdx", "params"]}
    for name, args in expected.items():
        assert list(inspect.signature(getattr(sm, name)).parameters) == args, name
    public = sorted(n for n, v in vars(sm).items() if inspect.isfunction(v) and v.__module__ == sm.__name__)
    assert public == sorted(expected), public


def _points_fitted(monkeypatch, scan, params):
    """ExtractLines on `scan`, counting the points the student's FitLine and FindSplit are handed."""
    from hw2lib.lines import split_merge as sm

    seen = [0]
    for name in ("FitLine", "FindSplit"):
        original = getattr(sm, name)

        def counted(theta, rho, *args, _original=original):
            seen[0] += len(rho)
            return _original(theta, rho, *args)

        monkeypatch.setattr(sm, name, counted)
    lines = ExtractLines(scan.theta, scan.rho, params)
    monkeypatch.undo()
    return seen[0], lines


def test_dense_scans_cost_n_log_n_and_the_presplit_keeps_every_line(monkeypatch):
    """The work of a scan (points handed to FitLine and FindSplit) grows as n log n from 3600 to 36000
    beams, not n^2 (x100), on noisy and on noise-free scans (whose long runs the corner presplit cuts);
    and the presplit keeps the lines the handout's plain recursion finds on the whole runs: the same
    number, every segment on a true boundary, the same coverage to 0.1%."""
    from hw2lib.lines import extract
    from hw2lib.lines.scans import simulate_scan

    params = line_params()
    n_log_n = 36000 * np.log(36000) / (3600 * np.log(3600))   # 12.8
    for sigma in (0.005, 0.0):
        work = {n: _points_fitted(monkeypatch, simulate_scan(5, 5, n, sigma=sigma, seed=0), params)[0]
                for n in (3600, 36000)}
        growth = work[36000] / work[3600]
        assert growth < 1.5 * n_log_n, f"sigma {sigma}: work x{growth:.1f} for 10x the beams (n log n: x{n_log_n:.1f})"
    scan = simulate_scan(5, 5, 36000, sigma=0.0, seed=0)
    assert np.diff(np.r_[0, find_breakpoints(scan.theta, scan.rho, params), len(scan)]).max() > 2 * extract.LONG_RUN
    cut = extract_scan_lines(scan, params)
    monkeypatch.setattr(extract, "LONG_RUN", 10**9)  # no presplit: SplitLinesRecursive on every whole run
    whole = extract_scan_lines(scan, params)
    q_cut, q_whole = (assess_lines(x.segend, 5, 5, x.theta) for x in (cut, whole))
    assert cut.n_lines == whole.n_lines and q_cut.on_boundary == q_whole.on_boundary == 1.0
    assert abs(q_cut.coverage - q_whole.coverage) < 1e-3 and q_cut.n_bridging == q_whole.n_bridging == 0


def test_range_noise_recovers_the_noise_of_simulated_scans():
    """range_noise against the generator's sigma (ground truth), and 5 cm range steps counted as noise:
    between q / sqrt(12) (the spread of a uniform rounding error) and q / 2 (its largest value)."""
    from hw2lib.lines.extract import range_noise
    from hw2lib.lines.scans import simulate_scan

    for sigma in (0.005, 0.01, 0.03):
        est = [range_noise(s.theta, s.rho) for s in (simulate_scan(5, 5, 360, sigma=sigma, seed=k) for k in range(3))]
        assert np.allclose(est, sigma, rtol=0.3), (sigma, est)
    s = simulate_scan(5, 5, 360, sigma=0.0, seed=0)
    stepped = np.round(s.rho / 0.05) * 0.05
    assert 0.05 / np.sqrt(12) < range_noise(s.theta, stepped) < 0.05 / 2


def test_the_adaptive_threshold_keeps_the_handout_threshold_as_floor():
    from hw2lib.lines.extract import adapted_params
    from hw2lib.lines.scans import simulate_scan

    quiet = simulate_scan(5, 5, 360, sigma=0.002, seed=0)
    noisy = simulate_scan(5, 5, 360, sigma=0.02, seed=0)
    assert adapted_params(quiet.theta, quiet.rho)["LINE_POINT_DIST_THRESHOLD"] == 0.02
    assert 0.075 < adapted_params(noisy.theta, noisy.rho)["LINE_POINT_DIST_THRESHOLD"] < 0.13  # 5 x 2 cm
    assert adapted_params(noisy.theta, noisy.rho, HANDOUT_PARAMS)["LINE_POINT_DIST_THRESHOLD"] == 0.02


def test_the_parameter_check_wants_the_handout_algorithm():
    """P2 (ii): the library's defaults (gap test, gap cut, adaptive threshold) are not an answer; the
    handout's parameters alone cover too little of the 180-beam scan (faces seen by 2-3 returns);
    MIN_POINTS_PER_SEGMENT = 3 covers them but leaves the 90-beam scan's bridge; with MAX_P2P_DIST
    lowered on that scan too, it passes."""
    from hw2lib.handout import CheckFailed
    from hw2lib.lines.checks import check_parameters

    with pytest.raises(CheckFailed, match="MAX_GAP_BEAMS, MAX_GAP_DIST, NOISE_K"):
        check_parameters(tuned=[line_params()] * 3)
    with pytest.raises(CheckFailed, match=r"rangeData_5_5_180.csv: 14 segments, 100% on a .* 0 bridging, 81.4%"):
        check_parameters(tuned=[HANDOUT_PARAMS] * 3)
    three = {"MIN_POINTS_PER_SEGMENT": 3}
    with pytest.raises(CheckFailed, match=r"rangeData_7_2_90.csv: .* 1 bridging"):
        check_parameters(tuned=[{}, three, three])
    assert "on all 3 scans" in check_parameters(tuned=[{}, three, {**three, "MAX_P2P_DIST": 0.4}])


def test_cut_at_gaps_cuts_at_large_gaps_drops_lone_returns_and_scales_with_beam_spacing():
    from hw2lib.lines.extract import cut_at_gaps

    # a wall x = 2: ten returns 0.1 m apart, a 0.5 m gap, ten more, then a lone return 0.7 m further on
    y = np.r_[np.arange(10) * 0.1, 1.4 + np.arange(10) * 0.1, 3.0]
    x = np.full_like(y, 2.0)
    theta, line = np.arctan2(y, x), np.array([[0, len(y)]])
    owner, pieces = cut_at_gaps(theta, x, y, line, line_params({"BEAM_SPACING": np.deg2rad(1.0)}))
    assert pieces.tolist() == [[0, 10], [10, 20]] and owner.tolist() == [0, 0], pieces.tolist()
    # 4-degree beams: the cut allowed is 1.2 m, nothing is cut; switched off, nothing either
    assert cut_at_gaps(theta, x, y, line, line_params({"BEAM_SPACING": np.deg2rad(4.0)}))[1].tolist() == [[0, 21]]
    assert cut_at_gaps(theta, x, y, line, line_params({"MAX_GAP_DIST": None}))[1].tolist() == [[0, 21]]
    # a gap of 0.29 m is kept, one of 0.31 m cut
    y2 = np.r_[np.arange(5) * 0.1, 0.4 + 0.29 + np.arange(5) * 0.1, 0.4 + 0.29 + 0.4 + 0.31 + np.arange(5) * 0.1]
    x2 = np.full_like(y2, 2.0)
    got = cut_at_gaps(np.arctan2(y2, x2), x2, y2, np.array([[0, 15]]), line_params({"BEAM_SPACING": np.deg2rad(0.5)}))
    assert got[1].tolist() == [[0, 10], [10, 15]], got[1].tolist()
