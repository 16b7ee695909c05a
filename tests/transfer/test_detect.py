"""Detection: conv is the final layer on each grid cell, brute force windows, saliency by finite differences."""

from pathlib import Path

import numpy as np
import torch

from hw2lib.transfer import backbone, detect
from hw2lib.transfer.classifier import load_classifier
from hw2lib.transfer.images import load_image


def test_conv_is_the_final_layer_on_each_cell(quick_model, quick_signs):
    clf = load_classifier(quick_model[0])
    image = load_image(sorted(Path(quick_signs, "both").glob("*.jpg"))[0])
    probs = detect.convolutional_classification(clf, image)
    with torch.inference_mode():
        grid = backbone.load_backbone().grid(backbone.to_input(image))[0].numpy()  # (1280, 7, 7)
    W, b = clf.W.numpy(), clf.b.numpy()
    for i, j in [(0, 0), (3, 4), (6, 6)]:
        z = grid[:, i, j] @ W + b
        p = np.exp(z - z.max()) / np.exp(z - z.max()).sum()
        np.testing.assert_allclose(probs[i, j], p, atol=1e-5)


def test_brute_force_shape_and_batching(quick_model, quick_signs):
    clf = load_classifier(quick_model[0])
    image = load_image(sorted(Path(quick_signs, "both").glob("*.jpg"))[0])
    probs = detect.brute_force_classification(clf, image, 3, 5)
    assert probs.shape == (3, 5, 3) and np.allclose(probs.sum(-1), 1, atol=1e-5)
    windows = detect.brute_force_windows(image, 3, 5)
    np.testing.assert_allclose(probs.reshape(15, 3), clf.probabilities(list(windows)), atol=1e-5)


def test_saliency_matches_finite_differences(quick_model, quick_signs):
    """dS_c/dx by central differences on a few input values equals the gradient behind M (float64 net)."""
    clf = load_classifier(quick_model[0])
    image = load_image(sorted(Path(quick_signs, "test", "stop_sign").glob("*.jpg"))[0])
    M, c = detect.saliency_map(clf, image)
    assert M.shape == (224, 224) and c == int(clf.probabilities(image).argmax())
    net = backbone.EfficientNetLite0().double().eval()
    net.load_state_dict(backbone.load_backbone().state_dict())
    x = backbone.to_input(image).double()
    W, b = clf.W.double(), clf.b.double()

    def score(t):
        with torch.no_grad():
            return float((net.bottleneck(t) @ W + b)[0, c])

    i, j = np.unravel_index(np.argmax(M), M.shape)
    for (ii, jj) in [(i, j), (112, 112), (20, 200)]:
        grads = []
        for ch in range(3):
            e = torch.zeros_like(x)
            e[0, ch, ii, jj] = 1e-5  # small: a step of 1e-3 can cross a ReLU6 kink (5 % off on the quick set v6)
            grads.append((score(x + e) - score(x - e)) / 2e-5)
        assert abs(max(abs(g) for g in grads) - M[ii, jj]) <= 0.01 * M.max() + 1e-6


def test_hit_is_overlap_of_the_best_cell():
    probs = np.zeros((7, 7, 2))
    probs[2, 5, 1] = 1.0
    # cell (2, 5) of a 7x7 grid over 280x280 spans x 200-240, y 80-120
    assert detect.hit(probs, 1, [230, 100, 260, 150], (280, 280))
    assert not detect.hit(probs, 1, [0, 0, 199, 79], (280, 280))
