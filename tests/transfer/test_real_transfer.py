"""The figures of the issue on the full rendered set: rendered test accuracy, both/ hit rates, real photos.

The full set is rendered (cached in data/generated/signs) and a final layer retrained with `hw2 retrain`'s
defaults; nothing here is tuned on the real photos (they are only measured). The real-photo check
skips with a reason when ../shared/data/stop_signs_real_dev is absent.
"""

import pytest

from hw2lib.transfer.evaluate import REAL_STOP_SIGNS, real_stop_signs_dir


@pytest.fixture(scope="module")
def full(tmp_path_factory):
    from pathlib import Path

    from hw2lib.transfer.classifier import load_classifier
    from hw2lib.transfer.data import write_signs
    from hw2lib.transfer.retrain import retrain

    root = Path(write_signs(seed=0, size="full")["dir"])
    model = tmp_path_factory.mktemp("full_model")
    info = retrain(root / "train", model_dir=model, progress=False)
    return root, model, info, load_classifier(model)


def test_rendered_test_accuracy(full):
    from hw2lib.transfer.classifier import classify

    root, model, _, _ = full
    result = classify(root / "test", model, progress=False)
    assert result["accuracy"] >= 0.95, result["confusion"]


def test_hit_rates_brute_and_conv(full):
    from hw2lib.transfer.evaluate import hit_rates

    root, _, _, clf = full
    hits = hit_rates(clf, root / "both")
    for scheme in ("brute", "conv"):
        for label in ("stop_sign", "pedestrian"):
            assert hits[scheme][label] >= 0.8, hits


def test_real_stop_signs_balanced_accuracy(full):
    if real_stop_signs_dir() is None:
        pytest.skip(f"real stop-sign photos not found at {REAL_STOP_SIGNS} (set HW2_STOP_SIGNS_REAL)")
    from hw2lib.transfer.evaluate import stop_sign_or_not

    real = stop_sign_or_not(full[3])
    assert real["balanced_accuracy"] >= 0.9, {k: real[k] for k in ("balanced_accuracy", "recall", "specificity")}
