"""The CNN detection method for Problem 5's detector: Problem 4's retrained classifier, conv scheme.

Problem 4 (hw2lib.transfer) retrains a linear head on EfficientNet-Lite0's bottleneck; its
convolutional scheme applies that head to each cell of the 7x7 final feature grid, giving per-cell
class probabilities. The box is the bounding box of the grid cells around the most confident
"stop_sign" cell whose probability is above a threshold (the 8-connected cluster of such cells),
scaled from the grid to the image; the score is that cell's probability.

The robot package reaches Problem 4 only here (the simulator never imports perception code).
"""

import numpy as np

from hw2lib.robot.detector import STOP_SIGN, Detection

CELL_THRESHOLD = 0.5


def grid_box(probabilities: np.ndarray, image_shape, threshold: float = CELL_THRESHOLD):
    """(corners [ymin, xmin, ymax, xmax] in pixels, score) of the cell cluster around the best cell, or None.

    `probabilities` is the (nH, nW) grid of one class; cell (i, j) covers rows i H/nH .. (i+1) H/nH - 1
    and columns j W/nW .. (j+1) W/nW - 1 of an H x W image.
    """
    from scipy.ndimage import label

    p = np.asarray(probabilities, float)
    best = np.unravel_index(np.argmax(p), p.shape)
    if p[best] < threshold:
        return None
    clusters, _ = label(p >= threshold, structure=np.ones((3, 3)))
    rows, cols = np.nonzero(clusters == clusters[best])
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
    return load_classifier(model) if model is not None else load_classifier()


def cnn_detector(model=None, threshold: float = CELL_THRESHOLD, classifier=None):
    """A detection function image -> Detection | None from Problem 4's classifier (conv scheme)."""
    clf = classifier if classifier is not None else load_problem4_classifier(model)

    def detect(rgb: np.ndarray) -> Detection | None:
        probabilities, labels = clf.grid_probabilities(rgb)
        labels = list(labels)
        if STOP_SIGN not in labels:
            raise ValueError(f"the CNN's labels {labels} have no {STOP_SIGN!r}: retrain on the signs set")
        found = grid_box(probabilities[..., labels.index(STOP_SIGN)], rgb.shape, threshold)
        return None if found is None else Detection(found[0], found[1])

    detect.__name__ = "cnn"
    return detect
