"""The CNN method's box from a 7x7 grid (with a stand-in classifier: no network needed)."""

import numpy as np
import pytest

from hw2lib.robot.stop_sign.cnn import cnn_detector, grid_box


def test_grid_box_is_the_best_cell_or_its_cluster_in_pixels():
    p = np.zeros((7, 7))
    p[3, 4], p[3, 5], p[2, 5] = 0.9, 0.95, 0.6
    corners, score = grid_box(p, (300, 300, 3))
    cell = 300 / 7
    assert score == 0.95
    assert corners == pytest.approx((3 * cell, 5 * cell, 4 * cell - 1, 6 * cell - 1))
    corners, _ = grid_box(p, (300, 300, 3), box="cluster")
    assert corners == pytest.approx((2 * cell, 4 * cell, 4 * cell - 1, 6 * cell - 1))
    assert grid_box(p * 0.4, (300, 300, 3)) is None  # nothing above the threshold


class Stand_in:
    """A classifier with the API of hw2lib.transfer's: labels, grid_probabilities (and grid_logits)."""

    labels = ["neg", "pedestrian", "stop_sign"]

    def __init__(self, logits):
        self.logits = logits

    def grid_logits(self, rgb):
        return self.logits

    def grid_probabilities(self, rgb):
        e = np.exp(self.logits - self.logits.max(axis=-1, keepdims=True))
        return e / e.sum(axis=-1, keepdims=True), self.labels


def test_cnn_detector_ranks_saturated_cells_by_log_odds():
    logits = np.zeros((7, 7, 3))
    logits[..., 2] = -5.0
    logits[1, 1, 2], logits[4, 6, 2] = 60.0, 80.0  # both round to probability 1.0; (4, 6) is surer
    found = cnn_detector(classifier=Stand_in(logits))(np.zeros((140, 70, 3), np.uint8))
    assert found.score == pytest.approx(1.0) and found.name == "stop_sign"
    assert found.corners == pytest.approx((4 * 20, 6 * 10, 5 * 20 - 1, 7 * 10 - 1))
    clf = Stand_in(logits)
    del Stand_in.grid_logits  # probabilities only: the first saturated cell wins
    try:
        found = cnn_detector(classifier=clf)(np.zeros((140, 70, 3), np.uint8))
        assert found.corners == pytest.approx((20, 10, 39, 19))
    finally:
        Stand_in.grid_logits = lambda self, rgb: self.logits
