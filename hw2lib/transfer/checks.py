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
    rng = np.random.default_rng(0)
    x = rng.normal(size=(5, 1280)).astype(np.float32)
    W, b = rng.normal(0, 0.01, (1280, 3)).astype(np.float32), np.array([0.5, -1.0, 0.25], np.float32)
    with torch.no_grad():   # W and b set here, so that a wrong bias term shows in the logits
        layer.W.copy_(torch.from_numpy(W))
        layer.b.copy_(torch.from_numpy(b))
        out = np.asarray(layer(torch.from_numpy(x)), float)
    if out.shape != (5, 3) or not np.allclose(out, x @ W + b, atol=1e-5):
        got = f"row 0 = {np.round(out[0], 3).tolist()}" if out.shape == (5, 3) else f"shape {out.shape}"
        raise CheckFailed(f"forward(x) should return the logits x W + b, shape (N, n_classes) = (5, 3): with b = "
                          f"{b.tolist()} row 0 should be {np.round(x[0] @ W + b, 3).tolist()}; got {got}")
    return "W (1280 x 3, std 0.001), b = 0, logits x W + b"


@check("P4 (ii) train step")
def check_train_step() -> str:
    """One step on a batch of 40: the loss and the accuracy returned are the batch's *before* the step
    (the logits the step's gradient is taken at), then W and b are one plain gradient-descent step of
    numpy's softmax cross-entropy gradient; a second step shows the gradients were zeroed."""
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
        raise CheckFailed(f"accuracy should be the fraction of the batch whose largest logit is the true label, "
                          f"measured before the step: expected {np.mean((x @ W0 + b0).argmax(1) == y):.3f}, got "
                          f"{float(acc):.3f}")
    if not (np.allclose(layer.W.detach().numpy(), W0 - 0.5 * dW, atol=1e-5)
            and np.allclose(layer.b.detach().numpy(), b0 - 0.5 * db, atol=1e-5)):
        raise CheckFailed("after the step W and b should be p - learning_rate * dL/dp (plain gradient descent; "
                          "zero the gradients before backward)")
    from hw2lib.handout import probes

    # two steps on one layer (where the student's code runs): gradients must not accumulate
    (_, _, W1, b1), (_, _, W2, _) = probes.train_steps(W0, b0, x, y, 0.5, 2)
    p1 = _softmax(x @ np.asarray(W1, float) + np.asarray(b1, float))
    dW1 = x.T @ (p1 - onehot) / 40
    if not np.allclose(np.asarray(W2, float), np.asarray(W1, float) - 0.5 * dW1, atol=1e-5):
        raise CheckFailed("the second of two steps on one layer differs from gradient descent at the first step's "
                          "W and b: zero the gradients before each backward (they accumulate otherwise)")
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


def _coded_image(H: int, W: int) -> np.ndarray:
    """An image whose pixel (r, c) says where it is: red 10 + r, green 10 + 0.75 c, blue 128."""
    rr, cc = np.mgrid[:H, :W].astype(float)
    return np.stack([10 + rr, 10 + 0.75 * cc, np.full((H, W), 128.0)], -1).round().astype(np.uint8)


def _window_span(i: int, n: int, size: int) -> tuple[float, float]:
    """Image rows (or columns) [start, end) of window i of n along a side of ``size`` pixels: its cell
    and half a cell on each side."""
    cell = size / n
    return i * cell - cell / 2, (i + 1) * cell + cell / 2


def _covered(window: np.ndarray) -> tuple[float, float, float, float]:
    """(first row, last row, first column, last column) of the image that a coded window shows."""
    mid = window.shape[0] // 2
    rows = window[:, mid, 0].astype(float) - 10
    cols = (window[mid, :, 1].astype(float) - 10) / 0.75
    return rows[0], rows[-1], cols[0], cols[-1]


def _check_windows_on(H: int, W: int, nH: int, nW: int) -> None:
    """Every window's pixels on a coded image against the image positions its cell padded by half a
    cell covers (beyond the border, the edge pixel), sampled on an 8 x 8 grid of the 224 x 224 window."""
    from hw2lib.transfer.detect import brute_force_windows

    cut = np.asarray(brute_force_windows(_coded_image(H, W), nH, nW))
    if cut.shape != (nH * nW, 224, 224, 3):
        raise CheckFailed(f"expected {nH * nW} windows of 224 x 224 x 3 in row-major order from an {H} x {W} image "
                          f"cut {nH} x {nW}, got {cut.shape}")
    at = np.linspace(3, 220, 8).round().astype(int)   # sample pixels of each window
    for i in range(nH):
        for j in range(nW):
            (r0, r1), (c0, c1) = _window_span(i, nH, H), _window_span(j, nW, W)
            rows = np.clip(r0 + (at + 0.5) * (r1 - r0) / 224 - 0.5, 0, H - 1)
            cols = np.clip(c0 + (at + 0.5) * (c1 - c0) / 224 - 0.5, 0, W - 1)
            window = cut[i * nW + j].astype(float)
            got = window[np.ix_(at, at)]
            red_ok = np.abs(got[..., 0] - (10 + rows[:, None])).max() <= 3
            green_ok = np.abs(got[..., 1] - (10 + 0.75 * cols[None, :])).max() <= 3
            if not (red_ok and green_ok):
                g_r0, g_r1, g_c0, g_c1 = _covered(window)
                raise CheckFailed(
                    f"window ({i}, {j}) of {nH} x {nW} on a {H} x {W} image should cover image rows {r0:.0f} to "
                    f"{r1:.0f} and columns {c0:.0f} to {c1:.0f} (its cell and half a cell on every side, row-major "
                    f"order); it shows rows {g_r0:.0f} to {g_r1:.0f} and columns {g_c0:.0f} to {g_c1:.0f}")
            if np.abs(got[..., 2] - 128).max() > 2:
                raise CheckFailed(f"window ({i}, {j}): beyond the image border pad by replicating the edge pixels "
                                  "(the blue channel is 128 everywhere in the image, not 0)")


@check("P4 (iv) windows")
def check_windows() -> str:
    _check_windows_on(240, 320, 4, 6)
    return "4 x 6 windows of a 240 x 320 image: each its cell padded by half a cell (edge-replicated), row-major"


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


### BEGIN HIDDEN TESTS
@check("P4 (ii) final layer", hidden=True)
def hidden_final_layer_other_sizes() -> str:
    """Another bottleneck and class count: 7 features, 2 classes, one sample."""
    import hw2lib.transfer.retrain as retrain_module

    layer = retrain_module.FinalLayer(7, 2)
    rng = np.random.default_rng(51)
    x, W, b = (rng.normal(size=(1, 7)).astype(np.float32), rng.normal(size=(7, 2)).astype(np.float32),
               np.array([-0.3, 0.7], np.float32))
    with torch.no_grad():
        layer.W.copy_(torch.tensor(W))
        layer.b.copy_(torch.tensor(b))
        logits = np.asarray(layer(torch.tensor(x)), float)
    if logits.shape != (1, 2) or not np.allclose(logits, x @ W + b, atol=1e-5):
        raise CheckFailed("7 features, 2 classes, one sample: the logits should be x W + b, shape (1, 2) (hidden test)")
    return "7 features, 2 classes (hidden)"


@check("P4 (ii) train step", hidden=True)
def hidden_train_step_accuracy_before_the_step() -> str:
    """A batch that one large step turns from all wrong to all right: the accuracy is the batch's before
    the step (0), the loss too."""
    from hw2lib.transfer.retrain import FinalLayer as Layer
    from hw2lib.transfer.retrain import train_step as step

    x = np.eye(4, dtype=np.float32)
    y = np.array([0, 1, 2, 3])
    layer = Layer(4, 4)
    with torch.no_grad():
        layer.W.copy_(torch.from_numpy(np.roll(np.eye(4, dtype=np.float32), 1, axis=1)))   # the top logit: y + 1
        layer.b.zero_()
    loss, acc = step(layer, torch.from_numpy(x), torch.from_numpy(y), 50.0)
    p = _softmax(np.roll(np.eye(4), 1, axis=1))
    if not (np.isclose(float(acc), 0.0) and np.isclose(float(loss), -np.mean(np.log(p[np.arange(4), y])), rtol=1e-4)):
        raise CheckFailed(f"a batch every sample of which is misclassified before the step: expected accuracy 0 and "
                          f"the loss before the step; got accuracy {float(acc):.2f} (hidden test)")
    after = (x @ layer.W.detach().numpy() + layer.b.detach().numpy()).argmax(1)
    if not np.array_equal(after, y):
        raise CheckFailed("a step of learning rate 50 on this batch should make every sample right (hidden test)")
    return "accuracy and loss of the batch before the step (hidden)"


@check("P4 (iv) windows", hidden=True)
def hidden_windows_other_grids() -> str:
    """Other grids and image sizes: 3 x 5 on 150 x 200, and one cell (the whole image, padded)."""
    _check_windows_on(150, 200, 3, 5)
    _check_windows_on(100, 120, 1, 1)
    return "3 x 5 on 150 x 200 and 1 x 1 on 100 x 120 (hidden)"


@check("P4 (vi) saliency", hidden=True)
def hidden_saliency_other_class() -> str:
    """The last class on top: c = 2, and M its gradient's channel maximum."""
    from hw2lib.transfer.detect import saliency_map as saliency

    rng = np.random.default_rng(61)
    A_k = rng.normal(size=(4, 3, 224, 224)).astype(np.float32) / 1000
    W_k = rng.normal(size=(4, 3)).astype(np.float32)
    b = np.array([0.0, 0.0, 6.0], np.float32)
    picture = rng.integers(0, 256, (224, 224, 3)).astype(np.uint8)
    M, c = saliency(_LinearClassifier(A_k, W_k, b), picture)
    M = np.asarray(M.detach()) if hasattr(M, "detach") else np.asarray(M)
    truth = np.abs(np.einsum("kchw,k->chw", A_k, W_k[:, 2])).max(axis=0)
    ratio = float(np.median(M / truth)) if M.shape == truth.shape else 0.0
    scaled = any(np.isclose(ratio, s, rtol=1e-2) for s in (0.5, 1.0, 2.0))   # up to the input scaling, as above
    if int(c) != 2 or M.shape != (224, 224) or not scaled or not np.allclose(M, ratio * truth, atol=1e-3 * truth.max()):
        raise CheckFailed("class 2 on top: c should be 2 and M proportional to max_c |dS_2/dI| (hidden test)")
    return "another top class (hidden)"
### END HIDDEN TESTS
