"""Problem 4: how far a linear head on the 1280-d bottleneck goes on the rendered sign set (target 0.95).

    python benchmarks/bench_transfer_ceiling.py [--seeds 0 1]

Trains on the first seed's train/ folder and tests on every image (train/ and test/) of the second seed's
set, 1440 images from scenes the head never saw, so the figure is not one 240-image draw:
- `hw2 retrain`'s head (the defaults: 1000 steps, learning rate 0.01, batches of 100), and
- logistic regression fitted to convergence (scikit-learn, the test-only dependency), C from 0.01 to 10:
  the best any linear head on the average-pooled bottleneck reaches;
then per stratum of views.json, and what the retrain head would score if the set held no stop sign under
65 or 80 px and no close-up look-alike (the cases a whole-image average cannot see or tell apart).
Both sets are rendered once and cached (the second under data/generated/signs-seed<N>).
"""

import argparse
import tempfile
from pathlib import Path

import numpy as np
import torch

SPLITS = ("train", "test")


def _features(root):
    """Bottlenecks and label indices of every image under root/<label>/ (for logistic regression)."""
    from hw2lib.transfer import bottlenecks as bn
    from hw2lib.transfer.data import LABELS
    from hw2lib.transfer.images import label_folders

    folders = label_folders(root)
    files = [f for label in LABELS for f in folders[label]]
    return bn.bottlenecks(files, progress=False), np.array([LABELS.index(f.parent.name) for f in files])


def _mean_class_accuracy(confusion) -> float:
    confusion = np.asarray(confusion)
    return float(np.mean(np.diag(confusion) / confusion.sum(axis=1)))


def _strata_rows(results: dict, views: dict) -> list[dict]:
    """accuracy_by_stratum over the splits' `classify` results together."""
    from hw2lib.transfer.evaluate import accuracy_by_stratum

    merged = {}
    for split, result in results.items():
        for r in accuracy_by_stratum(result, views, split):
            m = merged.setdefault((r["label"], r["stratum"]), {**r, "n": 0, "correct": 0})
            m["n"], m["correct"] = m["n"] + r["n"], m["correct"] + r["correct"]
    return [{**r, "accuracy": r["correct"] / r["n"]} for r in merged.values()]


def main():
    from sklearn.linear_model import LogisticRegression

    from hw2lib.datasets.stop_signs import read_views, write_signs
    from hw2lib.paths import GENERATED_DIR
    from hw2lib.transfer.classifier import classify
    from hw2lib.transfer.retrain import retrain

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs=2, default=(0, 1), metavar=("TRAIN", "TEST"))
    args = parser.parse_args()
    torch.set_num_threads(2)
    train_seed, test_seed = args.seeds
    roots = []
    for seed in (train_seed, test_seed):
        out = None if seed == 0 else GENERATED_DIR / f"signs-seed{seed}"
        roots.append(Path(write_signs(seed=seed, size="full", out=out)["dir"]))
    with tempfile.TemporaryDirectory() as model:
        info = retrain(roots[0] / "train", model_dir=model, progress=False)
        results = {split: classify(roots[1] / split, model, progress=False) for split in SPLITS}
    n_pool = sum(r["n_images"] for r in results.values())
    print(f"train: seed {train_seed} train/ ({info['n_per_set']['training']} images after the 10/10 % split); "
          f"test: seed {test_seed} train/ + test/ ({n_pool} images)")
    print(f"{'linear head':<40}{'accuracy':>10}{'target':>10}")
    accuracy = _mean_class_accuracy(sum(np.asarray(r["confusion"]) for r in results.values()))
    print(f"{'hw2 retrain defaults':<40}{accuracy:>10.3f}{'0.95':>10}")
    x_train, y_train = _features(roots[0] / "train")
    pool = [_features(roots[1] / split) for split in SPLITS]
    x_pool, y_pool = np.concatenate([x for x, _ in pool]), np.concatenate([y for _, y in pool])
    for C in (0.01, 0.1, 1.0, 10.0):
        predicted = LogisticRegression(C=C, max_iter=5000).fit(x_train, y_train).predict(x_pool)
        confusion = np.zeros((3, 3), int)
        np.add.at(confusion, (y_pool, predicted), 1)
        print(f"{f'logistic regression, C {C:g}':<40}{_mean_class_accuracy(confusion):>10.3f}")

    views = read_views(roots[1])
    print(f"\nhw2 retrain's head by stratum (seed {test_seed}, {n_pool} images)")
    for r in _strata_rows(results, views):
        print(f"{'  ' + r['label'] + ': ' + r['stratum']:<44}{r['accuracy']:>6.3f}   ({r['correct']}/{r['n']})")
    _without_hard_cases(results, views)


def _without_hard_cases(results: dict, views: dict) -> None:
    """The retrain head's mean class accuracy on the images left when small stop signs and/or close-up
    look-alikes are taken out."""
    from hw2lib.transfer.data import LABELS

    wrong = {f"{split}/{f}" for split, r in results.items() for f in r["misclassified"]}
    print("\nhw2 retrain's head on the same images without the hard cases (mean of the class accuracies)")
    for min_width in (0, 65, 80):
        for lookalikes in (True, False):
            keep = {k: v for k, v in views.items() if k.split("/")[0] in results
                    and (v["label"] != "stop_sign" or v["sign_width_px"] >= min_width)
                    and (lookalikes or not v["close_lookalike"])}
            right = {label: [k not in wrong for k, v in keep.items() if v["label"] == label] for label in LABELS}
            acc = np.mean([np.mean(r) for r in right.values()])
            what = f"stop signs >= {min_width} px" if min_width else "every stop sign"
            what += ", look-alikes kept" if lookalikes else ", no close-up look-alike"
            print(f"{'  ' + what:<52}{acc:>7.3f}   ({len(keep)} images)")


if __name__ == "__main__":
    main()
