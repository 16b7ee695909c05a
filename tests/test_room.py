"""hw2lib.room: the course's room as exact geometry and its 2-D ray caster, against an independent
ray-marching reference and hand-computed hits."""

import numpy as np
import pytest

from hw2lib import room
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
    theta = 2 * np.pi * np.arange(72) / 72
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
