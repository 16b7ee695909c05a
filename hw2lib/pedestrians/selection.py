"""Choosing lambda and the decision threshold of the HOG SVM on a selection split (`hw2 svm --type hog`).

A linear SVM trained on rendered windows ranks real windows well, but its bias does not carry over:
the two choices that decide the figure on real windows are lambda (how far W may bend to the
rendered set) and the threshold t of the decision sign(x W - b - t). Both are chosen here on a
selection split only (for the rendered set: the eval split of another render seed, written by
`hw2 data pedestrians`; for a set given with --data: its own eval split), by balanced accuracy (the
mean of the recalls of people and background, as the classes are unbalanced, 1 : 2). The test
windows play no part.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import torch

from hw2lib.pedestrians import svm

LAMBDAS = (1e-4, 3e-4, 1e-3, 3e-3, 1e-2)


def balanced_accuracy_at(scores: np.ndarray, y: np.ndarray, threshold: float = 0.0) -> float:
    """Balanced accuracy of the labels of scores - threshold (through the student's predict_labels)."""
    return svm.balanced_accuracy(y, labels_at(scores, threshold))


def labels_at(scores: np.ndarray, threshold: float = 0.0) -> np.ndarray:
    """+1 / -1 labels of the scores shifted by the threshold, as `svm.predict_labels` gives them."""
    shifted = torch.as_tensor(np.asarray(scores, np.float32).reshape(-1, 1) - np.float32(threshold))
    return np.asarray(svm.predict_labels(shifted)).reshape(-1)


def best_threshold(scores: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """(t, balanced accuracy at t): the threshold of highest balanced accuracy on (scores, y).

    Candidates are the midpoints between neighbouring distinct scores (and one beyond each end); of
    equally good ones the middle one is taken.
    """
    s = np.unique(np.asarray(scores, np.float64))
    candidates = np.r_[s[0] - 1.0, (s[1:] + s[:-1]) / 2, s[-1] + 1.0]
    y = np.asarray(y).reshape(-1)
    pos, neg = np.sort(_scores_of(scores, y, 1)), np.sort(_scores_of(scores, y, -1))
    # recall of people at t: share of positives with score >= t; of background: share of negatives < t
    recall_pos = 1.0 - np.searchsorted(pos, candidates, side="left") / max(len(pos), 1)
    recall_neg = np.searchsorted(neg, candidates, side="left") / max(len(neg), 1)
    values = 0.5 * (recall_pos + recall_neg)
    best = np.flatnonzero(values >= values.max() - 1e-12)
    t = float(candidates[best[len(best) // 2]])
    return t, balanced_accuracy_at(scores, y, t)


def _scores_of(scores, y, label) -> np.ndarray:
    return np.asarray(scores, np.float64).reshape(-1)[np.asarray(y).reshape(-1) == label]


def select(x_train, y_train, x_select, y_select, params: svm.SVMParams, lambdas=LAMBDAS, gradient="autograd",
           **train_options) -> dict:
    """Train one SVM per lambda; keep the one of best balanced accuracy on the selection split at its
    best threshold (of equals the larger lambda, the wider margin).

    Returns {"trained": TrainedSVM, "lambda", "threshold", "select_balanced_accuracy", "table": [per lambda]}.
    train_options go to `svm.train` for the final (chosen) model's logs and checkpoints only.
    """
    table, best = [], None
    for lam in lambdas:
        options = train_options if len(lambdas) == 1 else {}
        trained = svm.train(x_train, y_train, replace(params, lam=lam), gradient=gradient, **options)
        t, score = best_threshold(trained.scores(x_select), y_select)
        table.append({"lambda": lam, "threshold": t, "select_balanced_accuracy": score,
                      "select_balanced_accuracy_at_zero": balanced_accuracy_at(trained.scores(x_select), y_select)})
        if best is None or score >= best[0] - 1e-12:
            best = (score, lam, t, trained)
    score, lam, t, trained = best
    if len(lambdas) > 1 and train_options:  # the chosen model again, with its TensorBoard logs and checkpoints
        trained = svm.train(x_train, y_train, replace(params, lam=lam), gradient=gradient, **train_options)
    return {"trained": trained, "lambda": lam, "threshold": t, "select_balanced_accuracy": score, "table": table}
