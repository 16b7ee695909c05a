"""Range scans for Problem 2: the `Scan` type, the course's scan CSV format and the course scans.

Scan CSV (the original course format): no header; the first row is the robot position `x_r,y_r`;
each further row is `theta,rho` with beam angle theta (rad) and range rho (m).
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hw2lib.paths import SCANS_DIR
from hw2lib.room import ROOM, Room, cast_scan

# The original course's scans: (x_r, y_r, number of beams).
COURSE_SCANS = [(4, 9, 360), (5, 5, 180), (7, 2, 90)]


# Range noise of the original scans, estimated from their line-fit residuals (see the P2 notebook).
COURSE_SIGMA = 0.005


@dataclass
class Scan:
    """A planar range scan taken at (x_r, y_r): beam angles `theta` (rad) and ranges `rho` (m)."""

    x_r: float
    y_r: float
    theta: np.ndarray
    rho: np.ndarray
    source: str = "<memory>"

    def __post_init__(self):
        self.theta = np.asarray(self.theta, dtype=float)
        self.rho = np.asarray(self.rho, dtype=float)
        if self.theta.shape != self.rho.shape or self.theta.ndim != 1:
            raise ScanFormatError(f"{self.source}: theta and rho must be 1-D arrays of the same length, "
                                  f"got {self.theta.shape} and {self.rho.shape}")

    def __len__(self) -> int:
        return len(self.rho)

    def valid(self, range_min: float = 0.0, range_max: float = np.inf) -> np.ndarray:
        """Mask of usable returns: finite and range_min < rho <= range_max (as ROS LaserScan)."""
        with np.errstate(invalid="ignore"):
            return np.isfinite(self.rho) & (self.rho > range_min) & (self.rho <= range_max)

    def points(self) -> np.ndarray:
        """(N, 2) hit points in the room frame."""
        return np.stack([self.x_r + self.rho * np.cos(self.theta),
                         self.y_r + self.rho * np.sin(self.theta)], axis=1)


class ScanFormatError(ValueError):
    """A scan file that does not follow the course CSV format; the message names file and line."""


def beam_angles(n_beams: int) -> np.ndarray:
    """theta_i = 2 pi i / N for i = 0..N-1, as in the original scans."""
    return 2 * np.pi * np.arange(n_beams) / n_beams


def simulate_scan(x_r: float, y_r: float, n_beams: int = 360, sigma: float = COURSE_SIGMA, seed: int = 0,
                  heading: float = 0.0, room: Room = ROOM) -> Scan:
    """A 360-degree scan of `room` from (x_r, y_r) with Gaussian range noise N(0, sigma^2).

    Beam angles are relative to `heading`; ranges are noise-free when sigma == 0.
    """
    theta = beam_angles(n_beams)
    rho = cast_scan((x_r, y_r), theta + heading, room)
    rho = rho + np.random.default_rng(seed).normal(0.0, sigma, n_beams)
    return Scan(float(x_r), float(y_r), theta, rho, source=f"simulated ({x_r}, {y_r}, {n_beams})")


def _parse_float(text: str, path, line_no: int) -> float:
    try:
        return float(text)
    except ValueError:
        hint = " (the format has no header row)" if line_no == 1 else ""
        raise ScanFormatError(f"{path}, line {line_no}: {text.strip()!r} is not a number{hint}") from None


def read_scan_csv(path) -> Scan:
    """Read a scan in the course CSV format. Errors name the file and the line.

    Non-finite, zero and negative ranges are kept here; `Scan.valid()` tells which returns to use.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except IsADirectoryError:
        raise ScanFormatError(f"{path}: is a directory, not a scan file") from None
    except UnicodeDecodeError:
        raise ScanFormatError(f"{path}: not a text file; expected the course CSV format") from None
    except OSError as err:
        raise ScanFormatError(f"{path}: cannot read the scan ({err.strerror})") from None
    rows = [(i + 1, line) for i, line in enumerate(text.splitlines()) if line.strip()]
    if not rows:
        raise ScanFormatError(f"{path}: the file is empty; expected a first row 'x_r,y_r' and rows "
                              "'theta,rho'")
    values = []
    for line_no, line in rows:
        fields = line.split(",")
        if len(fields) != 2:
            raise ScanFormatError(f"{path}, line {line_no}: expected two comma-separated numbers, "
                                  f"got {line.strip()!r}")
        values.append([_parse_float(f, path, line_no) for f in fields])
    values = np.array(values)
    if not np.all(np.isfinite(values[0])):
        raise ScanFormatError(f"{path}, line {rows[0][0]}: the robot position must be finite")
    if len(values) < 2:
        raise ScanFormatError(f"{path}: no beams after the robot position row")
    if not np.all(np.isfinite(values[1:, 0])):
        raise ScanFormatError(f"{path}: every beam angle must be finite")
    return Scan(values[0, 0], values[0, 1], values[1:, 0], values[1:, 1], source=str(path))


def _fmt(value: float) -> str:
    return f"{value:.5g}"


def write_scan_csv(path, scan: Scan) -> Path:
    """Write a scan in the course CSV format (5 significant digits, as the original files)."""
    path = Path(path)
    lines = [f"{_fmt(scan.x_r)},{_fmt(scan.y_r)}"]
    lines += [f"{_fmt(t)},{_fmt(r)}" for t, r in zip(scan.theta, scan.rho, strict=True)]
    path.write_text("\n".join(lines) + "\n")
    return path


def course_scan_name(x_r, y_r, n_beams) -> str:
    return f"rangeData_{x_r}_{y_r}_{n_beams}.csv"


def write_course_scans(seed: int = 0, out_dir=None, sigma: float = COURSE_SIGMA) -> dict:
    """Generate the three scans of the original course into `out_dir` (default data/scans/).

    Scan i uses seed `seed + i`, so the same seed gives the same bytes.
    """
    out_dir = Path(out_dir) if out_dir is not None else SCANS_DIR
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for i, (x_r, y_r, n_beams) in enumerate(COURSE_SCANS):
        scan = simulate_scan(x_r, y_r, n_beams, sigma=sigma, seed=seed + i)
        written.append(str(write_scan_csv(out_dir / course_scan_name(x_r, y_r, n_beams), scan)))
    return {"files": len(written), "dir": str(out_dir), "paths": written, "sigma": sigma}


def course_scan_paths(scans_dir=None) -> list[Path]:
    """The committed scans, in the order of COURSE_SCANS."""
    scans_dir = Path(scans_dir) if scans_dir is not None else SCANS_DIR
    return [scans_dir / course_scan_name(*s) for s in COURSE_SCANS]
