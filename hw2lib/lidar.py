"""The 10 m room of Problem 2, a vectorised 2-D lidar ray caster, and the range-scan CSV format.

The room is exact geometry: line segments (walls, box edges, the rotated box) and circles (round
obstacles, table legs). Every boundary element belongs to one named object, so a line extractor's
output can be judged against the truth (`hw2lib.line_quality`).

Scan CSV (the original course format): no header; the first row is the robot position `x_r,y_r`;
each further row is `theta,rho` with beam angle theta (rad) and range rho (m).
"""

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hw2lib.paths import SCANS_DIR

ROOM_SIZE = 10.0
# Axis-aligned boxes [x, y, w, h] (lower-left corner, width, height), from the original course.
BOXES = np.array([[0.5, 7, 1, 1], [2, 8.5, 1, 1], [3.5, 7, 1, 1], [2, 5.5, 1, 1], [1, 0, 2, 0.5],
                  [4, 0, 2, 0.5], [8.9, 1.25, 1, 4], [7.5, 0.1, 1, 1], [7.5, 5.4, 1, 1]])
# Round obstacles and the four table legs [x, y, r]; the table top is above the lidar plane.
CIRCLES = np.array([[2.5, 7.5, 0.75], [6, 9.3, 0.5], [9.3, 0.6, 0.4], [9.3, 5.9, 0.4],
                    [3, 2, 0.1], [3, 3, 0.1], [5.5, 2, 0.1], [5.5, 3, 0.1]])
ROTATED_BOX = np.array([[6.5792, 8.5150], [9.2104, 7.5574], [9.6208, 8.6850], [6.9896, 9.6426]])

# The original course's scans: (x_r, y_r, number of beams).
COURSE_SCANS = [(4, 9, 360), (5, 5, 180), (7, 2, 90)]
# Range noise of the original scans, estimated from their line-fit residuals (see the P2 notebook).
COURSE_SIGMA = 0.005


def room_boxes() -> list[list[float]]:
    """The axis-aligned boxes as [x, y, w, h] lists."""
    return BOXES.tolist()


def room_circles() -> np.ndarray:
    """The circles as a (K, 3) array of x, y, r."""
    return CIRCLES.copy()


def _polygon_edges(corners: np.ndarray) -> np.ndarray:
    """Closed polygon (P, 2) -> its P edges as (P, 4) rows x1, y1, x2, y2."""
    return np.hstack([corners, np.roll(corners, -1, axis=0)])


def _box_corners(x, y, w, h) -> np.ndarray:
    return np.array([[x, y], [x + w, y], [x + w, y + h], [x, y + h]], dtype=float)


@dataclass(frozen=True)
class Room:
    """Boundary geometry: `segments` (M, 4) x1, y1, x2, y2 and `circles` (K, 3) x, y, r.

    `segment_object[m]` and `circle_object[k]` index `object_names`.
    """

    segments: np.ndarray
    segment_object: np.ndarray
    circles: np.ndarray
    circle_object: np.ndarray
    object_names: list = field(default_factory=list)

    @property
    def n_elements(self) -> int:
        """Boundary elements: the segments first, then the circles."""
        return len(self.segments) + len(self.circles)

    def element_object(self) -> np.ndarray:
        return np.concatenate([self.segment_object, self.circle_object])


def make_room() -> Room:
    """The 10 m x 10 m room of the original course as exact geometry."""
    s = ROOM_SIZE
    segments = [np.array([[0, 0, s, 0]]), np.array([[s, 0, s, s]]), np.array([[s, s, 0, s]]),
                np.array([[0, s, 0, 0]])]
    names = ["wall y=0", "wall x=10", "wall y=10", "wall x=0"]
    for box in BOXES:
        segments.append(_polygon_edges(_box_corners(*box)))
        names.append(f"box {box.tolist()}")
    segments.append(_polygon_edges(ROTATED_BOX))
    names.append("rotated box")
    segment_object = np.concatenate([np.full(len(seg), i) for i, seg in enumerate(segments)])
    circle_object = np.arange(len(CIRCLES)) + len(segments)
    names += [f"circle {c.tolist()}" for c in CIRCLES]
    return Room(np.vstack(segments).astype(float), segment_object, CIRCLES.astype(float), circle_object,
                names)


ROOM = make_room()


def ray_cast(origin_xy, theta, room: Room = ROOM) -> tuple[np.ndarray, np.ndarray]:
    """Cast rays from `origin_xy` at world angles `theta` (N,) against every boundary at once.

    Returns (rho, element): the distance to the first hit (np.inf where nothing is hit) and the
    index of the boundary element hit (segments first, then circles; -1 where nothing is hit).
    """
    o = np.asarray(origin_xy, dtype=float)
    theta = np.asarray(theta, dtype=float)
    d = np.stack([np.cos(theta), np.sin(theta)], axis=1)[:, None, :]  # (N, 1, 2)

    # Segments p + s e, s in [0, 1]:  o + t d = p + s e  solved with 2-D cross products.
    p = room.segments[None, :, :2]
    e = room.segments[None, :, 2:] - p
    op = p - o
    denom = d[..., 0] * e[..., 1] - d[..., 1] * e[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (op[..., 0] * e[..., 1] - op[..., 1] * e[..., 0]) / denom
        s = (op[..., 0] * d[..., 1] - op[..., 1] * d[..., 0]) / denom
    t_seg = np.where((np.abs(denom) > 1e-12) & (s >= 0) & (s <= 1) & (t > 0), t, np.inf)

    # Circles |o + t d - c| = r:  t^2 + 2 b t + c0 = 0 with b = d.(o - c), c0 = |o - c|^2 - r^2.
    oc = o - room.circles[None, :, :2]
    b = np.sum(d * oc, axis=2)
    c0 = np.sum(oc**2, axis=2) - room.circles[None, :, 2] ** 2
    disc = b**2 - c0
    root = np.sqrt(np.maximum(disc, 0.0))
    t_near, t_far = -b - root, -b + root
    t_circ = np.where(t_near > 0, t_near, np.where(t_far > 0, t_far, np.inf))
    t_circ = np.where(disc >= 0, t_circ, np.inf)

    t_all = np.concatenate([t_seg, t_circ], axis=1)
    element = np.argmin(t_all, axis=1)
    rho = t_all[np.arange(len(theta)), element]
    return rho, np.where(np.isfinite(rho), element, -1)


def cast_scan(pose_xy, theta, room: Room = ROOM) -> np.ndarray:
    """Noise-free ranges from `pose_xy` along world angles `theta`; np.inf where nothing is hit."""
    return ray_cast(pose_xy, theta, room)[0]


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
