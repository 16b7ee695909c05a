"""Judge extracted line segments against the known room (Problem 2 quality figures).

Three figures per scan, all against the exact geometry of `hw2lib.room.ROOM`:
- on_boundary: fraction of segments that lie within `tol` of a true boundary along their whole length;
- coverage: fraction of the boundary the scan really hits (every stretch between two neighbouring
  beams on the same element, also on a face that only two or three beams see) within `tol` of a segment;
- n_bridging: segments that are not within `tol` of one single object along their whole length.
"""

from dataclasses import dataclass

import numpy as np

from hw2lib.room import ROOM, Room, ray_cast


def point_segment_distance(points: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """(S, 2) points, (M, 4) segments -> (S, M) Euclidean distances."""
    a, b = segments[None, :, :2], segments[None, :, 2:]
    ab = b - a
    ap = points[:, None, :] - a
    t = np.clip(np.sum(ap * ab, axis=2) / np.maximum(np.sum(ab * ab, axis=2), 1e-18), 0.0, 1.0)
    return np.linalg.norm(ap - t[..., None] * ab, axis=2)


def element_distance(points: np.ndarray, room: Room = ROOM) -> np.ndarray:
    """(S, 2) points -> (S, E) distance to every boundary element (segments, then circle rims)."""
    d_seg = point_segment_distance(points, room.segments)
    d_circ = np.abs(np.linalg.norm(points[:, None, :] - room.circles[None, :, :2], axis=2) - room.circles[:, 2])
    return np.hstack([d_seg, d_circ])


def object_distance(points: np.ndarray, room: Room = ROOM) -> np.ndarray:
    """(S, 2) points -> (S, O) distance to every object's boundary (the nearest of its elements)."""
    d = element_distance(points, room)
    obj = room.element_object()
    out = np.full((len(points), len(room.object_names)), np.inf)
    np.minimum.at(out.T, obj, d.T)
    return out


def sample_segments(segend: np.ndarray, step: float = 0.01) -> tuple[np.ndarray, np.ndarray]:
    """Points every `step` metres along each segment (ends included) and the segment of each point."""
    length = np.hypot(segend[:, 2] - segend[:, 0], segend[:, 3] - segend[:, 1])
    counts = np.maximum(np.ceil(length / step).astype(int), 1) + 1
    owner = np.repeat(np.arange(len(segend)), counts)
    first = np.concatenate([[0], np.cumsum(counts)[:-1]])
    t = (np.arange(counts.sum()) - np.repeat(first, counts)) / np.repeat(counts - 1, counts)
    seg = segend[owner]
    return seg[:, :2] + t[:, None] * (seg[:, 2:] - seg[:, :2]), owner


@dataclass
class LineQuality:
    n_segments: int
    on_boundary: float          # fraction of segments within tol of a boundary along their length
    coverage: float             # fraction of the hit boundary length within tol of a segment
    n_bridging: int             # segments not within tol of one single object
    max_error: np.ndarray       # per segment: largest distance of its points to the nearest boundary
    hit_length: float           # metres of boundary the scan hits (counted elements only)
    bridging: np.ndarray        # per segment: True when it is not within tol of one single object

    def as_dict(self) -> dict:
        return {"n_segments": self.n_segments, "on_boundary": round(self.on_boundary, 4),
                "coverage": round(self.coverage, 4), "n_bridging": self.n_bridging,
                "max_error_m": round(float(self.max_error.max(initial=0.0)), 4),
                "hit_length_m": round(self.hit_length, 3)}


def hit_boundary_samples(x_r, y_r, theta, step: float = 0.01, room: Room = ROOM):
    """Sample the boundary pieces that the beams `theta` (room frame) from (x_r, y_r) really hit.

    A piece joins the true hit points of two neighbouring beams on the same element. Every such piece
    counts, also on a face that only two or three beams see (fewer than MIN_POINTS_PER_SEGMENT): a
    parameter set that loses such a face scores lower for it.
    Returns (S, 2) sample points and their (S,) weights in metres (summing to the hit length).
    """
    rho, element = ray_cast((x_r, y_r), theta, room)
    hits = np.stack([x_r + rho * np.cos(theta), y_r + rho * np.sin(theta)], axis=1)
    same = (element[:-1] == element[1:]) & (element[:-1] >= 0)
    starts, ends = hits[:-1][same], hits[1:][same]
    if len(starts) == 0:
        return np.zeros((0, 2)), np.zeros(0)
    points, owner = sample_segments(np.hstack([starts, ends]), step)
    length = np.hypot(*(ends - starts).T)
    n_per = np.bincount(owner, minlength=len(starts))
    return points, (length / n_per)[owner]


def assess_lines(segend: np.ndarray, x_r: float, y_r: float, theta: np.ndarray, tol: float = 0.05,
                 room: Room = ROOM) -> LineQuality:
    """The three quality figures of segments `segend` (room frame) from a scan at (x_r, y_r).

    `theta` are the room-frame angles of the scan's valid beams (with a robot heading of 0, the
    scan's own angles).
    """
    segend = np.asarray(segend, dtype=float).reshape(-1, 4)
    samples, owner = sample_segments(segend) if len(segend) else (np.zeros((0, 2)), np.zeros(0, int))
    d_obj = object_distance(samples, room)
    n = len(segend)
    max_error = np.zeros(n)
    if n:
        np.maximum.at(max_error, owner, d_obj.min(axis=1))
        worst_per_object = np.zeros((n, d_obj.shape[1]))
        np.maximum.at(worst_per_object, owner, d_obj)
        single_object = worst_per_object.min(axis=1) <= tol
    else:
        single_object = np.zeros(0, dtype=bool)

    hit_points, weight = hit_boundary_samples(x_r, y_r, np.asarray(theta), room=room)
    if len(hit_points) and n:
        covered = point_segment_distance(hit_points, segend).min(axis=1) <= tol
    else:
        covered = np.zeros(len(hit_points), dtype=bool)
    hit_length = float(weight.sum())
    return LineQuality(n, float(np.mean(max_error <= tol)) if n else 0.0,
                       float(weight[covered].sum() / hit_length) if hit_length else 0.0,
                       int((~single_object).sum()), max_error, hit_length, ~single_object)


def residual_sigma(lines, min_points: int = 8) -> float:
    """Range-noise estimate from a scan's own line fits, without ground truth.

    The residuals of a line fitted to n points shrink by sqrt((n - 2) / n) (two fitted parameters),
    so each is scaled back; the estimate is the robust std (1.4826 x MAD) over lines with at least
    `min_points` points.
    """
    x = lines.x_r + lines.rho * np.cos(lines.theta)
    y = lines.y_r + lines.rho * np.sin(lines.theta)
    res = [(x[i:j] * np.cos(a) + y[i:j] * np.sin(a) - r) * np.sqrt((j - i) / (j - i - 2))
           for (i, j), a, r in zip(lines.pointIdx, lines.alpha, lines.r, strict=True) if j - i >= min_points]
    if not res:
        return float("nan")
    res = np.concatenate(res)
    return float(1.4826 * np.median(np.abs(res - np.median(res))))


# ----------------------------------------------------------------------------------------------
# Real scans: no ground truth, so segments are judged against the returns themselves
# ----------------------------------------------------------------------------------------------

@dataclass
class ReturnsQuality:
    """Segments of a real scan against its own valid returns."""
    n_returns: int
    n_segments: int
    returns_on_segments: float   # fraction of valid returns within `near` of some segment
    unsupported: float           # fraction of segments with a stretch farther than `far` from every return
    n_unsupported: int
    worst_gap: np.ndarray        # per segment: the largest distance of its points to the nearest return

    def as_dict(self) -> dict:
        return {"n_returns": self.n_returns, "n_segments": self.n_segments,
                "returns_on_segments": round(self.returns_on_segments, 4),
                "unsupported_segments": round(self.unsupported, 4), "n_unsupported": self.n_unsupported}


def assess_against_returns(segend: np.ndarray, points: np.ndarray, near: float = 0.05, far: float = 0.15,
                           step: float = 0.01) -> ReturnsQuality:
    """How well segments `segend` (M, 4) explain the valid returns `points` (N, 2) of their scan.

    returns_on_segments: the fraction of the returns within `near` of a segment (what the lines
    explain). unsupported: the fraction of segments with a stretch (sampled every `step`) farther
    than `far` from every return: a segment that bridges a doorway, an occlusion gap or a run of
    invalid beams, where no return says there is a wall.
    """
    segend = np.asarray(segend, float).reshape(-1, 4)
    points = np.asarray(points, float).reshape(-1, 2)
    n, m = len(points), len(segend)
    if m == 0 or n == 0:
        return ReturnsQuality(n, m, 0.0, 0.0, 0, np.zeros(m))
    on = point_segment_distance(points, segend).min(axis=1) <= near
    samples, owner = sample_segments(segend, step)
    d = np.sqrt(((samples[:, None, :] - points[None, :, :]) ** 2).sum(axis=2)).min(axis=1)
    worst = np.zeros(m)
    np.maximum.at(worst, owner, d)
    bad = worst > far
    return ReturnsQuality(n, m, float(on.mean()), float(bad.mean()), int(bad.sum()), worst)


def scan_returns_quality(lines, near: float = 0.05, far: float = 0.15) -> ReturnsQuality:
    """`assess_against_returns` of a `ScanLines` against its own valid returns."""
    points = np.stack([lines.x_r + lines.rho * np.cos(lines.theta), lines.y_r + lines.rho * np.sin(lines.theta)],
                      axis=1)
    return assess_against_returns(lines.segend, points, near, far)


def summarise_returns_quality(qualities) -> dict:
    """The two real-scan figures over scans: the median share of returns on segments, and the share of
    all segments with an unsupported stretch."""
    n_seg = sum(q.n_segments for q in qualities)
    return {"n_scans": len(qualities),
            "median_returns_on_segments": float(np.median([q.returns_on_segments for q in qualities])),
            "unsupported_segments": sum(q.n_unsupported for q in qualities) / n_seg if n_seg else 0.0}
