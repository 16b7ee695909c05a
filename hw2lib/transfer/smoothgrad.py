"""SmoothGrad on top of a gradient saliency function, and how much of a map falls in an object's box.

SmoothGrad (Smilkov, Thorat, Kim, Viegas & Wattenberg 2017, "SmoothGrad: removing noise by adding
noise", arXiv:1706.03825) averages a saliency map over noisy copies of the image,

    M_hat(x) = 1/n sum_k M(x + eps_k),   eps_k ~ N(0, sigma^2),  sigma = noise_level * (max(x) - min(x)),

which cancels the pixel-to-pixel fluctuation of the raw gradient (Simonyan et al. 2013) and keeps
what is stable under small perturbations: the regions the score depends on. The paper's settings:
noise level 10-20 %, about 50 samples. `smoothgrad` takes the saliency function as an argument
(the student's `saliency_map(clf, image) -> (M, c)`), so it averages exactly that function.

`class_view(clf, label)` is the classifier restricted to one class's logit: its top class is always
`label`, so a saliency function of the top class gives that class's map (the stop sign's in a scene
that also holds a pedestrian). `in_box_ratio` is the share of the map's mass inside a box divided by
the box's share of the image: 1 for a map spread evenly, higher when the map sits on the object.
"""

import cv2
import numpy as np

from hw2lib.transfer.classifier import Classifier

NOISE_LEVEL = 0.15  # sigma as a share of the image's value range
SAMPLES = 30


def class_view(clf: Classifier, label: str) -> Classifier:
    """The classifier with only `label`'s logit (its column of the final layer): that class is the top one."""
    k = clf.labels.index(label)
    view = Classifier.__new__(Classifier)
    view.W, view.b, view.labels, view.path, view.net = clf.W[:, k:k + 1], clf.b[k:k + 1], [label], clf.path, clf.net
    return view


def noisy_copies(image: np.ndarray, n: int, noise_level: float = NOISE_LEVEL, seed: int = 0) -> np.ndarray:
    """(n, H, W, 3) uint8: the image plus Gaussian noise of sigma = noise_level * its value range, clipped."""
    image = np.asarray(image)
    sigma = noise_level * float(int(image.max()) - int(image.min()))
    noise = np.random.default_rng(seed).normal(0.0, sigma, (n, *image.shape))
    return np.clip(np.rint(image[None].astype(np.float64) + noise), 0, 255).astype(np.uint8)


def smoothgrad(saliency_fn, clf: Classifier, image: np.ndarray, n: int = SAMPLES,
               noise_level: float = NOISE_LEVEL, seed: int = 0) -> np.ndarray:
    """The mean of saliency_fn(clf, noisy image)[0] over n noisy copies of the image (SmoothGrad)."""
    copies = noisy_copies(image, n, noise_level, seed)
    return np.mean([np.asarray(saliency_fn(clf, copy)[0], dtype=np.float64) for copy in copies], axis=0)


def box_share(box, shape) -> float:
    """Share of an image of `shape` (H, W, ...) covered by box [xmin, ymin, xmax, ymax] (pixels, clipped)."""
    H, W = shape[:2]
    x0, y0, x1, y1 = np.clip(box[0], 0, W), np.clip(box[1], 0, H), np.clip(box[2], 0, W), np.clip(box[3], 0, H)
    return float(max(x1 - x0, 0) * max(y1 - y0, 0) / (H * W))


def box_mask(box, shape) -> np.ndarray:
    """(H, W) bool: the pixels whose centres lie inside box [xmin, ymin, xmax, ymax] (pixel edges at integers)."""
    H, W = shape[:2]
    cols, rows = np.arange(W) + 0.5, np.arange(H) + 0.5
    inside_x = (cols >= box[0]) & (cols < box[2])
    inside_y = (rows >= box[1]) & (rows < box[3])
    return inside_y[:, None] & inside_x[None, :]


def in_box_ratio(saliency: np.ndarray, box, image_shape) -> float:
    """(share of the map's mass inside the box) / (the box's share of the image), the map resized to the image."""
    H, W = image_shape[:2]
    resized = np.maximum(cv2.resize(np.asarray(saliency, np.float32), (W, H), interpolation=cv2.INTER_LINEAR), 0)
    mask = box_mask(box, image_shape)
    total = float(resized.sum())
    if total <= 0 or not mask.any():
        return float("nan")
    return float(resized[mask].sum() / total) / float(mask.mean())
