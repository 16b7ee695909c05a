"""hw2lib.lines.scans: the scan CSV format, simulated course scans (hw2lib.room: tests/test_room.py)."""

import numpy as np
import pytest

from hw2lib.lines import extract_scan_lines
from hw2lib.lines.quality import residual_sigma
from hw2lib.lines.scans import (
    COURSE_SCANS,
    Scan,
    ScanFormatError,
    beam_angles,
    course_scan_name,
    course_scan_paths,
    read_scan_csv,
    simulate_scan,
    write_course_scans,
    write_scan_csv,
)
from hw2lib.room import cast_scan


@pytest.mark.parametrize("x_r,y_r,n", COURSE_SCANS)
def test_our_scans_match_the_originals(shared_data, x_r, y_r, n):
    original = read_scan_csv(shared_data("range_scans", course_scan_name(x_r, y_r, n)))
    assert (original.x_r, original.y_r, len(original)) == (x_r, y_r, n)
    np.testing.assert_allclose(original.theta, beam_angles(n), rtol=1e-4, atol=1e-6)
    # Noise of the original estimated without our geometry: residuals of its own line fits.
    sigma = residual_sigma(extract_scan_lines(original))
    print(f"{original.source}: estimated noise sigma {sigma * 1e3:.2f} mm")
    assert 0.003 < sigma < 0.008, f"noise estimate {sigma * 1e3:.2f} mm is not the originals' ~5 mm"
    ours = read_scan_csv(course_scan_paths()[COURSE_SCANS.index((x_r, y_r, n))])
    median = np.median(np.abs(ours.rho - original.rho))
    assert median < 3 * sigma, f"median |rho_ours - rho_original| = {median:.4f} m, sigma = {sigma:.4f} m"


def test_committed_scans_regenerate_byte_for_byte(tmp_path):
    write_course_scans(seed=0, out_dir=tmp_path)
    for committed in course_scan_paths():
        assert (tmp_path / committed.name).read_bytes() == committed.read_bytes(), committed.name


def test_residual_sigma_recovers_the_injected_noise():
    for sigma in (0.003, 0.005, 0.01):
        estimates = [residual_sigma(extract_scan_lines(simulate_scan(4, 9, 360, sigma=sigma, seed=s)))
                     for s in range(3)]
        assert np.mean(estimates) == pytest.approx(sigma, rel=0.15)


def test_simulate_scan_is_deterministic():
    a, b, c = (simulate_scan(5, 5, 180, seed=s) for s in (3, 3, 4))
    np.testing.assert_array_equal(a.rho, b.rho)
    assert not np.array_equal(a.rho, c.rho)
    noise = a.rho - cast_scan((5, 5), a.theta)
    assert 0.004 < noise.std() < 0.006


def test_csv_round_trip(tmp_path):
    scan = simulate_scan(7, 2, 90, seed=1)
    back = read_scan_csv(write_scan_csv(tmp_path / "s.csv", scan))
    assert (back.x_r, back.y_r) == (7, 2)
    np.testing.assert_allclose(back.rho, scan.rho, rtol=1e-4)
    np.testing.assert_allclose(back.theta, scan.theta, rtol=1e-4, atol=1e-6)


@pytest.mark.parametrize("text,message", [
    ("", "empty"),
    ("4,9\n", "no beams"),
    ("4,9\n0,1,2\n", "line 2: expected two comma-separated numbers"),
    ("4,9\n0,abc\n", "line 2: 'abc' is not a number"),
    ("nan,9\n0,1\n", "robot position must be finite"),
    ("x_r,y_r\n0,1\n", "no header row"),
])
def test_bad_scan_files_name_file_and_problem(tmp_path, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ScanFormatError, match=message) as info:
        read_scan_csv(path)
    assert str(path) in str(info.value)


def test_odd_files(tmp_path):
    bom = tmp_path / "bom.csv"
    bom.write_bytes(b"\xef\xbb\xbf4,9\r\n0,1.5\r\n0.1, 1.6\r\n")
    scan = read_scan_csv(bom)
    assert (scan.x_r, scan.y_r, scan.rho.tolist()) == (4, 9, [1.5, 1.6])
    with pytest.raises(ScanFormatError, match="is a directory"):
        read_scan_csv(tmp_path)
    binary = tmp_path / "b.csv"
    binary.write_bytes(bytes(range(256)))
    with pytest.raises(ScanFormatError, match="not a text file"):
        read_scan_csv(binary)


def test_invalid_ranges_are_flagged_not_fatal(tmp_path):
    path = tmp_path / "holes.csv"
    path.write_text("1,1\n0,1.0\n0.1,nan\n0.2,inf\n0.3,0\n0.4,-2\n0.5,3.0\n")
    scan = read_scan_csv(path)
    assert scan.valid().tolist() == [True, False, False, False, False, True]
    assert scan.valid(range_max=2.0).tolist() == [True, False, False, False, False, False]


def test_scan_shape_mismatch_is_clear():
    with pytest.raises(ScanFormatError, match="same length"):
        Scan(0, 0, np.zeros(3), np.zeros(4))
