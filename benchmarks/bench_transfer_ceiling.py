"""Problem 4: how far a linear head on the 1280-d bottleneck goes on the rendered sign set (issue target 0.95).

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
from pathlib import Path

import numpy as np
import torch


def _features(root, split):
    from hw2lib.sim.sign_dataset import LABELS
    from hw2lib.transfer import bottlenecks as bn
    from hw2lib.transfer.images import label_folders

    folders = label_folders(root / split)
    files = [f for label in LABELS for f in folders[label]]
    y = np.array([LABELS.index(label) for label in LABELS for _ in folders[label]])
    return files, bn.bottlenecks(files, progress=False), y


def _strata_rows(root, predicted: dict) -> list[dict]:
    """accuracy_by_stratum over train/ and test/ together; predicted: {split: (files, y, predicted labels)}."""
    from hw2lib.sim.sign_dataset import LABELS, read_views
    from hw2lib.transfer.evaluate import accuracy_by_stratum

    views, merged = read_views(root), {}
    for split, (files, y, p) in predicted.items():
        wrong = [{"file": f.relative_to(root / split).as_posix(), "predicted": LABELS[b]}
                 for f, a, b in zip(files, y, p, strict=True) if a != b]
        for r in accuracy_by_stratum({"n_images": len(files), "misclassified_as": wrong}, views, split):
            m = merged.setdefault((r["label"], r["stratum"]), {**r, "n": 0, "correct": 0})
            m["n"], m["correct"] = m["n"] + r["n"], m["correct"] + r["correct"]
    return [{**r, "accuracy": r["correct"] / r["n"]} for r in merged.values()]


def main():
    from sklearn.linear_model import LogisticRegression

    from hw2lib.paths import GENERATED_DIR
    from hw2lib.sim.sign_dataset import LABELS, write_signs
    from hw2lib.transfer import bottlenecks as bn
    from hw2lib.transfer import retrain as rt

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs=2, default=(0, 1), metavar=("TRAIN", "TEST"))
    args = parser.parse_args()
    torch.set_num_threads(2)
    train_seed, test_seed = args.seeds
    roots = []
    for seed in (train_seed, test_seed):
        out = None if seed == 0 else GENERATED_DIR / f"signs-seed{seed}"
        roots.append(Path(write_signs(seed=seed, size="full", out=out)["dir"]))
    labels, sets = rt.split_image_lists(roots[0] / "train")
    x = {s: bn.bottlenecks(files, progress=False) for s, (files, _) in sets.items()}
    y = {s: ys for s, (_, ys) in sets.items()}
    assert labels == list(LABELS)
    layer, _ = rt.train_final_layer(x, y, len(labels), progress=False)
    pool = {split: _features(roots[1], split) for split in ("train", "test")}
    n_pool = sum(len(f) for f, _, _ in pool.values())

    def per_class(predict):
        p = {split: (files, ys, predict(xs)) for split, (files, xs, ys) in pool.items()}
        y_all = np.concatenate([ys for _, ys, _ in p.values()])
        p_all = np.concatenate([ps for _, _, ps in p.values()])
        return np.mean([np.mean(p_all[y_all == k] == k) for k in range(len(labels))]), p

    def retrained(xs):
        with torch.no_grad():
            return layer(torch.from_numpy(xs)).argmax(1).numpy()

    print(f"train: seed {train_seed} train/ ({len(y['training'])} images after the 10/10 % split); "
          f"test: seed {test_seed} train/ + test/ ({n_pool} images)")
    print(f"{'linear head':<40}{'accuracy':>10}{'target':>10}")
    accuracy, predicted = per_class(retrained)
    print(f"{'hw2 retrain defaults':<40}{accuracy:>10.3f}{'0.95':>10}")
    x_all = np.concatenate([x["training"], x["validation"], x["testing"]])
    y_all = np.concatenate([y["training"], y["validation"], y["testing"]])
    for C in (0.01, 0.1, 1.0, 10.0):
        fit = LogisticRegression(C=C, max_iter=5000).fit(x_all, y_all)
        print(f"{f'logistic regression, C {C:g}':<40}{per_class(fit.predict)[0]:>10.3f}")

    rows = _strata_rows(roots[1], predicted)
    print(f"\nhw2 retrain's head by stratum (seed {test_seed}, {n_pool} images)")
    for r in rows:
        print(f"{'  ' + r['label'] + ': ' + r['stratum']:<44}{r['accuracy']:>6.3f}   ({r['correct']}/{r['n']})")

    _without_hard_cases(roots[1], predicted)


def _without_hard_cases(root, predicted: dict) -> None:
    """The retrain head's mean class accuracy on the images left when small stop signs and/or close-up
    look-alikes are taken out; predicted: {split: (files, y, predicted labels)}."""
    from hw2lib.sim.sign_dataset import LABELS, read_views

    views, right = read_views(root), {}
    for split, (files, ys, ps) in predicted.items():
        for f, a, b in zip(files, ys, ps, strict=True):
            right[f"{split}/{f.relative_to(root / split).as_posix()}"] = a == b
    print("\nhw2 retrain's head on the same images without the hard cases (mean of the class accuracies)")
    for min_width in (0, 65, 80):
        for lookalikes in (True, False):
            keep = {k: v for k, v in views.items() if k in right
                    and (v["label"] != "stop_sign" or v["sign_width_px"] >= min_width)
                    and (lookalikes or not v["close_lookalike"])}
            acc = np.mean([np.mean([right[k] for k, v in keep.items() if v["label"] == label]) for label in LABELS])
            what = f"stop signs >= {min_width} px" if min_width else "every stop sign"
            what += ", look-alikes kept" if lookalikes else ", no close-up look-alike"
            print(f"{'  ' + what:<52}{acc:>7.3f}   ({len(keep)} images)")


if __name__ == "__main__":
    main()
