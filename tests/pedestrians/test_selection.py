"""Choosing the decision threshold and lambda on a selection split (hw2lib/pedestrians/selection.py)."""

import numpy as np
import pytest

from hw2lib.pedestrians import selection, svm


def _brute_force_best(scores, y):
    """The best balanced accuracy over every threshold that can make a difference (each score, and beyond)."""
    best = 0.0
    for t in np.r_[scores, scores.max() + 1]:
        pred = np.where(scores >= t, 1, -1)
        best = max(best, 0.5 * (np.mean(pred[y == 1] == 1) + np.mean(pred[y == -1] == -1)))
    return best


@pytest.mark.parametrize("seed", range(5))
def test_best_threshold_is_the_best_there_is(seed):
    rng = np.random.default_rng(seed)
    y = np.where(rng.random(300) < 0.3, 1, -1)
    scores = np.round(rng.normal(0.8 * (y == 1), 1.0), 2)  # rounded: ties between the classes too
    t, value = selection.best_threshold(scores, y)
    assert value == pytest.approx(_brute_force_best(scores, y), abs=1e-12)
    assert value == pytest.approx(selection.balanced_accuracy_at(scores, y, t))


def test_a_shifted_negative_class_moves_the_threshold():
    y = np.r_[np.ones(50), -np.ones(100)]
    scores = np.r_[np.linspace(-0.5, 2, 50), np.linspace(-3, -0.6, 100)]  # separable at -0.55, not at 0
    t, value = selection.best_threshold(scores, y)
    assert value == 1.0 and -0.6 < t < -0.5
    assert selection.balanced_accuracy_at(scores, y, 0.0) < 1.0


def test_select_keeps_the_lambda_of_best_selection_score():
    d = svm.toy_data(0)
    x = svm.custom_features(d["x_train"])
    chosen = selection.select(x, d["y_train"], svm.custom_features(d["x_eval"]), d["y_eval"],
                              svm.SVMParams(steps=500), lambdas=(1e-4, 1.0))
    scores = {row["lambda"]: row["select_balanced_accuracy"] for row in chosen["table"]}
    assert chosen["lambda"] == max(scores, key=scores.get) == 1e-4  # lambda 1 flattens W: a worse boundary
    assert chosen["trained"].params.lam == 1e-4
