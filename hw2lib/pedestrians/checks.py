"""Checks of Problem 3's student parts, for the notebook's check cells and `hw2 grade`.

Each builds its own ground truth: hand-computed hinge losses, the geometry of intensity ramps
(whose gradient is known exactly), skimage's HOG, libsvm-free separable data and the toy
generator's noise-free boundary. None compares with a copy of the solution.

Under `hw2 grade` the score, labels, features and HOG run in the grader's worker one call at a
time; the loss's value and its autograd gradient are computed there by
`hw2lib.handout.probes.svm_loss_gradients` and judged here against the hinge's own subgradient; the
toy SVM of the features check is trained in the worker (`svm.train` with the hinge's subgradient
written out, the student's score in every step: the loss has its own checks, so the features are
judged on their own) and the weights that come back are judged here on points the judge draws.
"""

from __future__ import annotations

import math

import numpy as np
import torch

from hw2lib.handout.checks import CheckFailed, check


def _svm_problem():
    """A small random problem with W, b set by hand: (model, x, y, W, b)."""
    from hw2lib.pedestrians import svm

    rng = np.random.default_rng(11)
    x, y = rng.normal(size=(9, 4)).astype(np.float32), np.sign(rng.normal(size=(9, 1))).astype(np.float32)
    W, b = rng.normal(size=(4, 1)).astype(np.float32), rng.normal(size=1).astype(np.float32)
    model = svm.LinearSVM(4)
    with torch.no_grad():
        model.W.copy_(torch.from_numpy(W))
        model.b.copy_(torch.from_numpy(b))
    return model, x, y, W, b


@check("P3 (iii) score", timeout=30)
def check_score() -> str:
    model, x, y, W, b = _svm_problem()
    y_est = model(torch.from_numpy(x))
    if tuple(y_est.shape) != (9, 1):
        raise CheckFailed(f"LinearSVM.forward should return y_est of shape (N, 1), got {tuple(y_est.shape)}")
    if not np.allclose(y_est.detach().numpy(), x @ W - b, atol=1e-5):
        raise CheckFailed("y_est should be x W - b (note the minus sign on b, as in the problem statement)")
    return "y_est = xW - b, shape (N, 1), agrees with a hand computation"


@check("P3 (iii) loss", timeout=30)
def check_loss() -> str:
    """Value and gradient: the loss is judged by its value and by the gradient autograd takes of it
    (:func:`hw2lib.handout.probes.svm_loss_gradients`), against the hinge loss's own subgradient."""
    from hw2lib.handout import probes

    model, x, y, W, b = _svm_problem()
    y_est = x @ W - b
    lam = 0.25
    margin = 1.0 - y * y_est
    hinge = float(np.mean(np.maximum(0.0, margin)))
    loss, h, d_y, d_W = probes.svm_loss_gradients(y_est, y, W, lam)
    if not math.isclose(h, hinge, rel_tol=1e-4):
        raise CheckFailed(f"the hinge part should be the mean over the batch of max(0, 1 - y * y_est): "
                          f"expected {hinge:.5f}, got {h:.5f}")
    if not math.isclose(loss, hinge + lam * float(np.sum(W**2)), rel_tol=1e-4):
        raise CheckFailed("the loss should be the hinge part plus lambda * ||W||^2 (the squared norm)")
    if d_y is None:
        raise CheckFailed("the loss must stay a torch expression of W and b (no numpy), or it cannot be trained")
    want_y = np.where(margin > 0, -y / len(y), 0.0)
    if not (np.allclose(np.asarray(d_y).reshape(want_y.shape), want_y, atol=1e-5)
            and np.allclose(np.asarray(d_W).reshape(W.shape), 2 * lam * W, atol=1e-5)):
        raise CheckFailed("autograd through your loss gives the wrong gradient (dL/dy_est should be -y / N where the "
                          "margin is violated, dL/dW = 2 lambda W): keep it one torch expression of y_est and W")
    return "hinge + lambda ||W||^2 agrees with a hand computation, and so do its gradients"


@check("P3 (iii) labels", timeout=30)
def check_labels() -> str:
    """Labels of scores either side of 0 and at exactly 0: +1 where y_est >= 0 (a score of exactly 0
    is +1, the convention the problem states), -1 elsewhere."""
    from hw2lib.pedestrians import svm

    y_est = torch.tensor([[-2.0], [-1e-6], [0.0], [3e-7], [5.0]])
    labels = np.asarray(svm.predict_labels(y_est)).reshape(-1)
    if not np.array_equal(labels, [-1, -1, 1, 1, 1]):
        raise CheckFailed("predict_labels should give +1 where y_est >= 0 and -1 elsewhere, shape (N, 1)")
    return "sign(y_est) with +1 at 0, as the labels +-1"


# The features checks train the toy SVM with the textbook hinge's subgradient written out
# (`svm.train(gradient="hand-written")`): with a correct loss the very steps autograd takes through
# the student's svm_loss (tests/pedestrians/test_svm.py holds the two equal), at a quarter of the
# cost. The scores are still the student's forward, and the loss is still called (a stub loss
# blocks the part); a wrong loss is the loss check's to catch, not a reason to fail the features.
FEATURES_GRADIENT = "hand-written"


@check("P3 (iv) features", timeout=60)
def check_features(test_accuracy: float | None = None) -> str:
    from hw2lib.pedestrians import svm

    d = svm.toy_data(5, sizes={"train": 1500, "eval": 10, "test": 2000})
    phi = svm.custom_features(d["x_train"])
    if phi.ndim != 2 or len(phi) != 1500:
        raise CheckFailed(f"custom_features should return an (N, M) array, got shape {np.shape(phi)}")
    trained = svm.train(phi, d["y_train"], svm.SVMParams(lr=0.1, lam=1e-4, steps=2000), gradient=FEATURES_GRADIENT)
    x = d["x_test"]
    x1, x2 = x[:, 0], x[:, 1]
    truth = np.where(np.stack([np.ones(len(x)), x1, x2, x1**2, x2**2, x1 * x2], 1) @ svm.TOY_W >= 0, 1, -1)
    W, b = (np.asarray(trained.model.W.detach(), float), np.asarray(trained.model.b.detach(), float))
    phi_test = np.asarray(svm.custom_features(x), float)
    if W.shape != (phi.shape[1], 1) or phi_test.shape != (len(x), phi.shape[1]):
        raise CheckFailed(f"custom_features should give the same {phi.shape[1]} columns for every point")
    predicted = np.where(phi_test @ W[:, 0] - b.reshape(-1)[0] >= 0, 1, -1)   # here, from the weights
    agree = float(np.mean(predicted == truth))
    if agree < 0.97:
        raise CheckFailed(f"with your features the SVM agrees with the true (noise-free) boundary on {agree:.1%} "
                          "of new points; a quadratic boundary needs features in which it is a plane (>= 97%)")
    if test_accuracy is not None and test_accuracy < 0.9175:
        raise CheckFailed(f"test accuracy {test_accuracy:.1%} is below the noise floor of the toy labels (92.75%, "
                          "less a point for the sample)")
    return f"an SVM on your features finds the true quadratic boundary on {agree:.1%} of new points"


def _ramp(a: float, b: float, size: int = 32) -> np.ndarray:
    """An RGB window whose red channel is the ramp 120 + a r + b c; green and blue are half as steep."""
    rr, cc = np.mgrid[:size, :size].astype(float)
    red = 120 + a * (rr - size / 2) + b * (cc - size / 2)
    weak = 120 + 0.5 * a * (rr - size / 2) + 0.5 * b * (cc - size / 2)
    return np.clip(np.stack([red, weak, weak[::-1, ::-1]], -1), 0, 255).round().astype(np.uint8)


@check("P3 (v) hog", timeout=60)
def check_hog() -> str:
    from hw2lib.pedestrians.hog import cell_histograms

    for a, b in [(3, 5), (-4, 1), (2, -3), (0, 6), (5, 0), (-3, -3)]:
        _check_ramp(cell_histograms, a, b)
    _check_against_skimage()
    return "ramps of six orientations vote exactly as expected; hard-binned grey windows match skimage.feature.hog"


BINS = 9


def _votes(g_row: float, g_col: float, count: int) -> np.ndarray:
    """The 9 bins of ``count`` pixels of gradient (g_row, g_col): |g| split linearly between the two
    bins nearest theta = atan2(g_row, g_col) mod pi (bin k at k * 20 degrees)."""
    expected = np.zeros(BINS)
    theta = math.atan2(g_row, g_col) % math.pi
    pos = theta / (math.pi / BINS)
    k, f = int(pos) % BINS, pos - int(pos)
    expected[k] += count * math.hypot(g_row, g_col) * (1 - f)
    expected[(k + 1) % BINS] += count * math.hypot(g_row, g_col) * f
    return expected


def _bins(values: np.ndarray) -> str:
    shown = [f"bin {k} ({20 * k} deg) {v:.1f}" for k, v in enumerate(values) if abs(v) > 0.05]
    return ", ".join(shown) or "nothing"


def _check_ramp(cell_histograms, a: int, b: int, size: int = 32) -> None:
    """Interior cells of a ramp window: their 64 pixels all see g_row = 2a, g_col = 2b in the strongest
    (red) channel, so each cell's histogram is known exactly."""
    n = size // 8
    cells = np.asarray(cell_histograms(_ramp(a, b, size)))
    if cells.shape != (1, n, n, BINS):
        raise CheckFailed(f"a (1, {size}, {size}, 3) window should give cell histograms (1, {n}, {n}, 9), got "
                          f"{cells.shape}")
    expected = _votes(2 * a, 2 * b, 64)
    theta = math.degrees(math.atan2(2 * a, 2 * b) % math.pi)
    for r in range(1, n - 1):
        for c in range(1, n - 1):   # cells away from the window border
            got = cells[0, r, c]
            if not np.allclose(got, expected, rtol=1e-3, atol=1e-2):
                raise CheckFailed(
                    f"a ramp whose strongest (red) channel has gradient (g_row, g_col) = ({2 * a}, {2 * b}), theta = "
                    f"atan2(g_row, g_col) mod pi = {theta:.1f} deg: cell ({r}, {c}) got {_bins(got)}; expected "
                    f"{_bins(expected)} (64 pixels, |g| split linearly between the bins nearest theta)")


def _check_against_skimage():
    try:
        from skimage.feature import hog as skimage_hog
    except ImportError:  # test-only dependency
        return
    from hw2lib.pedestrians.hog import hog

    grey = np.random.default_rng(2).integers(0, 256, (2, 64, 32), dtype=np.uint8)
    ours = hog(np.repeat(grey[..., None], 3, -1), interpolate=False)[1].numpy()
    theirs = np.stack([skimage_hog(g, 9, (8, 8), (1, 1), block_norm="L2") for g in grey])
    inner = np.zeros((8, 4, 9), bool)
    inner[1:-1, 1:-1] = True  # border cells depend on how the window edge is padded
    if not np.allclose(ours[:, inner.ravel()], theirs[:, inner.ravel()], atol=1e-3):
        raise CheckFailed("on grey windows, with interpolate=False (each pixel wholly into bin floor(theta / 20 deg)) "
                          "and L2-normalised 1-cell blocks, the descriptor should equal skimage.feature.hog's")


def _striped_windows(rng, n: int, horizontal: bool) -> np.ndarray:
    """n uint8 windows (128, 64, 3) of 4-pixel stripes, horizontal (gradients along the rows: 90 degrees)
    or vertical (along the columns: 0 degrees), with a little noise so that no two are alike."""
    stripe = (np.arange(128 if horizontal else 64) // 4) % 2 * 160 + 40
    base = np.broadcast_to(stripe[:, None] if horizontal else stripe[None, :], (128, 64))
    noise = rng.integers(-8, 9, (n, 128, 64, 3))
    return np.clip(base[None, :, :, None] + noise, 0, 255).astype(np.uint8)


def _dominant_bin(rows: np.ndarray) -> np.ndarray:
    """The orientation bin with the most weight over all cells of each (N, 1152) HOG row."""
    return rows.reshape(len(rows), -1, 9).sum(axis=1).argmax(axis=1)


@check("P3 (vi) get_hog_data", timeout=60)
def check_get_hog_data() -> str:
    """Positives are horizontal stripes and negatives vertical ones, so each row's dominant orientation
    (90 against 0 degrees, 4-5 bins of 20 degrees apart) says which it came from; each row must also be
    the HOG of the window at its place (positives in order, then negatives)."""
    from hw2lib.pedestrians.hog import hog_descriptor
    from hw2lib.pedestrians.svm import get_hog_data

    rng = np.random.default_rng(4)
    sizes = {"train": (3, 2), "eval": (1, 2), "test": (2, 1)}
    dataset = {f"{s}_{kind}": _striped_windows(rng, n, horizontal=kind == "pos")
               for s, ns in sizes.items() for kind, n in zip(("pos", "neg"), ns, strict=True)}
    data = get_hog_data(dataset)
    for s, (n_pos, n_neg) in sizes.items():
        x, y = np.asarray(data[f"x_{s}"]), np.asarray(data[f"y_{s}"])
        if x.shape != (n_pos + n_neg, 1152) or y.shape != (n_pos + n_neg, 1):
            raise CheckFailed(f"x_{s} should be (N, 1152) and y_{s} (N, 1); got {x.shape} and {y.shape}")
        if not (np.all(y[:n_pos] == 1) and np.all(y[n_pos:] == -1)):
            raise CheckFailed(f"y_{s} should be +1 for the positives (first) and -1 for the negatives")
        dominant = _dominant_bin(x)
        pos_bins, neg_bins = set(dominant[:n_pos].tolist()), set(dominant[n_pos:].tolist())
        apart = len(pos_bins) == len(neg_bins) == 1 and min((p - q) % 9 for p in pos_bins for q in neg_bins) in (4, 5)
        if not apart:
            raise CheckFailed(f"x_{s}: the first {n_pos} rows should be the positives' HOG (horizontal stripes, 90 "
                              f"degrees) and the rest the negatives' (vertical stripes, 0 degrees); dominant bins "
                              f"{dominant.tolist()}")
        windows = [*dataset[f"{s}_pos"], *dataset[f"{s}_neg"]]
        wrong = [k for k, window in enumerate(windows) if not np.allclose(x[k], hog_descriptor(window[None])[0],
                                                                          atol=1e-5)]
        if wrong:
            raise CheckFailed(f"x_{s}: rows {wrong} are not the HOG descriptors of their windows ({s}_pos then "
                              f"{s}_neg, in order)")
    return "HOG rows and +-1 labels of each split, positives first"


### BEGIN HIDDEN TESTS
@check("P3 (iii) score", hidden=True)
def hidden_score_other_shapes() -> str:
    """Another batch size and dimension: one point of 7 features."""
    import hw2lib.pedestrians.svm as svm

    rng = np.random.default_rng(31)
    x, W, b = rng.normal(size=(1, 7)), rng.normal(size=(7, 1)), rng.normal(size=1)
    model = svm.LinearSVM(7)
    with torch.no_grad():
        model.W.copy_(torch.from_numpy(W.astype(np.float32)))
        model.b.copy_(torch.from_numpy(b.astype(np.float32)))
    y_est = np.asarray(model(torch.from_numpy(x.astype(np.float32))).detach(), float)
    if y_est.shape != (1, 1) or not np.allclose(y_est, x @ W - b, atol=1e-5):
        raise CheckFailed("one point of 7 features: y_est should be x W - b of shape (1, 1) (hidden test)")
    return "one point of 7 features (hidden)"


@check("P3 (iii) loss", hidden=True)
def hidden_loss_no_violation() -> str:
    """Every margin met: the hinge is 0, and so is its gradient; lambda = 0 leaves the hinge alone."""
    from hw2lib.handout import probes as worker_probes

    y = np.array([[1.0], [-1.0], [1.0]], np.float32)
    y_est = np.array([[1.5], [-2.0], [1.2]], np.float32)   # y * y_est > 1 everywhere
    W = np.array([[0.3], [-0.4]], np.float32)
    loss, hinge, d_y, _ = worker_probes.svm_loss_gradients(y_est, y, W, 0.0)
    if not (abs(hinge) < 1e-7 and abs(loss) < 1e-7):
        raise CheckFailed("every margin met, lambda = 0: the loss and its hinge part should be 0 (hidden test)")
    if d_y is not None and np.abs(d_y).max() > 1e-7:
        raise CheckFailed("every margin met: dL/dy_est should be 0 (hidden test)")
    return "no violated margin: zero loss and zero gradient (hidden)"


@check("P3 (iii) labels", hidden=True)
def hidden_labels_zeros() -> str:
    """All scores exactly 0 (an untrained SVM with b = 0): all +1."""
    import hw2lib.pedestrians.svm as svm

    labels = np.asarray(svm.predict_labels(torch.zeros(6, 1))).reshape(-1)
    if not np.array_equal(labels, np.ones(6)):
        raise CheckFailed("scores of exactly 0 should be labelled +1 (hidden test)")
    return "+1 at scores of exactly 0 (hidden)"


@check("P3 (v) hog", hidden=True)
def hidden_hog_flat_and_one_cell() -> str:
    """A flat window (zero gradient) votes nothing; a one-cell ramp (8 x 8) and a 2 x 3-cell window
    (16 x 24) of other slopes vote as geometry says, border pixels included in the one cell."""
    from hw2lib.pedestrians.hog import cell_histograms as histograms

    flat = np.asarray(histograms(np.full((2, 16, 16, 3), 77, np.uint8)))
    if flat.shape != (2, 2, 2, BINS) or not np.all(np.isfinite(flat)) or np.abs(flat).max() > 1e-6:
        raise CheckFailed(f"a flat window (zero gradient) should give all-zero histograms (2, 2, 2, 9); got shape "
                          f"{flat.shape}, largest {np.nanmax(np.abs(flat)) if flat.size else 0:.3g} (hidden test)")
    for a, b in [(1, -6), (-5, -2)]:
        one = np.asarray(histograms(_ramp(a, b, 8)))
        # interior 6 x 6 pixels see (2a, 2b); the 12 top / bottom ones (0, 2b), the 12 left / right ones (2a, 0)
        expected = _votes(2 * a, 2 * b, 36) + _votes(0, 2 * b, 12) + _votes(2 * a, 0, 12)
        if one.shape != (1, 1, 1, BINS) or not np.allclose(one[0, 0, 0], expected, rtol=1e-3, atol=1e-2):
            got = _bins(one.reshape(-1)) if one.size == BINS else f"shape {one.shape}"
            raise CheckFailed(f"a one-cell (8 x 8) ramp of gradient ({2 * a}, {2 * b}): got {got}; expected "
                              f"{_bins(expected)} (the window border's pixels have g = 0 across it) (hidden test)")
    wide = np.asarray(histograms(_ramp(6, 1, 32)[None, :16, :24]))
    if wide.shape != (1, 2, 3, BINS):
        raise CheckFailed(f"a 16 x 24 window should give (1, 2, 3, 9) cell histograms; got {wide.shape} (hidden test)")
    return "zero gradient, one cell and 2 x 3 cells (hidden)"


@check("P3 (vi) get_hog_data", hidden=True)
def hidden_hog_data_other_sizes() -> str:
    """Other split sizes and seed: one positive and three negatives."""
    from hw2lib.pedestrians.hog import hog_descriptor as descriptors
    from hw2lib.pedestrians.svm import get_hog_data as hog_rows

    rng = np.random.default_rng(41)
    dataset = {}
    for split in ("train", "eval", "test"):
        dataset[f"{split}_pos"] = _striped_windows(rng, 1, horizontal=True)
        dataset[f"{split}_neg"] = _striped_windows(rng, 3, horizontal=False)
    rows = hog_rows(dataset)
    x, y = np.asarray(rows["x_test"]), np.asarray(rows["y_test"])
    four = np.concatenate([dataset["test_pos"], dataset["test_neg"]])  # one positive, three negatives
    if (x.shape != (4, 1152) or y.shape != (4, 1) or not np.array_equal(y[:, 0], [1, -1, -1, -1])
            or not np.allclose(x, descriptors(four), atol=1e-5)):
        raise CheckFailed("one positive and three negatives: x_test (4, 1152) their HOG rows, positive first; y_test "
                          "[[1], [-1], [-1], [-1]] (hidden test)")
    return "one positive, three negatives (hidden)"


@check("P3 (iv) features", timeout=90, hidden=True)
def hidden_features_cross_term_boundary() -> str:
    """Another quadratic boundary, its x1 x2 term the largest (a hyperbola): features in which every
    quadratic boundary is a plane find it too (>= 97% agreement on new points; all monomials: 98%)."""
    import hw2lib.pedestrians.svm as svm

    W_true = np.array([-0.1, 0.05, -0.05, 0.02, -0.02, 0.3])   # weights of [1, x1, x2, x1^2, x2^2, x1 x2]
    rng = np.random.default_rng(7)
    x = rng.normal(size=(5000, 2)).astype(np.float32)
    x1, x2 = x[:, 0], x[:, 1]
    y = np.where(np.stack([np.ones(len(x)), x1, x2, x1**2, x2**2, x1 * x2], 1) @ W_true >= 0, 1, -1)
    trained = svm.train(svm.custom_features(x[:3000]), y[:3000, None].astype(np.float32),
                        svm.SVMParams(steps=4000, lr=0.1, lam=1e-4), gradient=FEATURES_GRADIENT)
    W, b = np.asarray(trained.model.W.detach(), float), np.asarray(trained.model.b.detach(), float)
    phi = np.asarray(svm.custom_features(x[3000:]), float)
    if phi.ndim != 2 or W.shape != (phi.shape[1], 1):
        raise CheckFailed("custom_features should give the same columns for every point (hidden test)")
    agree = float(np.mean(np.where(phi @ W[:, 0] - b.reshape(-1)[0] >= 0, 1, -1) == y[3000:]))
    if agree < 0.97:
        raise CheckFailed(f"on a quadratic boundary whose x1 x2 term is the largest, an SVM on your features agrees "
                          f"with it on {agree:.1%} of new points; expected >= 97% (every quadratic term) (hidden test)")
    return f"a cross-term boundary found on {agree:.1%} of new points (hidden)"
### END HIDDEN TESTS
