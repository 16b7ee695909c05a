"""Fixtures shared by the Problem 1 tests (the committed set's `truth` and `detections` are in
tests/conftest.py)."""

import pytest

from hw2lib import calibration as cal

N_COLS, N_ROWS, SQUARE = 7, 9, 0.0205


@pytest.fixture(scope="session")
def calibration(detections):
    """`calibrate` on the corners detected in the committed synthetic set."""
    return cal.calibrate(detections.corners, N_COLS, N_ROWS, SQUARE, detections.image_size)


@pytest.fixture(scope="session")
def grid():
    """The world corner grid (X, Y) of the committed 7 x 9, 20.5 mm boards."""
    return cal.genCornerCoordinates(N_COLS, N_ROWS, SQUARE)
