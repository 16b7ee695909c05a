"""The CNN detection method for Problem 5's detector: Problem 4's retrained classifier, conv scheme.

Problem 4 (hw2lib.transfer) retrains a linear head on EfficientNet-Lite0's bottleneck; its
convolutional scheme applies that head to each cell of the 7x7 final feature grid, giving per-cell
class probabilities. The box is the most confident "stop_sign" cell (`box="cell"`, the default),
or the bounding box of the 8-connected cluster of cells above the threshold around it
(`box="cluster"`), scaled from the grid to the image; the score is that cell's probability.
Cells are ranked by the log-odds of "stop_sign" when the classifier gives logits (near the sign many
cells' probabilities round to 1.0), else by probability.

Why one cell by default: the distance comes from the lidar beams between the box's edges. A cell
is 43 px of a 300 px frame, so at the stop (0.5 m) the sign covers about two cells and its best cell
lies on it; a cluster spans 3-5 cells of which most is wall, and its distance never drops below
STOP_MIN_DIST (measured on the signs world: no stop at all).

The robot package reaches Problem 4 only here (the simulator never imports perception code).
"""

import numpy as np

from hw2lib.robot.detector import STOP_SIGN, Detection

CELL_THRESHOLD = 0.5


def grid_box(probabilities: np.ndarray, image_shape, threshold: float = CELL_THRESHOLD, ranking=None,
             box: str = "cell"):
    """(corners [ymin, xmin, ymax, xmax] in pixels, score) around the best cell, or None below threshold.

    `probabilities` is the (nH, nW) grid of one class; `ranking` (same shape, default the
    probabilities) orders the cells. Cell (i, j) covers rows i H/nH .. (i+1) H/nH - 1 and columns
    j W/nW .. (j+1) W/nW - 1 of an H x W image. `box`: "cell" (the best cell) or "cluster" (the
    8-connected cells above the threshold around it).
    """
    from scipy.ndimage import label

    p = np.asarray(probabilities, float)
    rank = p if ranking is None else np.asarray(ranking, float)
    best = np.unravel_index(np.argmax(np.where(p >= threshold, rank, -np.inf)), p.shape)
    if p[best] < threshold:
        return None
    if box == "cluster":
        clusters, _ = label(p >= threshold, structure=np.ones((3, 3)))
        rows, cols = np.nonzero(clusters == clusters[best])
    else:
        rows, cols = np.array([best[0]]), np.array([best[1]])
    (n_h, n_w), (H, W) = p.shape, image_shape[:2]
    corners = (rows.min() * H / n_h, cols.min() * W / n_w, (rows.max() + 1) * H / n_h - 1,
               (cols.max() + 1) * W / n_w - 1)
    return tuple(float(c) for c in corners), float(p[best])


def load_problem4_classifier(model=None):
    """Problem 4's retrained classifier (hw2lib.transfer.load_classifier), or a clear error saying why not."""
    try:
        from hw2lib.transfer import load_classifier
    except ImportError as err:
        raise ValueError("--detector cnn needs Problem 4's retrained classifier (hw2lib.transfer.load_classifier), "
                         f"which this tree does not have yet ({err}); use --detector color") from None
    try:
        return load_classifier(model)
    except ValueError as err:  # no model retrained yet, or not a model
        raise ValueError(f"--detector cnn: {err}") from None


def cnn_detector(model=None, threshold: float = CELL_THRESHOLD, classifier=None, box: str = "cell", threads: int = 2):
    """A detection function image -> Detection | None from Problem 4's classifier (conv scheme)."""
    import torch
    from scipy.special import expit

    from hw2lib.transfer.classifier import log_odds

    torch.set_num_threads(min(threads, torch.get_num_threads()))
    clf = classifier if classifier is not None else load_problem4_classifier(model)

    def detect(rgb: np.ndarray) -> Detection | None:
        labels = list(clf.labels)
        if STOP_SIGN not in labels:
            raise ValueError(f"the CNN's labels {labels} have no {STOP_SIGN!r}: retrain on the signs set")
        k = labels.index(STOP_SIGN)
        if hasattr(clf, "grid_logits"):
            ranking = log_odds(clf.grid_logits(rgb))[..., k]  # exact where p rounds to 1
            p = expit(ranking)
        else:
            probabilities, _ = clf.grid_probabilities(rgb)
            p, ranking = probabilities[..., k], None
        found = grid_box(p, rgb.shape, threshold, ranking, box)
        return None if found is None else Detection(found[0], found[1])

    detect.__name__ = "cnn"
    return detect
