"""The 10 m room of Problem 2 (and of the simulator's room world) as exact geometry, and a
vectorised 2-D ray caster.

The room is line segments (walls, box edges, the rotated box) and circles (round obstacles, table
legs), from the original course. Every boundary element belongs to one named object, so a line
extractor's output can be judged against the truth (`hw2lib.lines.quality`).
"""

from dataclasses import dataclass, field

import numpy as np

ROOM_SIZE = 10.0


# Axis-aligned boxes [x, y, w, h] (lower-left corner, width, height), from the original course.
BOXES = np.array([[0.5, 7, 1, 1], [2, 8.5, 1, 1], [3.5, 7, 1, 1], [2, 5.5, 1, 1], [1, 0, 2, 0.5],
                  [4, 0, 2, 0.5], [8.9, 1.25, 1, 4], [7.5, 0.1, 1, 1], [7.5, 5.4, 1, 1]])


# Round obstacles and the four table legs [x, y, r]; the table top is above the lidar plane.
CIRCLES = np.array([[2.5, 7.5, 0.75], [6, 9.3, 0.5], [9.3, 0.6, 0.4], [9.3, 5.9, 0.4],
                    [3, 2, 0.1], [3, 3, 0.1], [5.5, 2, 0.1], [5.5, 3, 0.1]])


ROTATED_BOX = np.array([[6.5792, 8.5150], [9.2104, 7.5574], [9.6208, 8.6850], [6.9896, 9.6426]])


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

    def element_object(self) -> np.ndarray:
        """The object of every boundary element: the segments first, then the circles."""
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
