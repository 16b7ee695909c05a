"""Problem 4's headline figures on the full rendered set: rendered test accuracy, both/ hit rates, real photos.

The full set is rendered (cached in data/generated/signs) and a final layer retrained with `hw2 retrain`'s
defaults; nothing here is tuned on the real photos (they are only measured). The real-photo check
skips with a reason when ../shared/data/stop_signs_real_dev is absent.
"""

import pytest

from hw2lib.transfer.evaluate import REAL_STOP_SIGNS, real_stop_signs_dir


@pytest.fixture(scope="module")
def full(tmp_path_factory):
    from pathlib import Path

    from hw2lib.datasets.stop_signs import write_signs
    from hw2lib.transfer.classifier import load_classifier
    from hw2lib.transfer.retrain import retrain

    root = Path(write_signs(seed=0, size="full")["dir"])
    model = tmp_path_factory.mktemp("full_model")
    info = retrain(root / "train", model_dir=model, progress=False)
    return root, model, info, load_classifier(model)


# Targets: rendered test accuracy at least 0.92 (a linear head on the pooled bottleneck: by
# benchmarks/bench_transfer_ceiling.py no linear head tried gets much past it, the errors being the small
# signs and the close-up look-alikes, views.json), real-photo balanced accuracy at least 0.90, both/ hit
# rates at least 0.8. Measured on the full set (seed 0, dataset v7): rendered test accuracy 0.92
# (validation 0.91); both/ hit rates brute 1.00 / 1.00, conv 0.96 (sign) / 0.88 (person).
RENDERED_TARGET = 0.92


@pytest.fixture(scope="module")
def rendered(full):
    from hw2lib.transfer.classifier import classify
    from hw2lib.transfer.evaluate import hit_rates

    root, model, _, clf = full
    return classify(root / "test", model, progress=False), hit_rates(clf, root / "both")


def test_rendered_test_accuracy_target(rendered):
    assert rendered[0]["accuracy"] >= RENDERED_TARGET, rendered[0]["confusion"]


def test_large_signs_and_plain_negatives_are_right(full, rendered):
    """By views.json: stop signs 80 px and wider are right at >= 0.95, negatives with no sign close up at
    >= 0.9 (where the errors are, small signs and close-up look-alikes, is measured, not asserted)."""
    from hw2lib.datasets.stop_signs import read_views
    from hw2lib.transfer.evaluate import accuracy_by_stratum

    rows = accuracy_by_stratum(rendered[0], read_views(full[0]))
    large = [r for r in rows if r["label"] == "stop_sign" and r["width_px"] and r["width_px"][0] >= 80]
    assert sum(r["correct"] for r in large) >= 0.95 * sum(r["n"] for r in large), rows
    plain = next(r for r in rows if (r["label"], r["stratum"]) == ("neg", "no sign close up"))
    assert plain["accuracy"] >= 0.9, rows


def test_hit_rates_target(rendered):
    hits = rendered[1]
    assert all(hits[s][c] >= 0.8 for s in ("brute", "conv") for c in ("stop_sign", "pedestrian")), hits


def test_real_stop_signs_balanced_accuracy(full):
    if real_stop_signs_dir() is None:
        pytest.skip(f"real stop-sign photos not found at {REAL_STOP_SIGNS} (set HW2_STOP_SIGNS_REAL)")
    from hw2lib.transfer.evaluate import stop_sign_or_not

    real = stop_sign_or_not(full[3])
    assert real["balanced_accuracy"] >= 0.9, {k: real[k] for k in ("balanced_accuracy", "recall", "specificity")}
