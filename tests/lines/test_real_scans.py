"""Real lidar: CARMEN logs and ROS 2 bags, invalid returns, the gap test, quality against the returns.

The five CARMEN logs are read from ../shared/data/lidar_real_dev (never copied into the repository);
those tests skip with a reason when the folder is absent. Everything else builds its own scans.
"""

import functools
import gzip
from pathlib import Path

import numpy as np
import pytest

from hw2lib.lines import HANDOUT_PARAMS, extract_scan_lines
from hw2lib.lines.quality import assess_lines, scan_returns_quality, summarise_returns_quality
from hw2lib.lines.scans import (
    Scan,
    ScanFormatError,
    course_scan_paths,
    read_carmen_log,
    read_laserscan_bag,
    read_scan_csv,
)
from hw2lib.paths import REAL_LIDAR_DIR

LOGS = {"edmonton": 180, "fhw": 180, "orebro": 181, "csail": 361, "freiburg-101": 360}


def log_path(name):
    path = REAL_LIDAR_DIR / f"{name}-corrected.log.gz"
    if not path.exists():
        pytest.skip(f"real lidar logs not on this machine ({path}); set HW2_REAL_LIDAR")
    return path


def wall_scan(n=180, missing=()):
    """A robot 2 m in front of a straight wall x = 2, beams over 180 degrees, some of them invalid."""
    theta = np.linspace(-np.pi / 2, np.pi / 2, n)
    with np.errstate(divide="ignore"):
        rho = np.where(np.abs(np.cos(theta)) > 0.3, 2.0 / np.cos(theta), np.nan)
    rho[np.abs(np.cos(theta)) <= 0.3] = np.nan
    rho[list(missing)] = np.nan
    rng = np.random.default_rng(0)
    return Scan(0.0, 0.0, theta, rho + rng.normal(0, 0.003, n), range_max=8.0, beam_spacing=np.pi / (n - 1))


def test_every_third_range_nan_still_gives_the_wall():
    full = extract_scan_lines(wall_scan())
    holes = extract_scan_lines(wall_scan(missing=range(0, 180, 3)))
    assert holes.n_invalid >= 60, holes.n_invalid
    assert full.n_lines == 1, full.n_lines
    # One line x = 2; where the wall is seen at grazing angles the missing beams leave returns more than
    # 0.3 m apart, and the gap cut leaves pieces of that one line there.
    lengths = np.diff(holes.pointIdx, axis=1).ravel()
    assert lengths.max() >= 0.8 * lengths.sum(), holes.pointIdx.tolist()
    np.testing.assert_allclose(holes.alpha, 0.0, atol=0.01)
    np.testing.assert_allclose(holes.r, 2.0, atol=0.01)
    print(f"every third beam NaN: the wall is still the line x = 2 ({holes.n_lines} pieces)")


def test_scattered_invalid_returns_leave_the_lines_of_a_course_scan_alone():
    scan = read_scan_csv(course_scan_paths()[0])
    rng = np.random.default_rng(3)
    rho = scan.rho.copy()
    rho[rng.choice(len(rho), 25, replace=False)] = rng.choice([np.nan, np.inf, 0.0], 25)
    clean, holes = extract_scan_lines(scan), extract_scan_lines(Scan(scan.x_r, scan.y_r, scan.theta, rho))
    assert holes.n_invalid == 25
    q_clean = assess_lines(clean.segend, scan.x_r, scan.y_r, clean.theta)
    q_holes = assess_lines(holes.segend, scan.x_r, scan.y_r, holes.theta)
    assert q_holes.on_boundary == 1.0 and q_holes.n_bridging == 0, q_holes.as_dict()
    # (a missing beam on a wall seen at a grazing angle may double a gap past the 0.3 m cut)
    assert abs(q_holes.coverage - q_clean.coverage) < 0.04, (q_holes.coverage, q_clean.coverage)
    assert abs(holes.n_lines - clean.n_lines) <= 1, (holes.n_lines, clean.n_lines)


def test_a_run_of_invalid_beams_across_a_doorway_ends_the_segment():
    door = [i for i in range(180) if abs(np.degrees(np.linspace(-np.pi / 2, np.pi / 2, 180)[i])) < 12]
    handout = extract_scan_lines(wall_scan(missing=door), HANDOUT_PARAMS)
    ours = extract_scan_lines(wall_scan(missing=door))
    assert handout.n_lines == 1, "the handout's pre-split does not see the doorway (no range jump)"
    assert ours.n_lines == 2, f"{ours.n_lines} lines: the doorway should split the wall in two"
    assert np.all(np.abs(ours.segend[:, [1, 3]]).min(axis=1) > 0.35), "a segment reaches into the doorway"


ROTATED_BOX_FACE = np.array([[6.5792, 8.5150, 9.2104, 7.5574]])  # seen from (4, 9) at a grazing angle


def test_the_gap_cut_costs_the_course_scans_only_one_grazing_face():
    """The 180- and 90-beam scans keep their coverage with the default; the 360-beam scan
    loses exactly the rotated box face that five beams see 0.35-0.81 m apart: any segment along it
    would have a stretch 0.2-0.4 m from every return, what the real-scan bar calls unsupported."""
    from hw2lib.lines.quality import hit_boundary_samples, point_segment_distance

    for path, min_coverage in zip(course_scan_paths(), (0.75, 0.78, 0.58), strict=True):  # measured 78.5, 81.1, 62.8%
        scan = read_scan_csv(path)
        L, uncut = extract_scan_lines(scan), extract_scan_lines(scan, {"MAX_GAP_DIST": None})
        q, q_uncut = (assess_lines(x.segend, scan.x_r, scan.y_r, x.theta) for x in (L, uncut))
        assert q.on_boundary == 1.0 and q.coverage >= min_coverage and q.n_bridging == 0, (path.name, q.as_dict())
        assert q_uncut.coverage >= q.coverage, (path.name, q_uncut.as_dict())
        hits, _ = hit_boundary_samples(scan.x_r, scan.y_r, L.theta)
        lost = ((point_segment_distance(hits, L.segend).min(axis=1) > 0.05)
                & (point_segment_distance(hits, uncut.segend).min(axis=1) <= 0.05))
        on_face = point_segment_distance(hits[lost], ROTATED_BOX_FACE)[:, 0] <= 0.05
        assert on_face.all(), (path.name, hits[lost][~on_face][:5])


@pytest.mark.parametrize("name", list(LOGS))
def test_carmen_logs_load_with_their_beams_and_no_returns(name):
    scans = read_carmen_log(log_path(name), every=40)
    assert len(scans) >= 5 and all(len(s) == LOGS[name] for s in scans)
    s = scans[0]
    np.testing.assert_allclose(np.diff(s.theta), np.pi / (LOGS[name] - 1), atol=1e-12)
    raw_max = max(s.rho.max() for s in scans)
    assert not any(s.valid()[s.rho >= raw_max].any() for s in scans), "a no-return beam counted as valid"


def test_carmen_format_errors_name_the_file_and_line(tmp_path):
    bad = tmp_path / "bad.log"
    bad.write_text("PARAM x 1\nFLASER 5 1.0 2.0 oops\n")
    with pytest.raises(ScanFormatError, match=r"bad.log, line 2"):
        read_carmen_log(bad)
    empty = tmp_path / "empty.log.gz"
    with gzip.open(empty, "wt") as f:
        f.write("ODOM 0 0 0 0 0 0 0 host 0\n")
    with pytest.raises(ScanFormatError, match="no FLASER lines"):
        read_carmen_log(empty)


@functools.lru_cache(maxsize=1)
def real_scans():
    """25 scans spread over each of the five logs (~8 s; benchmarks/bench_lines_real.py judges the bars on more)."""
    per_log = 25
    scans = []
    for name in LOGS:
        log = read_carmen_log(log_path(name))
        scans += log[:: max(1, len(log) // per_log)][:per_log]
    return scans


def real_figures(params=None):
    fig = summarise_returns_quality([scan_returns_quality(extract_scan_lines(s, params)) for s in real_scans()])
    print(f"{fig['n_scans']} real scans, {params or 'default'}: median {fig['median_returns_on_segments']:.1%} of "
          f"returns within 5 cm of a segment, {fig['unsupported_segments']:.1%} of segments with a stretch > 15 cm "
          "from every return")
    return fig["median_returns_on_segments"], fig["unsupported_segments"]


def test_real_scans_with_the_default_parameters():
    """>= 100 scans from the five logs with the default parameters, judged against their own returns.

    Bars: >= 75% of the returns within 5 cm of a segment (median over scans), <= 5% of the
    segments with a stretch farther than 15 cm from every return. The noise-adaptive threshold (5 sigma)
    keeps noisy walls whole; the gap cut (no segment spans consecutive returns more than 0.3 m apart)
    keeps far and grazing walls from being bridged. Measured 76.1% / 1.5% (75.1-77.6% / 1.5-2.0% over
    four different samples of 125-300 scans)."""
    median_on, unsupported = real_figures()
    assert median_on >= 0.75, f"median {median_on:.1%} of returns on segments, bar 75% (measured 76.1%)"
    assert unsupported <= 0.05, f"{unsupported:.1%} unsupported segments, bar 5% (measured 1.5%)"


def test_without_the_gap_cut_real_scans_have_many_unsupported_segments():
    """The gap cut is what meets the second bar: without it (MAX_GAP_DIST None) long segments reach
    over far and grazing walls whose returns are 0.3-0.9 m apart (measured 16.8%)."""
    _, unsupported = real_figures({"MAX_GAP_DIST": None})
    assert unsupported > 0.10, f"{unsupported:.1%}"


def test_laserscan_bag_round_trip(tmp_path):
    from hw2lib.ros import messages as M
    from hw2lib.ros.bag import BagRecorder
    from hw2lib.ros.graph import Graph

    graph = Graph({})
    bag = BagRecorder(tmp_path / "run", graph)
    scan = wall_scan(360 // 2, missing=[5, 6, 7])
    for k in range(3):
        msg = M.laser_scan(0.2 * k, scan.rho, np.pi / 179, 0.12, 8.0, 0.2)
        msg.angle_min = -np.pi / 2
        graph.publish("/scan", msg)
    bag.close()
    scans = read_laserscan_bag(tmp_path / "run", "/scan")
    assert len(scans) == 3 and scans[0].range_max == 8.0 and scans[0].range_min == pytest.approx(0.12)
    np.testing.assert_allclose(scans[0].theta, np.linspace(-np.pi / 2, np.pi / 2, 180), atol=1e-6)
    L = extract_scan_lines(scans[0])
    assert L.n_invalid >= 3 and L.n_lines == 1
    with pytest.raises(ScanFormatError, match="no topic /nope"):
        read_laserscan_bag(tmp_path / "run", "/nope")
    with pytest.raises(ScanFormatError, match="no such bag"):
        read_laserscan_bag(Path(tmp_path / "missing"), "/scan")


def test_extract_scan_lines_leaves_the_callers_parameters_alone():
    from hw2lib.lines import line_params

    params = line_params()
    extract_scan_lines(wall_scan(), params)
    assert params["BEAM_SPACING"] is None, "one scan's beam spacing leaked into the shared parameters"
