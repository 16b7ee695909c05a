"""hw2lib.room (geometry, ray caster) and hw2lib.lines.scans (scan CSV format, course scans)."""

import numpy as np
import pytest

from hw2lib import room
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
from hw2lib.room import ROOM, cast_scan


def _inside_any_object(p: np.ndarray) -> np.ndarray:
    """Independent reference: is each point (S, 2) inside an obstacle or outside the room?"""
    x, y = p[:, 0], p[:, 1]
    inside = (x <= 0) | (x >= 10) | (y <= 0) | (y >= 10)
    for bx, by, w, h in room.BOXES:
        inside |= (x >= bx) & (x <= bx + w) & (y >= by) & (y <= by + h)
    for cx, cy, r in room.CIRCLES:
        inside |= (x - cx) ** 2 + (y - cy) ** 2 <= r**2
    # Rotated box: inside when on the same side of all four edges.
    c = room.ROTATED_BOX
    sides = [(c[(i + 1) % 4, 0] - c[i, 0]) * (y - c[i, 1]) - (c[(i + 1) % 4, 1] - c[i, 1]) * (x - c[i, 0])
             for i in range(4)]
    inside |= np.all(np.stack(sides) >= 0, axis=0) | np.all(np.stack(sides) <= 0, axis=0)
    return inside


def test_ray_caster_matches_ray_marching_reference():
    origin = np.array([5.0, 5.0])
    theta = beam_angles(72)
    rho = cast_scan(origin, theta)
    steps = np.arange(1, 15001) * 0.001  # march 1 mm steps up to 15 m
    pts = origin + steps[None, :, None] * np.stack([np.cos(theta), np.sin(theta)], axis=1)[:, None, :]
    hit = _inside_any_object(pts.reshape(-1, 2)).reshape(len(theta), -1)
    rho_ref = steps[np.argmax(hit, axis=1)]
    np.testing.assert_allclose(rho, rho_ref, atol=0.0011)


def test_ray_caster_known_hits():
    # From (4, 9) along +x the first obstacle is the circle (6, 9.3, 0.5): x = 6 - sqrt(0.25 - 0.09).
    assert cast_scan((4, 9), np.array([0.0]))[0] == pytest.approx(2 - 0.4)
    # Straight down from (5, 5): the box [4, 0, 2, .5] top at y = 0.5.
    assert cast_scan((5, 5), np.array([-np.pi / 2]))[0] == pytest.approx(4.5)
    assert np.all(np.isinf(cast_scan((20, 20), np.array([0.0, 0.3]))))  # outside, pointing away


def test_room_has_every_object_of_the_course():
    assert len(ROOM.object_names) == 4 + 9 + 1 + 8
    assert len(ROOM.segments) == 4 + 9 * 4 + 4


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
