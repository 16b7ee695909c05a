"""Problem 4 student file: detection with the retrained classifier, and saliency maps.

Three ways to ask "where in the image is each class?" (the handout's parts (iv)-(vi)):

* brute force: split the image into nH x nW cells, cut a window around each cell (the cell padded by
  half a cell on every side, the image edge-replicated beyond its border), resize every window to
  224 x 224 and classify all of them in one batch: nH nW forward passes;
* convolutional: one forward pass; the final feature grid (7 x 7 x 1280) holds one 1280-d feature per
  image region, and the final layer applied to each cell classifies that region (the whole-image
  bottleneck is the mean of these cells, so the whole-image logits are the mean of the cell logits);
* saliency (Simonyan, Vedaldi & Zisserman 2013, Sec. 3.1): the gradient w = dS_c/dI of the top class
  score S_c (its logit) with respect to the input image I; the map M_ij = max_c |w_ijc| over colour
  channels c.
"""

import time

import cv2
import numpy as np
import torch

from hw2lib.transfer import backbone
from hw2lib.transfer.classifier import Classifier

SCHEMES = ("brute", "conv", "saliency")
BATCH = 16


def brute_force_windows(image: np.ndarray, nH: int = 8, nW: int = 8) -> np.ndarray:
    """(nH * nW, 224, 224, 3) windows in row-major cell order: cell (i, j) padded by half a cell each side."""
    ### BEGIN SOLUTION [P4 (iv) windows] cut the nH x nW padded windows, each resized to 224 x 224
    H, W = image.shape[:2]
    ch, cw = H / nH, W / nW
    pad_y, pad_x = int(np.ceil(ch / 2)), int(np.ceil(cw / 2))
    padded = cv2.copyMakeBorder(image, pad_y, pad_y, pad_x, pad_x, cv2.BORDER_REPLICATE)
    size = backbone.INPUT_SIZE
    windows = []
    for i in range(nH):
        for j in range(nW):
            y0, x0 = int(round(i * ch)), int(round(j * cw))  # in padded coordinates: the cell minus half a cell
            y1, x1 = int(round((i + 1) * ch)) + 2 * pad_y, int(round((j + 1) * cw)) + 2 * pad_x
            windows.append(cv2.resize(padded[y0:y1, x0:x1], (size, size), interpolation=cv2.INTER_AREA))
    return np.stack(windows)
    ### END SOLUTION


def brute_force_classification(clf: Classifier, image: np.ndarray, nH: int = 8, nW: int = 8) -> np.ndarray:
    """(nH, nW, n_labels) class probabilities of each padded window, the windows batched through the network."""
    ### BEGIN SOLUTION [P4 (iv) brute force] classify the windows in batches, return (nH, nW, n_labels)
    windows = brute_force_windows(image, nH, nW)
    probs = np.concatenate([clf.probabilities(list(windows[k:k + BATCH])) for k in range(0, len(windows), BATCH)])
    return probs.reshape(nH, nW, -1)
    ### END SOLUTION


def convolutional_classification(clf: Classifier, image: np.ndarray) -> np.ndarray:
    """(7, 7, n_labels): one forward pass, the final layer on each cell of the final feature grid."""
    return clf.grid_probabilities(image)[0]


def saliency_map(clf: Classifier, image: np.ndarray) -> tuple[np.ndarray, int]:
    """(M, c): M (224, 224) = max over colour channels of |dS_c / dI| for the top class c (Simonyan Sec. 3.1)."""
    ### BEGIN SOLUTION [P4 (vi) saliency] M = max over channels of |d(top logit)/d(input)|; return (M, c)
    x = backbone.to_input(image).requires_grad_(True)
    scores = clf.logits_of_features(clf.net.bottleneck(x))[0]
    c = int(scores.argmax())
    scores[c].backward()
    return x.grad[0].abs().amax(dim=0).numpy(), c
    ### END SOLUTION


def detect(clf: Classifier, image: np.ndarray, scheme: str, nH: int = 8, nW: int = 8) -> dict:
    """Run one scheme on an image, timed after a warm-up pass: the figures `hw2 detect --json` prints."""
    if scheme not in SCHEMES:
        raise ValueError(f"scheme {scheme!r}: expected one of {', '.join(SCHEMES)}")
    with torch.inference_mode():
        clf.net.bottleneck(torch.zeros(1, 3, backbone.INPUT_SIZE, backbone.INPUT_SIZE))  # warm-up
    start = time.perf_counter()
    if scheme == "brute":
        probs = brute_force_classification(clf, image, nH, nW)
    elif scheme == "conv":
        probs = convolutional_classification(clf, image)
    else:
        saliency, c = saliency_map(clf, image)
    seconds = time.perf_counter() - start
    if scheme == "saliency":
        whole = clf.probabilities(image)[0]
        return {"scheme": scheme, "grid": list(saliency.shape), "probabilities": whole.tolist(),
                "labels": clf.labels, "top_label": clf.labels[c], "seconds": seconds, "saliency": saliency}
    whole = clf.probabilities(image)[0]
    return {"scheme": scheme, "grid": list(probs.shape[:2]), "probabilities": probs.tolist(), "labels": clf.labels,
            "top_label": clf.labels[int(whole.argmax())], "seconds": seconds}


def cell_box(i: int, j: int, grid, shape) -> tuple[float, float, float, float]:
    """[xmin, ymin, xmax, ymax] (pixels) of cell (i, j) of an nH x nW grid over an image of `shape`."""
    nH, nW = grid
    H, W = shape[:2]
    return j * W / nW, i * H / nH, (j + 1) * W / nW, (i + 1) * H / nH


def hit(probs: np.ndarray, k: int, box, shape) -> bool:
    """Whether the cell of highest probability of class k overlaps the object's box [xmin, ymin, xmax, ymax]."""
    i, j = np.unravel_index(np.argmax(probs[..., k]), probs.shape[:2])
    x0, y0, x1, y1 = cell_box(i, j, probs.shape[:2], shape)
    return bool(x0 < box[2] and box[0] < x1 and y0 < box[3] and box[1] < y1)
