"""Range scans for Problem 2: the `Scan` type, the course's scan CSV format and the course scans,
and two real-robot formats: CARMEN logs (FLASER lines) and sensor_msgs/LaserScan in a ROS 2 bag.

Scan CSV (the original course format): no header; the first row is the robot position `x_r,y_r`;
each further row is `theta,rho` with beam angle theta (rad) and range rho (m).

CARMEN log: text, one message per line; a scan line reads
    FLASER n r_1 ... r_n x y theta odom_x odom_y odom_theta timestamp hostname logger_timestamp
with the n beams spread evenly over 180 degrees from -90 (the robot's right) to +90 degrees (its
left), x forward, and x y theta the (corrected) robot pose. A beam without a return is written as
the log's largest value, so that value is the scans' range_max (a range at or beyond it is invalid).
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hw2lib import safe_io, validate
from hw2lib.paths import SCANS_DIR, regenerated_dir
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
    range_min: float = 0.0  # returns at or below are invalid
    range_max: float = np.inf  # returns at or beyond are invalid (a no-return value)
    beam_spacing: float | None = None  # rad between neighbouring beams; None: from theta

    def __post_init__(self):
        self.theta = np.asarray(self.theta, dtype=float)
        self.rho = np.asarray(self.rho, dtype=float)
        if self.theta.shape != self.rho.shape or self.theta.ndim != 1:
            raise ScanFormatError(f"{self.source}: theta and rho must be 1-D arrays of the same length, "
                                  f"got {self.theta.shape} and {self.rho.shape}")

    def __len__(self) -> int:
        return len(self.rho)

    def valid(self, range_min: float | None = None, range_max: float | None = None) -> np.ndarray:
        """Mask of usable returns: finite and range_min < rho < range_max (the scan's own limits
        unless given). NaN, inf, zero and negative ranges are never valid."""
        lo = self.range_min if range_min is None else range_min
        hi = self.range_max if range_max is None else range_max
        with np.errstate(invalid="ignore"):
            return np.isfinite(self.rho) & (self.rho > max(lo, 0.0)) & (self.rho < hi)

    @property
    def spacing(self) -> float:
        """The angle between neighbouring beams: `beam_spacing`, else the median step of theta."""
        if self.beam_spacing is not None:
            return float(self.beam_spacing)
        steps = np.abs(np.angle(np.exp(1j * np.diff(self.theta))))
        steps = steps[steps > 1e-12]
        return float(np.median(steps)) if steps.size else 0.0

    def points(self) -> np.ndarray:
        """(N, 2) hit points in the room frame."""
        return np.stack([self.x_r + self.rho * np.cos(self.theta),
                         self.y_r + self.rho * np.sin(self.theta)], axis=1)


class ScanFormatError(validate.InputError):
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


def _parse_rows(rows, path) -> np.ndarray:
    """(N, 2) floats of the numbered rows: numpy's parser at once (1e6 rows in about a second), and
    line by line only to name the first bad line."""
    if all(line.count(",") == 1 for _, line in rows):
        try:
            return np.array(",".join(line for _, line in rows).split(","), dtype=float).reshape(-1, 2)
        except ValueError:
            pass
    values = []
    for line_no, line in rows:
        fields = line.split(",")
        if len(fields) != 2:
            raise ScanFormatError(f"{path}, line {line_no}: expected two comma-separated numbers, "
                                  f"got {line.strip()!r}")
        values.append([_parse_float(f, path, line_no) for f in fields])
    return np.array(values)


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
    values = _parse_rows(rows, path)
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
    return safe_io.write_text(path, "\n".join(lines) + "\n")


def course_scan_name(x_r, y_r, n_beams) -> str:
    return f"rangeData_{x_r}_{y_r}_{n_beams}.csv"


GENERATOR_VERSION = 1  # bump when the simulated scans change: sets made by another version are stale


def write_course_scans(seed: int = 0, out_dir=None, sigma: float = COURSE_SIGMA) -> dict:
    """Generate the three scans of the original course into `out_dir` (default: the committed
    folder hw2lib/data/scans/ in a checkout, the user data folder in an installed copy).

    Scan i uses seed `seed + i`, so the same seed gives the same bytes. Arguments are checked
    first; the folder is written whole or not at all, with its manifest.json (hw2lib.safe_io).
    """
    validate.seed("write_course_scans", seed)
    if not (isinstance(sigma, (int, float)) and 0 <= sigma <= 1):
        raise validate.InputError(f"write_course_scans: sigma must be a range noise in metres in [0, 1], got {sigma!r}")
    out_dir = Path(out_dir) if out_dir is not None else regenerated_dir("scans")
    names = [course_scan_name(*s) for s in COURSE_SCANS]
    with safe_io.atomic_dir(out_dir, owned=names) as tmp:
        for i, ((x_r, y_r, n_beams), name) in enumerate(zip(COURSE_SCANS, names, strict=True)):
            write_scan_csv(tmp / name, simulate_scan(x_r, y_r, n_beams, sigma=sigma, seed=seed + i))
        safe_io.write_manifest(tmp, "scans", GENERATOR_VERSION, seed, {"sigma": sigma})
    written = [str(out_dir / name) for name in names]
    return {"files": len(written), "dir": str(out_dir), "paths": written, "sigma": sigma}


def course_scan_paths(scans_dir=None) -> list[Path]:
    """The committed scans, in the order of COURSE_SCANS."""
    scans_dir = Path(scans_dir) if scans_dir is not None else SCANS_DIR
    return [scans_dir / course_scan_name(*s) for s in COURSE_SCANS]


# ----------------------------------------------------------------------------------------------
# Real scans: CARMEN logs and ROS 2 bags
# ----------------------------------------------------------------------------------------------

NO_RETURN_FRACTION = 0.99  # a CARMEN range within 1% of the log's largest is a no-return


def carmen_beam_angles(n_beams: int) -> np.ndarray:
    """Robot-frame angles of a FLASER scan: n beams evenly from -pi/2 (right) to +pi/2 (left)."""
    return np.linspace(-np.pi / 2, np.pi / 2, n_beams)


def _open_text(path: Path):
    import gzip

    if path.suffix == ".gz":
        return gzip.open(path, "rt", encoding="utf-8", errors="replace")
    return path.open(encoding="utf-8", errors="replace")


def _flaser_fields(fields, path, line_no):
    """(ranges, (x, y, theta)) of one FLASER line's fields; ScanFormatError naming file and line."""
    where = f"{path}, line {line_no}"
    try:
        n = int(fields[1])
        values = np.array(fields[2:2 + n + 3], float)
    except (IndexError, ValueError):
        raise ScanFormatError(f"{where}: a FLASER line needs a beam count, that many ranges and a pose "
                              "x y theta") from None
    if n < 2 or len(values) != n + 3:
        raise ScanFormatError(f"{where}: FLASER says {fields[1]} beams but carries {max(len(values) - 3, 0)} "
                              "ranges and a pose")
    return values[:n], values[n:n + 3]


def read_carmen_log(path, every: int = 1, limit: int | None = None) -> list[Scan]:
    """The FLASER scans of a CARMEN log (plain or .gz), every `every`-th one, at most `limit`.

    Each scan is in the log's world frame: (x_r, y_r) the robot position, theta = beam angle + the
    robot heading. Its range_max is NO_RETURN_FRACTION of the largest range in the whole log (the
    log's no-return value: 81.91, 51.16, 51.1 or 32.767 m), so those beams are invalid, and so are
    the no-returns a few centimetres below it (51.15 and 51.14 m in Edmonton, 51.05 m in FHW, 32.763
    and 32.759 m in Orebro: thousands of beams each, no wall that far); beam_spacing is pi / (n - 1).
    Other lines (PARAM, ODOM, NEFF, # comments) are skipped.
    """
    path = Path(path)
    if every < 1:
        raise ScanFormatError(f"{path}: every must be a positive number of scans, got {every}")
    if not path.is_file():
        raise ScanFormatError(f"{path}: no such CARMEN log")
    raw = []
    try:
        with _open_text(path) as f:
            k = 0
            for line_no, line in enumerate(f, 1):
                if not line.startswith("FLASER"):
                    continue
                if k % every == 0:
                    raw.append(_flaser_fields(line.split(), path, line_no))
                k += 1
                if limit is not None and len(raw) >= limit:
                    break
    except (OSError, EOFError) as err:
        raise ScanFormatError(f"{path}: cannot read the log ({err})") from None
    if not raw:
        raise ScanFormatError(f"{path}: no FLASER lines; not a CARMEN laser log?")
    log_max = max(float(np.max(r)) for r, _ in raw)
    range_max = NO_RETURN_FRACTION * log_max
    scans = []
    for i, (ranges, (x, y, heading)) in enumerate(raw):
        theta = carmen_beam_angles(len(ranges)) + heading
        scans.append(Scan(x, y, theta, ranges, source=f"{path.name} scan {i * every}", range_max=range_max,
                          beam_spacing=np.pi / (len(ranges) - 1)))
    return scans


def read_laserscan_bag(path, topic: str = "/scan", every: int = 1, limit: int | None = None) -> list[Scan]:
    """The sensor_msgs/LaserScan messages on `topic` of a ROS 2 bag directory (what `hw2 sim --bag`
    records), every `every`-th one, at most `limit`: robot-frame scans (x_r = y_r = 0, theta =
    angle_min + i angle_increment) with the message's range_min, range_max and angle_increment."""
    from rosbags.highlevel import AnyReader

    path = Path(path)
    if not path.exists():
        raise ScanFormatError(f"{path}: no such bag")
    try:
        reader = AnyReader([path])
        reader.open()
    except Exception as err:  # rosbags raises its own types for every kind of broken bag
        raise ScanFormatError(f"{path}: not a readable ROS 2 bag ({err})") from None
    try:
        conns = [c for c in reader.connections if c.topic == topic]
        if not conns:
            found = ", ".join(sorted({f"{c.topic} ({c.msgtype})" for c in reader.connections})) or "none"
            raise ScanFormatError(f"{path}: no topic {topic}; topics: {found}")
        if conns[0].msgtype != "sensor_msgs/msg/LaserScan":
            raise ScanFormatError(f"{path}: {topic} carries {conns[0].msgtype}, not sensor_msgs/msg/LaserScan")
        scans = []
        for k, (conn, t_ns, raw) in enumerate(reader.messages(connections=conns)):
            if k % every:
                continue
            msg = reader.deserialize(raw, conn.msgtype)
            rho = np.asarray(msg.ranges, float)
            theta = msg.angle_min + msg.angle_increment * np.arange(len(rho))
            scans.append(Scan(0.0, 0.0, theta, rho, source=f"{path.name}{topic} t={t_ns * 1e-9:.2f}s",
                              range_min=float(msg.range_min), range_max=float(msg.range_max),
                              beam_spacing=abs(float(msg.angle_increment))))
            if limit is not None and len(scans) >= limit:
                break
    finally:
        reader.close()
    if not scans:
        raise ScanFormatError(f"{path}: {topic} has no messages")
    return scans
