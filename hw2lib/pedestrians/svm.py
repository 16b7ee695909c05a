"""Soft-margin linear SVM for Problem 3: the original's svm_estimator.py (model_fn), in torch.

The SVM scores a feature row x (1 x d) as y_est = x W - b with W (d, 1) and b (1,), predicts
sign(y_est), and is trained by minibatch gradient descent on

    L(W, b) = (1/n) sum_i max(0, 1 - y_i (x_i W - b)) + lambda ||W||^2          (the soft-margin SVM)

whose hinge term penalises points inside the margin |x W - b| < 1, of width 2 / ||W||: the gradient
of `svm_loss` (part (iii)) by autograd, as TensorFlow's optimiser differentiated the original's loss.
Batches of 32 are drawn from epoch-wise shuffles of the training set, as tf.estimator's numpy_input_fn did.
TensorBoard gets the loss, its hinge part, the batch accuracy and the margin every 100 steps, the
eval accuracy at every checkpoint (1000 steps), a histogram of W and the model graph.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from hw2lib.paths import GENERATED_DIR

CHECKPOINTS_DIR = GENERATED_DIR / "training_checkpoints"
TOY_W = np.array([0.0, 0.01, 0.1, -0.04, 0.09, 0.02])  # weights of [1, x1, x2, x1^2, x2^2, x1 x2]
TOY_NOISE = 0.02
TOY_SIZES = {"train": 5000, "eval": 1000, "test": 1000}
SPLITS = ("train", "eval", "test")


# ---------------------------------------------------------------- the model (the original's model_fn)
class LinearSVM(torch.nn.Module):
    """W (d, 1) and b (1,), as the original's tf.get_variable("weights") and ("bias")."""

    def __init__(self, d: int, seed: int = 0):
        super().__init__()
        g = torch.Generator().manual_seed(seed)
        # tf.get_variable's default: Glorot-uniform over the (d, 1) shape
        limit = (6.0 / (d + 1)) ** 0.5
        self.W = torch.nn.Parameter((torch.rand(d, 1, generator=g) * 2 - 1) * limit)
        self.b = torch.nn.Parameter(torch.zeros(1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """y_est (N, 1): the signed score of each row of x (N, d)."""
        ### BEGIN SOLUTION [P3 (iii) score] the SVM's score y_est = x W - b
        return x @ self.W - self.b
        ### END SOLUTION


def svm_loss(y_est: torch.Tensor, y: torch.Tensor, W: torch.Tensor, lam: float) -> tuple[torch.Tensor, torch.Tensor]:
    """(loss, hinge): loss = hinge + lam ||W||^2 with hinge = mean(max(0, 1 - y y_est)); y, y_est (N, 1)."""
    ### BEGIN SOLUTION [P3 (iii) loss] the soft-margin loss: mean hinge of y * y_est plus lam * ||W||^2
    hinge = torch.clamp(1.0 - y * y_est, min=0.0).mean()
    return hinge + lam * W.square().sum(), hinge
    ### END SOLUTION


def predict_labels(y_est: torch.Tensor) -> torch.Tensor:
    """The predicted labels (+1 / -1) of scores y_est."""
    ### BEGIN SOLUTION [P3 (iii) labels] the label of a score (+1 or -1)
    return torch.where(y_est >= 0, 1.0, -1.0)
    ### END SOLUTION


class Objective(torch.nn.Module):
    """The training objective as one module (x, y) -> loss, for torch.fx and TensorBoard's graph."""

    def __init__(self, model: LinearSVM, lam: float):
        super().__init__()
        self.model, self.lam = model, lam

    def forward(self, x, y):
        return svm_loss(self.model(x), y, self.model.W, self.lam)[0]


# ---------------------------------------------------------------- features
def identity_features(x: np.ndarray) -> np.ndarray:
    """The original's identityFeatureExtractor: x itself."""
    return np.asarray(x, np.float32)


def custom_features(x: np.ndarray) -> np.ndarray:
    """The original's customFeatureExtractor: features of the toy points x (N, 2) that make the toy
    labels (the sign of a quadratic in x1, x2) linearly separable. Returns (N, M) float32."""
    x = np.asarray(x, np.float32)
    ### BEGIN SOLUTION [P3 (iv) features] map x (N, 2) to features in which the quadratic boundary is a plane
    x1, x2 = x[:, :1], x[:, 1:2]
    return np.hstack([x1, x2, x1**2, x2**2, x1 * x2])
    ### END SOLUTION


FEATURES = {"identity": identity_features, "custom": custom_features}


# ---------------------------------------------------------------- data
def generate_toy_data(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """n points x ~ N(0, I2) and labels sign([1, x1, x2, x1^2, x2^2, x1 x2] . TOY_W + 0.02 N(0, 1)), (n, 1)."""
    x = rng.standard_normal((n, 2))
    x1, x2 = x[:, 0], x[:, 1]
    phi = np.stack([np.ones(n), x1, x2, x1**2, x2**2, x1 * x2], 1)
    value = phi @ TOY_W + TOY_NOISE * rng.standard_normal(n)
    return x.astype(np.float32), np.where(value >= 0, 1.0, -1.0).astype(np.float32)[:, None]


def toy_data(seed: int = 0, sizes: dict | None = None) -> dict:
    """The toy problem's splits {"x_train", "y_train", "x_eval", ...}: 5000 / 1000 / 1000 points."""
    rng = np.random.default_rng(seed)
    data = {"name": "toy"}
    for split in SPLITS:
        data[f"x_{split}"], data[f"y_{split}"] = generate_toy_data((sizes or TOY_SIZES)[split], rng)
    return data


def get_hog_data(dataset, variant: str = "original", progress: bool = False, histograms=None) -> dict:
    """The original's get_hog_data: HOG rows and +-1 labels (N, 1) of each split of a pedestrian dataset.

    dataset: a mapping with the course npz keys train_pos, train_neg, eval_pos, ... (N, 128, 64, 3) uint8.
    Rows are the positives first, then the negatives, as the original stacked them. histograms: the
    function computing the HOG cell histograms (default: hog.cell_histograms, part (v)).
    """
    from functools import partial

    from hw2lib.pedestrians.hog import hog_descriptor

    hog_descriptor = partial(hog_descriptor, histograms=histograms)  # with the chosen cell histograms

    data = {"name": "hog", "variant": variant}
    for split in SPLITS:
        pos, neg = dataset[f"{split}_pos"], dataset[f"{split}_neg"]
        ### BEGIN SOLUTION [P3 (vi) get_hog_data] HOG rows of the positives, then the negatives; labels +1 / -1, (N, 1)
        data[f"x_{split}"] = hog_descriptor(np.concatenate([pos, neg]), variant, progress=progress)
        data[f"y_{split}"] = np.concatenate([np.ones(len(pos)), -np.ones(len(neg))]).astype(np.float32)[:, None]
        ### END SOLUTION
    return data


# ---------------------------------------------------------------- training
@dataclass
class SVMParams:
    """Hyper-parameters; the defaults are the ones picked on the eval split (see DEFAULTS)."""

    lr: float = 0.1
    lam: float = 1e-3
    steps: int = 10000
    batch_size: int = 32
    seed: int = 0
    summary_every: int = 100
    checkpoint_every: int = 1000


DEFAULTS = {"toy": SVMParams(lr=0.1, lam=1e-4), "hog": SVMParams(lr=0.05, lam=1e-3)}


@dataclass
class TrainedSVM:
    model: LinearSVM
    params: SVMParams
    seconds: float
    history: dict = field(default_factory=dict)  # step -> (loss, hinge, batch accuracy, margin, eval accuracy)
    checkpoint_dir: Path | None = None

    def scores(self, x) -> np.ndarray:
        with torch.no_grad():
            return self.model(torch.as_tensor(np.asarray(x, np.float32))).numpy()[:, 0]

    def predict(self, x) -> np.ndarray:
        """Labels +1 / -1 of the rows of x (the original's estimator.predict "labels")."""
        with torch.no_grad():
            return predict_labels(self.model(torch.as_tensor(np.asarray(x, np.float32)))).numpy()[:, 0]

    def evaluate(self, x, y) -> float:
        """Accuracy on (x, y), y (N, 1) or (N,) of +-1."""
        return float(np.mean(self.predict(x) == np.asarray(y).reshape(-1)))

    @property
    def margin(self) -> float:
        return float(2.0 / self.model.W.detach().norm())


def batch_indices(n: int, steps: int, batch_size: int, seed: int) -> torch.Tensor:
    """(steps, batch_size) row indices: consecutive batches of epoch-wise random permutations."""
    g = torch.Generator().manual_seed(seed)
    epochs = -(-steps * batch_size // n)
    return torch.cat([torch.randperm(n, generator=g) for _ in range(epochs)])[:steps * batch_size].view(steps, -1)


def train(x_train, y_train, params: SVMParams | None = None, x_eval=None, y_eval=None, logdir=None,
          checkpoint_dir=None, progress: bool = False, gradient: str = "autograd") -> TrainedSVM:
    """Minibatch gradient descent on the soft-margin loss (plain SGD with learning rate params.lr).

    Each step scores the batch with LinearSVM.forward, evaluates svm_loss and steps W and b against
    the loss's gradient as autograd gives it (``gradient="autograd"``), so the model is whatever
    the score and the loss say. ``gradient="hand-written"`` uses the subgradient of the textbook
    loss written out instead (`_descend_hand_written`: the same steps, faster, but blind to svm_loss).
    logdir: a TensorBoard log folder (None: no logging); checkpoint_dir: where {W, b} are saved every
    params.checkpoint_every steps (ckpt-<step>.pt) and at the end (model.pt); None: not saved.
    """
    if gradient not in GRADIENTS:
        raise ValueError(f"gradient {gradient!r}: expected one of {', '.join(GRADIENTS)}")
    p = params or SVMParams()
    x = torch.as_tensor(np.asarray(x_train, np.float32))
    y = torch.as_tensor(np.asarray(y_train, np.float32)).reshape(-1, 1)
    model = LinearSVM(x.shape[1], seed=p.seed)
    idx = batch_indices(len(x), p.steps, p.batch_size, p.seed)
    if gradient == "autograd":
        check_differentiable(model, x[:p.batch_size], y[:p.batch_size], p.lam)
    writer = _writer(logdir, model, x[:p.batch_size]) if logdir else None
    if checkpoint_dir:
        checkpoint_dir = Path(checkpoint_dir)
        checkpoint_dir.mkdir(parents=True, exist_ok=True)
    steps = range(1, p.steps + 1)
    if progress:
        from tqdm.auto import tqdm

        steps = tqdm(steps, desc="SVM", unit="step", mininterval=0.5, leave=False)
    history, t0 = {}, time.perf_counter()
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # batches of 32: thread hand-offs cost more than they save (10x on a busy machine)
    try:
        GRADIENTS[gradient](model, _Descent(x, y, idx, steps, p, history, x_eval, y_eval, writer, checkpoint_dir))
    finally:
        torch.set_num_threads(threads)
    seconds = time.perf_counter() - t0
    if writer:
        writer.close()
    return TrainedSVM(model, p, seconds, history, checkpoint_dir)


class LossNotDifferentiable(RuntimeError):
    """svm_loss returned something autograd cannot differentiate with respect to W and b."""


def check_differentiable(model, x, y, lam) -> None:
    """LossNotDifferentiable unless svm_loss on (x, y) is a torch scalar with a gradient."""
    loss = svm_loss(model(x), y, model.W, lam)[0]
    if not (isinstance(loss, torch.Tensor) and loss.requires_grad and loss.numel() == 1):
        raise LossNotDifferentiable("svm_loss must return a torch expression of W and b (the loss is "
                                    "trained by autograd), got one without a gradient")


@dataclass
class _Descent:
    """What an SGD loop of `train` works on: the training rows, the batches, the parameters, and where
    the summaries (`history`, TensorBoard `writer`) and checkpoints go."""

    x: torch.Tensor
    y: torch.Tensor
    idx: torch.Tensor  # (steps, batch_size) row indices
    steps: object  # the step numbers 1..p.steps (a range, or its progress bar)
    p: SVMParams
    history: dict
    x_eval: object
    y_eval: object
    writer: object
    checkpoint_dir: Path | None


def _descend_autograd(model, run: _Descent):
    """The SGD loop of `train`: W <- W - lr dL/dW, b <- b - lr dL/db, the gradients of svm_loss by autograd."""
    W, b, p = model.W, model.b, run.p
    for step in run.steps:
        rows = run.idx[step - 1]
        xb, yb = run.x.index_select(0, rows), run.y.index_select(0, rows)
        y_est = model(xb)
        loss, hinge = svm_loss(y_est, yb, W, p.lam)
        gW, gb = torch.autograd.grad(loss, (W, b), allow_unused=True, materialize_grads=True)
        with torch.no_grad():
            W.sub_(gW, alpha=p.lr)
            b.sub_(gb, alpha=p.lr)
        if step % p.summary_every == 0 or step == p.steps:
            run.history[step] = _summary(step, (loss, hinge), y_est.detach(), yb, model, run)
        _checkpoint(step, model, p, run.checkpoint_dir)


def _checkpoint(step, model, p, checkpoint_dir):
    if checkpoint_dir and (step % p.checkpoint_every == 0 or step == p.steps):
        torch.save({"W": model.W.detach().clone(), "b": model.b.detach().clone(), "step": step, "params": vars(p)},
                   checkpoint_dir / ("model.pt" if step == p.steps else f"ckpt-{step}.pt"))


def _descend_hand_written(model, run: _Descent):
    """The SGD loop of `train`, with the loss's (sub)gradient written out, as autograd would give it:

        dL/dy_est_i = -y_i [1 - y_i y_est_i >= 0] / n,  dL/dW = x^T dL/dy_est + 2 lambda W,  dL/db = -sum_i dL/dy_est_i

    (autograd's bookkeeping costs more than the arithmetic on batches of 32). The scores come from
    the model's forward; svm_loss is evaluated for the summaries only, so a wrong loss goes unnoticed
    here: `train(gradient="hand-written")` only, tests/pedestrians/test_svm.py holds it equal to autograd.
    """
    W, b, p = model.W, model.b, run.p
    n = run.idx.shape[1]
    with torch.no_grad():
        for step in run.steps:
            rows = run.idx[step - 1]
            xb, yb = run.x.index_select(0, rows), run.y.index_select(0, rows)
            y_est = model(xb)
            summary = step % p.summary_every == 0 or step == p.steps
            if summary:  # the loss at the W, b the step starts from
                loss, hinge = svm_loss(y_est, yb, W, p.lam)
            d_y_est = torch.mul(yb, y_est).le_(1.0).mul_(yb).mul_(-1.0 / n)  # (n, 1)
            gW = torch.addmm(W, xb.T, d_y_est, beta=2 * p.lam)
            W.sub_(gW, alpha=p.lr)
            b.add_(d_y_est.sum(), alpha=p.lr)
            if summary:
                run.history[step] = _summary(step, (loss, hinge), y_est, yb, model, run)
            _checkpoint(step, model, p, run.checkpoint_dir)


GRADIENTS = {"autograd": _descend_autograd, "hand-written": _descend_hand_written}


def _summary(step, losses, y_est, yb, model, run: _Descent) -> tuple:
    """(loss, hinge, batch accuracy, margin 2 / ||W||, eval accuracy or None) of a step, also logged."""
    (loss, hinge), p, x_eval, y_eval, writer = losses, run.p, run.x_eval, run.y_eval, run.writer
    with torch.no_grad():
        accuracy = float((predict_labels(y_est) == yb).float().mean())
        margin = float(2.0 / model.W.norm())
        eval_accuracy = None
        if x_eval is not None and (step % p.checkpoint_every == 0 or step == p.steps):
            scores = model(torch.as_tensor(np.asarray(x_eval, np.float32)))
            eval_accuracy = float((predict_labels(scores).numpy() == np.asarray(y_eval).reshape(-1, 1)).mean())
    row = (float(loss.detach()), float(hinge.detach()), accuracy, margin, eval_accuracy)
    if writer:
        for name, value in zip(("loss", "hinge", "accuracy", "margin"), row, strict=False):
            writer.add_scalar(f"train/{name}", value, step)
        if eval_accuracy is not None:
            writer.add_scalar("eval/accuracy", eval_accuracy, step)
            writer.add_histogram("svm/weights", model.W.detach().reshape(-1), step)
            writer.add_scalar("svm/bias", float(model.b.detach()), step)
    return row


def _writer(logdir, model, example_x):
    from torch.utils.tensorboard import SummaryWriter

    writer = SummaryWriter(str(logdir))
    writer.add_graph(model, example_x)
    return writer


def load(checkpoint: str | Path) -> LinearSVM:
    """A LinearSVM from a checkpoint file (or a folder's model.pt), as the original's svm(load=True)."""
    path = Path(checkpoint)
    state = torch.load(path / "model.pt" if path.is_dir() else path, weights_only=False)
    model = LinearSVM(state["W"].shape[0])
    with torch.no_grad():
        model.W.copy_(state["W"])
        model.b.copy_(state["b"])
    return model


def balanced_accuracy(y_true, y_pred) -> float:
    """Mean of the true-positive and true-negative rates (labels +-1)."""
    y_true, y_pred = np.asarray(y_true).reshape(-1), np.asarray(y_pred).reshape(-1)
    rates = [np.mean(y_pred[y_true == c] == c) for c in (1, -1) if np.any(y_true == c)]
    return float(np.mean(rates))
