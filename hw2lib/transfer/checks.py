"""Checks of Problem 4's student parts (notebook check cells and `hw2 grade P4`).

Ground truth is built here, independently of the solution: numpy softmax cross-entropy gradients,
images whose cells are coloured by construction, and a linear stand-in network whose input gradient
is known in closed form.

Under `hw2 grade` the student's functions run in the grader's worker: the stand-ins cross as plain
data (their attributes, a module's parameters) and the worker calls them there; the layer's
parameters after a train step, and how often the stand-in classifier was called, come back with
the result and are judged here.
"""

import numpy as np
import torch

from hw2lib.handout.checks import CheckFailed, check


def _softmax(z):
    z = z - z.max(axis=1, keepdims=True)
    e = np.exp(z)
    return e / e.sum(axis=1, keepdims=True)


@check("P4 (ii) final layer")
def check_final_layer() -> str:  # the logits; W and b themselves are given
    from hw2lib.transfer.retrain import FinalLayer

    torch.manual_seed(0)
    layer = FinalLayer(1280, 3)
    params = dict(layer.named_parameters())
    if set(params) != {"W", "b"}:
        raise CheckFailed(f"FinalLayer should have exactly two parameters W and b, found {sorted(params)}")
    W, b = layer.W.detach().numpy().copy(), layer.b.detach().numpy().copy()   # not views: forward runs elsewhere
    if W.shape != (1280, 3) or b.shape != (3,):
        raise CheckFailed(f"W should be (bottleneck_dim, n_classes) = (1280, 3) and b (3,); got {W.shape}, {b.shape}")
    if not (0.0005 < W.std() < 0.0015) or np.abs(b).max() != 0:
        raise CheckFailed(f"initialise W with std 0.001 (got {W.std():.4g}) and b with zeros")
    x = np.random.default_rng(0).normal(size=(5, 1280)).astype(np.float32)
    with torch.no_grad():
        out = layer(torch.from_numpy(x)).numpy()
    if out.shape != (5, 3) or not np.allclose(out, x @ W + b, atol=1e-5):
        raise CheckFailed("forward(x) should return the logits x W + b, shape (N, n_classes)")
    return "W (1280 x 3, std 0.001), b = 0, logits x W + b"


@check("P4 (ii) train step")
def check_train_step() -> str:
    from hw2lib.transfer.retrain import FinalLayer, train_step

    rng = np.random.default_rng(1)
    x = rng.normal(size=(40, 6)).astype(np.float32)
    y = rng.integers(0, 3, 40)
    torch.manual_seed(1)
    layer = FinalLayer(6, 3)
    with torch.no_grad():
        layer.W.copy_(torch.from_numpy(rng.normal(0, 0.5, (6, 3)).astype(np.float32)))
        layer.b.copy_(torch.tensor([0.1, -0.2, 0.05]))
    W0, b0 = layer.W.detach().numpy().copy(), layer.b.detach().numpy().copy()
    p = _softmax(x @ W0 + b0)
    loss_true = -np.mean(np.log(p[np.arange(40), y]))
    onehot = np.eye(3)[y]
    dW, db = x.T @ (p - onehot) / 40, (p - onehot).mean(axis=0)
    result = train_step(layer, torch.from_numpy(x), torch.from_numpy(y), 0.5)
    if not (isinstance(result, tuple) and len(result) == 2):
        raise CheckFailed("train_step should return (loss, accuracy)")
    loss, acc = result
    if not np.isclose(loss, loss_true, rtol=1e-4):
        raise CheckFailed(f"loss should be the mean softmax cross-entropy of the batch before the step "
                          f"(got {loss:.5f})")
    if not np.isclose(acc, np.mean((x @ W0 + b0).argmax(1) == y), atol=1e-6):
        raise CheckFailed("accuracy should be the fraction of the batch whose largest logit is the true label")
    if not (np.allclose(layer.W.detach().numpy(), W0 - 0.5 * dW, atol=1e-5)
            and np.allclose(layer.b.detach().numpy(), b0 - 0.5 * db, atol=1e-5)):
        raise CheckFailed("after the step W and b should be p - learning_rate * dL/dp (plain gradient descent; "
                          "zero the gradients before backward)")
    train_step(layer, torch.from_numpy(x), torch.from_numpy(y), 0.5)  # gradients must not accumulate
    p1 = _softmax(x @ (W0 - 0.5 * dW) + (b0 - 0.5 * db))
    dW1 = x.T @ (p1 - onehot) / 40
    if not np.allclose(layer.W.detach().numpy(), W0 - 0.5 * dW - 0.5 * dW1, atol=1e-5):
        raise CheckFailed("the second step differs from gradient descent: are gradients zeroed each step?")
    return "loss, accuracy and two gradient-descent steps equal numpy's softmax cross-entropy gradients"


def _cell_image(nH, nW, H=240, W=320):
    """An image whose cell (i, j) of an nH x nW grid is a flat colour coding (i, j)."""
    rows = np.minimum((np.arange(H) * nH) // H, nH - 1)
    cols = np.minimum((np.arange(W) * nW) // W, nW - 1)
    image = np.zeros((H, W, 3), np.uint8)
    image[..., 0] = (rows[:, None] * 30 + 10)
    image[..., 1] = (cols[None, :] * 30 + 10)
    image[..., 2] = 128
    return image


class _ColourClassifier:
    """Stand-in classifier: 'probabilities' of a window are its centre pixel's colour weighted by
    weights drawn here (unknown to the student's code). Under `hw2 grade` it stays in the judge and
    the worker calls ``probabilities`` back across the pipe, so the judge counts the calls."""

    labels = ["a", "b", "c"]
    __hw2_judge_side__ = ("probabilities",)

    def __init__(self, seed: int = 0):
        self.calls = 0
        self._weights = np.random.default_rng(seed).uniform(0.5, 2.0, 3)

    def probabilities(self, images):
        self.calls += 1
        images = images if isinstance(images, list) else [images]
        out = []
        for im in images:
            im = np.asarray(im)
            r, g, _ = im[im.shape[0] // 2, im.shape[1] // 2].astype(float)
            out.append(np.array([r, g, 1.0]) * self._weights)
        out = np.array(out)
        return out / out.sum(axis=1, keepdims=True)

    def truth(self, colours: np.ndarray) -> np.ndarray:
        """The probabilities of windows whose centre colours (..., 3) are known."""
        w = colours * self._weights
        return w / w.sum(axis=-1, keepdims=True)


@check("P4 (iv) windows")
def check_windows() -> str:
    from hw2lib.transfer.detect import brute_force_windows

    nH, nW = 4, 6
    image = _cell_image(nH, nW)
    cut = brute_force_windows(image, nH, nW)
    if cut.shape != (nH * nW, 224, 224, 3):
        raise CheckFailed(f"expected {nH * nW} windows of 224 x 224 x 3 in row-major order, got {cut.shape}")
    for i in range(nH):
        for j in range(nW):
            centre = cut[i * nW + j, 112, 112]
            if abs(int(centre[0]) - (i * 30 + 10)) > 2 or abs(int(centre[1]) - (j * 30 + 10)) > 2:
                raise CheckFailed(f"window {i * nW + j} is not centred on cell (row {i}, col {j}) (row-major order)")
    inner = cut[nW + 1, 64:160, 64:160]  # the cell itself fills the middle half of its window
    if np.abs(inner[..., 0].astype(int) - 40).max() > 2 or np.abs(inner[..., 1].astype(int) - 40).max() > 2:
        raise CheckFailed("a window should be its cell padded by half a cell on every side")
    edge = cut[0, 5, 5]  # beyond the image border: edge-replicated
    if abs(int(edge[0]) - 10) > 2 or abs(int(edge[1]) - 10) > 2:
        raise CheckFailed("pad beyond the image border by replicating the edge pixels")
    return f"{nH}x{nW} windows: each its cell padded by half a cell (edge-replicated), row-major, 224 x 224"


@check("P4 (iv) brute force")
def check_brute_force() -> str:
    from hw2lib.transfer.detect import brute_force_classification

    nH, nW = 4, 6
    image = _cell_image(nH, nW)
    clf = _ColourClassifier(int(np.random.default_rng().integers(1 << 30)))
    probs = np.asarray(brute_force_classification(clf, image, nH, nW), float)
    truth = clf.truth(np.array([[[i * 30 + 10, j * 30 + 10, 1.0] for j in range(nW)] for i in range(nH)]))
    if probs.shape != (nH, nW, 3) or not np.allclose(probs, truth, atol=0.02):
        raise CheckFailed(f"probabilities should be (nH, nW, n_labels) = {(nH, nW, 3)}, window (i, j) at [i, j]")
    if not 1 <= clf.calls <= int(np.ceil(nH * nW / 8)):
        raise CheckFailed(f"classify the windows in batches (used {clf.calls} calls for {nH * nW} windows)")
    return f"{nH}x{nW} windows classified in batches, arranged (nH, nW, n_labels)"


class _LinearNet(torch.nn.Module):
    """Stand-in backbone: bottleneck_k(x) = sum A_k * x, so dS_c/dx = sum_k A_k W_kc exactly."""

    def __init__(self, A):
        super().__init__()
        self.A = torch.from_numpy(A)

    def bottleneck(self, x):
        return torch.einsum("nchw,kchw->nk", x, self.A)


class _LinearClassifier:
    def __init__(self, A, W, b):
        self.net = _LinearNet(A)
        self.W, self.b = torch.from_numpy(W), torch.from_numpy(b)

    def logits_of_features(self, f):
        return f @ self.W + self.b


@check("P4 (vi) saliency")
def check_saliency() -> str:
    from hw2lib.transfer.detect import saliency_map

    rng = np.random.default_rng(2)
    A = rng.normal(size=(4, 3, 224, 224)).astype(np.float32) * 1e-3
    W = rng.normal(size=(4, 3)).astype(np.float32)
    b = np.array([0.0, 5.0, 0.0], np.float32)  # class 1 on top
    image = rng.integers(0, 256, (224, 224, 3)).astype(np.uint8)
    M, c = saliency_map(_LinearClassifier(A, W, b), image)
    if int(c) != 1:
        raise CheckFailed(f"the top class is the one of largest score (expected index 1 here, got {c})")
    M = np.asarray(M.detach() if hasattr(M, "detach") else M)
    truth = np.abs(np.einsum("kchw,k->chw", A, W[:, 1])).max(axis=0)
    if M.shape != (224, 224):
        raise CheckFailed(f"M should be (224, 224), one value per input pixel; got {M.shape}")
    scale = truth.max()
    if not np.allclose(M / scale, truth / scale, atol=1e-3):
        if np.allclose(M / scale, 2 * truth / scale, atol=1e-3) or np.allclose(M / scale, truth / scale / 2,
                                                                                atol=1e-3):
            return "M = max_c |dS/dI| (up to the constant input scaling)"
        raise CheckFailed("M_ij should be max over colour channels of |dS_c/dI_ijc| for the top class c "
                          "(the score is the class's logit, before softmax)")
    return "M_ij = max_c |dS_c/dI_ijc| of the top class, equal to the closed form of a linear network"
