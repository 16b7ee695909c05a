"""A retrained classifier (frozen EfficientNet-Lite0 + the final layer) and `hw2 classify`.

The API Problem 5's CNN detector node uses (through hw2lib.robot):

    from hw2lib.transfer import load_classifier
    clf = load_classifier()                 # the last model `hw2 retrain` saved (or a model folder)
    clf.labels                              # e.g. ['neg', 'pedestrian', 'stop_sign']
    p = clf.probabilities(images)           # (N, n_labels) softmax of whole images (RGB uint8)
    grid, labels = clf.grid_probabilities(image_rgb)   # (7, 7, n_labels): the final layer on each cell

`grid_probabilities` is the convolutional detector of the handout: one forward pass, the linear
final layer applied to every cell of the 7x7 final feature grid (cell (i, j) covers rows
i*H/7..(i+1)*H/7 and columns j*W/7..(j+1)*W/7 of the image).
"""

import time
from pathlib import Path

import numpy as np
import torch

from hw2lib.transfer import backbone
from hw2lib.transfer import bottlenecks as bn
from hw2lib.transfer.images import DatasetError, label_folders
from hw2lib.transfer.retrain import DEFAULT_MODEL_DIR, LAST_MODEL


class ModelError(ValueError):
    """A model folder that is missing or not a retrained model; the message names it."""


def default_model_dir() -> Path:
    """The last model `hw2 retrain` saved, else the default folder."""
    if LAST_MODEL.exists():
        path = Path(LAST_MODEL.read_text().strip())
        if (path / "head.pt").exists():
            return path
    return DEFAULT_MODEL_DIR


class Classifier:
    """Backbone + final layer (W, b) over `labels`."""

    def __init__(self, W: torch.Tensor, b: torch.Tensor, labels: list[str], path: Path | None = None):
        self.W, self.b, self.labels, self.path = W.float(), b.float(), list(labels), path
        self.net = backbone.load_backbone()

    def logits_of_features(self, features: torch.Tensor) -> torch.Tensor:
        """Final layer on (..., 1280) features."""
        return features @ self.W + self.b

    def probabilities(self, images) -> np.ndarray:
        """(N, n_labels) softmax probabilities (float64) of RGB uint8 images (one array or a list)."""
        feats = torch.from_numpy(bn.compute(images if isinstance(images, list) else [images]))
        return softmax64(self.logits_of_features(feats))

    def probabilities_of_files(self, paths, progress: bool = False) -> np.ndarray:
        """Like `probabilities`, through the bottleneck cache."""
        feats = torch.from_numpy(bn.bottlenecks(paths, progress=progress, desc="classify"))
        return softmax64(self.logits_of_features(feats))

    def grid_logits(self, image_rgb: np.ndarray) -> torch.Tensor:
        """(7, 7, n_labels) final-layer logits on each cell of the final feature grid (one forward pass)."""
        with torch.inference_mode():
            grid = self.net.grid(backbone.to_input(image_rgb))[0]  # (1280, 7, 7)
            return self.logits_of_features(grid.permute(1, 2, 0))

    def grid_probabilities(self, image_rgb: np.ndarray) -> tuple[np.ndarray, list[str]]:
        """((7, 7, n_labels) softmax per cell (float64), labels): the convolutional 7x7 classification of one image."""
        return softmax64(self.grid_logits(image_rgb)), self.labels

    def grid_log_odds(self, image_rgb: np.ndarray) -> np.ndarray:
        """(7, 7, n_labels) log-odds per cell and class (`log_odds`)."""
        return log_odds(self.grid_logits(image_rgb))


def log_odds(logits) -> np.ndarray:
    """(..., n) log(p_c / (1 - p_c)) of every class c of softmax(logits) over the last axis, as
    logit_c - logsumexp(the other logits): monotone in p_c, and exact where p_c rounds to 1.0 (even in
    float64 beyond ~37 nats), so it ranks the confident cells that probabilities would tie."""
    z = np.asarray(logits, float)
    return np.stack([z[..., c] - np.logaddexp.reduce(np.delete(z, c, axis=-1), axis=-1)
                     for c in range(z.shape[-1])], axis=-1)


def softmax64(logits: torch.Tensor) -> np.ndarray:
    """Softmax over the last axis in float64 (float32 rounds confident cells to exactly 1.0, so they tie)."""
    return torch.softmax(logits.double(), dim=-1).numpy()


def load_classifier(path=None) -> Classifier:
    """A retrained classifier from a model folder (head.pt + labels.txt); default: the last one retrained."""
    path = Path(path) if path else default_model_dir()
    head = path / "head.pt" if path.is_dir() else path
    if not head.exists():
        raise ModelError(f"{path}: no retrained model there (head.pt); run `hw2 retrain --image_dir DIR "
                         f"--model {path}` first")
    try:
        state = torch.load(head, map_location="cpu", weights_only=True)
        W, b, labels = state["W"], state["b"], state["labels"]
    except Exception as err:  # a corrupt or foreign file
        raise ModelError(f"{head}: not a retrained model ({str(err).splitlines()[0][:200] if str(err) else err!r})") \
            from None
    check_head(W, b, labels, head)
    if state.get("model_key") not in (None, bn.model_key()):
        raise ModelError(f"{head}: trained on another backbone ({state['model_key']}, this one is "
                         f"{bn.model_key()}); retrain it")
    return Classifier(W, b, labels, head.parent)


def check_head(W, b, labels, where) -> None:
    """ModelError naming `where` unless W is (1280, n), b (n,), labels n unique non-empty strings and W, b
    finite: what a head must be to be saved or loaded."""
    dim = backbone.BOTTLENECK_DIM
    if not (isinstance(W, torch.Tensor) and isinstance(b, torch.Tensor)):
        raise ModelError(f"{where}: W and b must be tensors, got {type(W).__name__} and {type(b).__name__}")
    if not isinstance(labels, (list, tuple)) or not all(isinstance(x, str) and x for x in labels):
        raise ModelError(f"{where}: labels must be a list of non-empty strings, got {labels!r}"[:300])
    n = len(labels)
    if n < 2 or len(set(labels)) != n:
        dup = sorted({x for x in labels if list(labels).count(x) > 1})
        raise ModelError(f"{where}: labels must be at least 2 distinct names, got {list(labels)}"
                         + (f" ({', '.join(dup)} more than once)" if dup else "")[:300])
    if W.ndim != 2 or W.shape[0] != dim or W.shape[1] != n:
        raise ModelError(f"{where}: W has shape {tuple(W.shape)}, expected ({dim}, {n}) for the {dim}-d bottleneck "
                         f"and the {n} labels {', '.join(labels)}")
    if tuple(b.shape) != (n,):
        raise ModelError(f"{where}: b has shape {tuple(b.shape)}, expected ({n},) for the {n} labels")
    if not (W.is_floating_point() and b.is_floating_point()):
        raise ModelError(f"{where}: W and b must be floating point, got {W.dtype} and {b.dtype}")
    if not (torch.isfinite(W).all() and torch.isfinite(b).all()):
        bad = int((~torch.isfinite(W)).sum() + (~torch.isfinite(b)).sum())
        raise ModelError(f"{where}: {bad} weights are NaN or infinite (a diverged training); retrain with a "
                         "smaller --learning_rate")


def classify(test_image_dir, model=None, progress: bool = True) -> dict:
    """`hw2 classify`: accuracy, confusion (rows true, columns predicted, in the model's label order)."""
    start = time.perf_counter()
    clf = load_classifier(model)
    folders = label_folders(test_image_dir, min_labels=1)
    unknown = sorted(set(folders) - set(clf.labels))
    if unknown:
        raise DatasetError(f"{test_image_dir}: label folder(s) {', '.join(unknown)} unknown to the model "
                           f"{clf.path} (it knows {', '.join(clf.labels)})")
    files = [f for label in folders for f in folders[label]]
    truth = np.array([clf.labels.index(label) for label in folders for _ in folders[label]])
    predicted = clf.probabilities_of_files(files, progress=progress).argmax(axis=1)
    n = len(clf.labels)
    confusion = np.zeros((n, n), int)
    np.add.at(confusion, (truth, predicted), 1)
    root = Path(test_image_dir)
    misclassified = [{"file": str(f.relative_to(root)), "true": clf.labels[t], "predicted": clf.labels[p]}
                     for f, t, p in zip(files, truth, predicted, strict=True) if t != p]
    return {"accuracy": float((truth == predicted).mean()), "confusion": confusion.tolist(), "labels": clf.labels,
            "misclassified": [m["file"] for m in misclassified], "misclassified_as": misclassified,
            "n_images": len(files), "model": str(clf.path), "seconds": round(time.perf_counter() - start, 3)}
