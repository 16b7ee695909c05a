"""Problem 4 student file: retrain the final layer on cached bottlenecks, as TF's retrain.py did.

TF's retrain.py (the original course's script) kept the pretrained network frozen, cached each image's
bottleneck once, and trained only a new final layer: logits = x W + b, softmax cross-entropy,
plain gradient descent (1000 steps, learning rate 0.01, batches of 100 bottlenecks drawn class by
class at random), W drawn from a truncated normal of std 0.001 and b = 0, validation accuracy every
10 steps, the images split into training / validation (10 %) / testing (10 %) by a hash of the file
name (files named `<x>_nohash_<y>` keep all of `<x>` in one set). Here the same with PyTorch on the
EfficientNet-Lite0 bottleneck (1280-d): `retrain()` is `hw2 retrain`.
"""

import hashlib
import json
import re
import time
from pathlib import Path

import numpy as np
import torch
from torch import nn

from hw2lib.paths import GENERATED_DIR
from hw2lib.transfer import bottlenecks as bn
from hw2lib.transfer.images import label_folders

STEPS = 1000
LEARNING_RATE = 0.01
TRAIN_BATCH_SIZE = 100
VALIDATION_PERCENTAGE = 10
TESTING_PERCENTAGE = 10
EVAL_STEP_INTERVAL = 10
INIT_STD = 0.001
MAX_NUM_IMAGES_PER_CLASS = 2 ** 27 - 1  # TF retrain.py's hash modulus
RETRAIN_DIR = GENERATED_DIR / "retrain"
DEFAULT_MODEL_DIR = RETRAIN_DIR / "model"
LAST_MODEL = RETRAIN_DIR / "last_model.txt"


def which_set(file_name: str, validation_percentage: float = VALIDATION_PERCENTAGE,
              testing_percentage: float = TESTING_PERCENTAGE) -> str:
    """'training' | 'validation' | 'testing' from the SHA-1 of the name (TF retrain.py's `which_set`)."""
    hash_name = re.sub(r"_nohash_.*$", "", file_name)
    value = int(hashlib.sha1(hash_name.encode()).hexdigest(), 16)
    percentage = (value % (MAX_NUM_IMAGES_PER_CLASS + 1)) * (100.0 / MAX_NUM_IMAGES_PER_CLASS)
    if percentage < validation_percentage:
        return "validation"
    if percentage < validation_percentage + testing_percentage:
        return "testing"
    return "training"


class FinalLayer(nn.Module):
    """The retrained final layer: logits = x W + b, W (bottleneck_dim, n_classes), b (n_classes,)."""

    def __init__(self, bottleneck_dim: int, n_classes: int):
        super().__init__()
        self.W = nn.Parameter(nn.init.trunc_normal_(torch.empty(bottleneck_dim, n_classes), std=INIT_STD,
                                                    a=-2 * INIT_STD, b=2 * INIT_STD))
        self.b = nn.Parameter(torch.zeros(n_classes))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Logits (N, n_classes) of bottlenecks x (N, bottleneck_dim)."""
        ### BEGIN SOLUTION [P4 (ii) final layer] return the logits x W + b
        return x @ self.W + self.b
        ### END SOLUTION


def train_step(layer: FinalLayer, x: torch.Tensor, y: torch.Tensor, learning_rate: float) -> tuple[float, float]:
    """One gradient-descent step on the mean softmax cross-entropy of a batch; returns (loss, accuracy).

    Cross-entropy L = -(1/N) sum_n log softmax(x_n W + b)[y_n]; update p <- p - learning_rate dL/dp.
    """
    ### BEGIN SOLUTION [P4 (ii) train step] cross-entropy, backward, one gradient step; return (loss, accuracy)
    logits = layer(x)
    loss = nn.functional.cross_entropy(logits, y)
    layer.zero_grad()
    loss.backward()
    with torch.no_grad():
        for p in layer.parameters():
            p -= learning_rate * p.grad
    accuracy = (logits.argmax(dim=1) == y).float().mean()
    return float(loss.detach()), float(accuracy)
    ### END SOLUTION


def accuracy(layer: FinalLayer, x: np.ndarray, y: np.ndarray) -> float:
    if not len(y):
        return float("nan")
    with torch.no_grad():
        return float((layer(torch.from_numpy(x)).argmax(1).numpy() == y).mean())


def split_image_lists(image_dir, validation_percentage=VALIDATION_PERCENTAGE,
                      testing_percentage=TESTING_PERCENTAGE) -> tuple[list[str], dict]:
    """Labels (sorted folder names) and {set: (files, label indices)} of an image_dir of <label>/ folders."""
    folders = label_folders(image_dir)
    labels = sorted(folders)
    sets = {s: ([], []) for s in ("training", "validation", "testing")}
    for k, label in enumerate(labels):
        for f in folders[label]:
            s = which_set(f.name, validation_percentage, testing_percentage)
            sets[s][0].append(f)
            sets[s][1].append(k)
    if not sets["training"][0]:
        raise ValueError(f"{image_dir}: no training images after the validation/testing split")
    return labels, {s: (files, np.array(y, np.int64)) for s, (files, y) in sets.items()}


def _balanced_batch(rng, y: np.ndarray, n_labels: int, size: int) -> np.ndarray:
    """TF retrain.py's random batch: a label uniformly at random, then one of its images (with replacement)."""
    by_label = [np.flatnonzero(y == k) for k in range(n_labels)]
    present = [k for k in range(n_labels) if len(by_label[k])]
    picks = rng.choice(present, size)
    return np.array([by_label[k][rng.integers(len(by_label[k]))] for k in picks])


def train_final_layer(x: dict, y: dict, n_labels: int, steps=STEPS, learning_rate=LEARNING_RATE,
                      batch_size=TRAIN_BATCH_SIZE, seed=0, writers=None, progress=True):
    """Train a FinalLayer on bottlenecks x[set], labels y[set]; returns (layer, curves)."""
    from tqdm.auto import tqdm

    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    layer = FinalLayer(x["training"].shape[1], n_labels)
    curves = {"step": [], "train_accuracy": [], "cross_entropy": [], "validation_accuracy": []}
    xt = torch.from_numpy(x["training"])
    yt = torch.from_numpy(y["training"])
    for step in tqdm(range(steps), desc="retrain", unit="step", disable=not progress):
        batch = torch.from_numpy(_balanced_batch(rng, y["training"], n_labels, batch_size))
        loss, acc = train_step(layer, xt[batch], yt[batch], learning_rate)
        if step % EVAL_STEP_INTERVAL == 0 or step == steps - 1:
            val = accuracy(layer, x["validation"], y["validation"])
            for key, value in (("step", step), ("train_accuracy", acc), ("cross_entropy", loss),
                               ("validation_accuracy", val)):
                curves[key].append(value)
            if writers:
                writers["train"].add_scalar("accuracy", acc, step)
                writers["train"].add_scalar("cross_entropy", loss, step)
                if np.isfinite(val):
                    writers["validation"].add_scalar("accuracy", val, step)
    return layer, curves


def save_model(model_dir, layer: FinalLayer, labels: list[str], info: dict) -> Path:
    """head.pt (W, b, labels, model key) and labels.txt in model_dir; records it as the last model.

    A head that is not (1280, n) / (n,) over n unique labels, or not finite (a diverged training), is
    refused (ModelError) and nothing is written; every file is written atomically, head.pt (what a
    loader looks for) after the others."""
    import importlib
    import io

    from hw2lib import safe_io

    classifier = importlib.import_module("hw2lib.transfer.classifier")  # it imports this module's paths
    model_dir = Path(model_dir)
    W, b = layer.W.detach().clone(), layer.b.detach().clone()
    classifier.check_head(W, b, list(labels), f"{model_dir}: the trained head")
    buffer = io.BytesIO()
    torch.save({"W": W, "b": b, "labels": list(labels), "model_key": bn.model_key(), "info": info}, buffer)
    model_dir.mkdir(parents=True, exist_ok=True)
    safe_io.write_text(model_dir / "labels.txt", "\n".join(labels) + "\n")
    safe_io.write_text(model_dir / "retrain.json", json.dumps(info, indent=1))
    safe_io.write_bytes(model_dir / "head.pt", buffer.getvalue())
    LAST_MODEL.parent.mkdir(parents=True, exist_ok=True)
    safe_io.write_text(LAST_MODEL, str(model_dir.resolve()))
    return model_dir


def retrain(image_dir, steps: int = STEPS, learning_rate: float = LEARNING_RATE,
            batch_size: int = TRAIN_BATCH_SIZE, logdir=None, model_dir=None, seed: int = 0,
            progress: bool = True) -> dict:
    """`hw2 retrain`: bottlenecks (cached), the final layer trained, TensorBoard logs, the model saved.
    A run that fails or is interrupted (a diverged head is refused) removes the folders it created."""
    start = time.perf_counter()
    labels, sets = split_image_lists(image_dir)
    x = {s: bn.bottlenecks(files, progress=progress, desc=f"bottlenecks ({s})") for s, (files, _) in sets.items()}
    y = {s: labels_ for s, (_, labels_) in sets.items()}
    model_dir = Path(model_dir) if model_dir else DEFAULT_MODEL_DIR
    logdir = Path(logdir) if logdir else model_dir / "logs"
    new_folders = _new_folders(model_dir, logdir)
    try:
        curves, info = _train_and_save(x, y, labels, sets, (steps, learning_rate, batch_size, seed), logdir,
                                       model_dir, progress, start)
    except BaseException:  # failed or interrupted (a diverged head is refused): no half-written model or logs
        import shutil

        for folder in new_folders:
            shutil.rmtree(folder, ignore_errors=True)
        raise
    info["curves"] = curves
    return info


def _new_folders(*paths) -> list[Path]:
    """The topmost folders of `paths` that do not exist yet (what a failed run should remove)."""
    out = []
    for path in paths:
        path = Path(path).resolve()
        while not path.parent.exists():
            path = path.parent
        if not path.exists() and path not in out:
            out.append(path)
    return out


def _train_and_save(x, y, labels, sets, hyper, logdir, model_dir, progress, start):
    """Train the final layer with TensorBoard logs in `logdir` and save it to `model_dir`: (curves, info)."""
    from torch.utils.tensorboard import SummaryWriter

    steps, learning_rate, batch_size, seed = hyper
    writers = {s: SummaryWriter(str(logdir / s)) for s in ("train", "validation")}
    try:
        layer, curves = train_final_layer(x, y, len(labels), steps, learning_rate, batch_size, seed, writers,
                                          progress)
        writers["train"].add_graph(layer, torch.zeros(1, x["training"].shape[1]))
    finally:
        for w in writers.values():
            w.close()
    info = {"labels": labels, "n_images": int(sum(len(f) for f, _ in sets.values())),
            "n_per_set": {s: len(f) for s, (f, _) in sets.items()},
            "train_accuracy": accuracy(layer, x["training"], y["training"]),
            "validation_accuracy": accuracy(layer, x["validation"], y["validation"]),
            "test_accuracy": accuracy(layer, x["testing"], y["testing"]),
            "bottleneck_dim": int(layer.W.shape[0]),
            "trained_parameters": int(sum(p.numel() for p in layer.parameters())),
            "steps": steps, "learning_rate": learning_rate, "batch_size": batch_size, "seed": seed,
            "model": str(model_dir), "logdir": str(logdir)}
    info["seconds"] = round(time.perf_counter() - start, 3)
    save_model(model_dir, layer, labels, info)
    return curves, info
