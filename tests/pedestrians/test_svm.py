"""The soft-margin linear SVM (Problem 3): loss, training, toy accuracy, HOG accuracy, logs."""

import numpy as np
import pytest
import torch

from hw2lib.pedestrians import svm
from hw2lib.pedestrians.svm import SVMParams


def noise_free_labels(x):
    x1, x2 = x[:, 0], x[:, 1]
    return np.where(np.stack([np.ones(len(x)), x1, x2, x1**2, x2**2, x1 * x2], 1) @ svm.TOY_W >= 0, 1.0, -1.0)


def test_loss_is_mean_hinge_plus_lambda_norm():
    rng = np.random.default_rng(0)
    x, y = rng.normal(size=(7, 3)), np.sign(rng.normal(size=(7, 1)))
    W, b = rng.normal(size=(3, 1)), rng.normal(size=1)
    hinge = np.mean([max(0.0, 1 - y[i, 0] * (x[i] @ W[:, 0] - b[0])) for i in range(7)])
    model = svm.LinearSVM(3)
    with torch.no_grad():
        model.W.copy_(torch.tensor(W))
        model.b.copy_(torch.tensor(b))
    y_est = model(torch.tensor(x, dtype=torch.float32))
    assert y_est.shape == (7, 1) and model.W.shape == (3, 1) and model.b.shape == (1,)
    loss, h = svm.svm_loss(y_est, torch.tensor(y, dtype=torch.float32), model.W, 0.3)
    assert float(h.detach()) == pytest.approx(hinge, rel=1e-5)
    assert float(loss.detach()) == pytest.approx(hinge + 0.3 * np.sum(W**2), rel=1e-5)
    np.testing.assert_array_equal(svm.predict_labels(y_est).numpy()[:, 0], np.where(x @ W[:, 0] - b >= 0, 1, -1))


def test_minimiser_matches_an_exact_svm_solver():
    # (1/n) sum hinge + lam ||W||^2 is C sum hinge + ||W||^2 / 2 with C = 1 / (2 n lam), b unpenalised:
    # libsvm's exact solution of that problem is the reference
    sk = pytest.importorskip("sklearn.svm")
    rng = np.random.default_rng(1)
    x = np.vstack([rng.normal([3, 3], 0.5, (200, 2)), rng.normal([-3, -3], 0.5, (200, 2))])
    y = np.r_[np.ones(200), -np.ones(200)][:, None]
    lam = 1e-2
    exact = sk.SVC(kernel="linear", C=1 / (2 * len(x) * lam)).fit(x, y[:, 0])
    trained = svm.train(x, y, SVMParams(lr=0.05, lam=lam, steps=10000))
    assert trained.evaluate(x, y) == 1.0
    np.testing.assert_allclose(trained.model.W.detach().numpy()[:, 0], exact.coef_[0], atol=0.01)
    assert float(trained.model.b.detach()) == pytest.approx(-exact.intercept_[0], abs=0.01)
    assert trained.margin == pytest.approx(2 / np.linalg.norm(exact.coef_[0]), rel=0.03)


def test_toy_data_follows_the_quadratic_and_is_seeded():
    d = svm.toy_data(0)
    assert d["x_train"].shape == (5000, 2) and d["y_train"].shape == (5000, 1)
    assert len(d["x_eval"]) == len(d["x_test"]) == 1000
    agree = np.mean(noise_free_labels(d["x_train"]) == d["y_train"][:, 0])
    assert 0.9 < agree < 0.97  # noise 0.02 on a quadratic of size ~0.1 flips about 7 %
    np.testing.assert_array_equal(svm.toy_data(0)["x_test"], d["x_test"])
    assert not np.array_equal(svm.toy_data(1)["x_test"], d["x_test"])


@pytest.fixture(scope="module")
def toy_runs():
    d = svm.toy_data(0)
    runs = {}
    for name, f in svm.FEATURES.items():
        trained = svm.train(f(d["x_train"]), d["y_train"], svm.DEFAULTS["toy"])
        runs[name] = (trained, trained.predict(f(d["x_test"])))
    return d, runs


NOISE_FLOOR = 0.9275  # the true quadratic boundary's expected accuracy on the noisy toy labels (below)


def test_the_noise_floor_of_the_toy_labels():
    """The expected accuracy of the noise-free boundary on labels sign(phi . w + 0.02 N(0, 1)) is
    E[Phi(|phi . w| / 0.02)] over x ~ N(0, I2): 92.75 %, computed here by quadrature on 4 million points."""
    from scipy.special import ndtr

    x = np.random.default_rng(123).standard_normal((4_000_000, 2))
    x1, x2 = x[:, 0], x[:, 1]
    margin = np.stack([np.ones(len(x)), x1, x2, x1**2, x2**2, x1 * x2], 1) @ svm.TOY_W
    assert float(np.mean(ndtr(np.abs(margin) / svm.TOY_NOISE))) == pytest.approx(NOISE_FLOOR, abs=5e-4)


def test_custom_features_reach_the_noise_floor(toy_runs):
    d, runs = toy_runs
    pred = runs["custom"][1]
    assert np.mean(pred == noise_free_labels(d["x_test"])) >= 0.97  # the true boundary, found
    # 1000 test labels: the floor's sampling sd is 0.008; a point below it is allowed, no more
    assert np.mean(pred == d["y_test"][:, 0]) >= NOISE_FLOOR - 0.01


def test_identity_features_miss_the_lower_branch(toy_runs):
    d, runs = toy_runs
    pred, y = runs["identity"][1], d["y_test"][:, 0]
    assert 0.75 < np.mean(pred == y) < 0.88
    # the positives lie on both sides of the hyperbola 0.09 x2^2 + 0.1 x2 - 0.04 x1^2 = 0: a line keeps the upper
    # side and gives up the lower one, so most errors are positives far below (x2 < -1) called negative
    wrong = pred != y
    lower_positive = (y == 1) & (d["x_test"][:, 1] < -0.8)
    assert np.mean(lower_positive[wrong]) > 0.5
    assert np.mean(pred[lower_positive] == -1) > 0.8


def test_training_goes_through_the_student_loss_and_equals_the_hand_written_subgradient(monkeypatch):
    d = svm.toy_data(0)
    x, p = svm.custom_features(d["x_train"]), SVMParams(steps=2000, lr=0.1, lam=1e-3)
    auto = svm.train(x, d["y_train"], p)
    hand = svm.train(x, d["y_train"], p, gradient="hand-written")
    np.testing.assert_allclose(auto.model.W.detach().numpy(), hand.model.W.detach().numpy(), atol=1e-4)
    assert float(auto.model.b.detach()) == pytest.approx(float(hand.model.b.detach()), abs=1e-4)
    assert sorted(auto.history) == sorted(hand.history)
    np.testing.assert_allclose([auto.history[k][:4] for k in auto.history], [hand.history[k][:4] for k in hand.history],
                               rtol=1e-4, atol=1e-5)
    # the default trains on svm_loss: a loss with twice the hinge gives another W, the hand-written one does not
    intact_loss = svm.svm_loss
    monkeypatch.setattr(svm, "svm_loss", lambda y_est, y, W, lam: (lambda lo, h: (lo + h, 2 * h))(
        *intact_loss(y_est, y, W, lam)))
    assert not np.allclose(svm.train(x, d["y_train"], p).model.W.detach().numpy(), auto.model.W.detach().numpy(),
                           atol=1e-3)
    np.testing.assert_array_equal(svm.train(x, d["y_train"], p, gradient="hand-written").model.W.detach().numpy(),
                                  hand.model.W.detach().numpy())
    with pytest.raises(ValueError, match="gradient"):
        svm.train(x, d["y_train"], p, gradient="newton")


def test_training_is_seeded():
    d = svm.toy_data(0)
    a = svm.train(d["x_train"], d["y_train"], SVMParams(steps=300, seed=3)).model.W.detach()
    b = svm.train(d["x_train"], d["y_train"], SVMParams(steps=300, seed=3)).model.W.detach()
    c = svm.train(d["x_train"], d["y_train"], SVMParams(steps=300, seed=4)).model.W.detach()
    assert torch.equal(a, b) and not torch.equal(a, c)


def test_tensorboard_logs_and_checkpoints(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    d = svm.toy_data(0)
    x = svm.custom_features(d["x_train"])
    trained = svm.train(x, d["y_train"], SVMParams(steps=2000), svm.custom_features(d["x_eval"]), d["y_eval"],
                        logdir=tmp_path, checkpoint_dir=tmp_path)
    acc = EventAccumulator(str(tmp_path), size_guidance={"histograms": 0, "scalars": 0})
    acc.Reload()
    tags = acc.Tags()
    assert {"train/loss", "train/hinge", "train/accuracy", "train/margin", "eval/accuracy"} <= set(tags["scalars"])
    assert "svm/weights" in tags["histograms"] and tags["graph"]
    assert len(acc.Scalars("train/loss")) == 20
    margin = acc.Scalars("train/margin")[-1].value
    assert margin == pytest.approx(2 / np.linalg.norm(trained.model.W.detach().numpy()), rel=1e-4)
    assert sorted(p.name for p in tmp_path.glob("*.pt")) == ["ckpt-1000.pt", "model.pt"]
    loaded = svm.load(tmp_path)
    np.testing.assert_array_equal(svm.predict_labels(loaded(torch.tensor(x))).numpy()[:, 0], trained.predict(x))


def test_fx_graph_of_the_objective():
    objective = svm.Objective(svm.LinearSVM(5), 0.1)
    gm = torch.fx.symbolic_trace(objective)
    ops = [n.target for n in gm.graph.nodes if n.op in ("call_function", "call_method")]
    assert len(ops) >= 5
    x, y = torch.randn(4, 5), torch.ones(4, 1)
    assert torch.allclose(gm(x, y), objective(x, y))


def _sklearn_accuracy(h):
    sk = pytest.importorskip("sklearn.svm")
    best = max((sk.LinearSVC(C=C, max_iter=20000).fit(h["x_train"], h["y_train"][:, 0]) for C in (0.01, 0.1, 1, 10)),
               key=lambda m: m.score(h["x_eval"], h["y_eval"][:, 0]))
    return best.score(h["x_test"], h["y_test"][:, 0])


def test_hog_svm_on_windows_matches_sklearn(window_set):
    h = svm.get_hog_data(window_set)
    assert h["x_train"].shape == (500, 1152) and h["y_train"].shape == (500, 1)
    assert (h["y_train"][:200] == 1).all() and (h["y_train"][200:] == -1).all()
    ours = svm.train(h["x_train"], h["y_train"], svm.DEFAULTS["hog"]).evaluate(h["x_test"], h["y_test"])
    assert ours >= 0.9
    assert ours >= _sklearn_accuracy(h) - 0.01


def test_hog_svm_on_real_windows(real_windows):
    h = svm.get_hog_data(real_windows)
    trained = svm.train(h["x_train"], h["y_train"], svm.DEFAULTS["hog"])
    assert trained.evaluate(h["x_test"], h["y_test"]) >= 0.90


def test_hog_svm_on_the_rendered_set():
    from hw2lib.paths import GENERATED_DIR

    path = GENERATED_DIR / "pedestrian_dataset.npz"
    if not path.exists():
        pytest.skip(f"no rendered set at {path} (`hw2 data pedestrians` makes it)")
    with np.load(path) as z:
        h = svm.get_hog_data({k: z[k] for k in ("train_pos", "train_neg", "eval_pos", "eval_neg", "test_pos",
                                                 "test_neg")})
    if len(h["x_train"]) < 3000:
        pytest.skip(f"{path} is a quick set ({len(h['x_train'])} training windows); the figures are for the full one")
    ours = svm.train(h["x_train"], h["y_train"], svm.DEFAULTS["hog"]).evaluate(h["x_test"], h["y_test"])
    assert ours >= 0.95
    assert ours >= _sklearn_accuracy(h) - 0.01
