"""Rendered-to-real transfer of Problem 3's HOG + linear SVM, side by side with a real-trained SVM.

Rendered-trained: a linear SVM (sklearn LinearSVC) on HOG of the rendered set's train split (seed
--seed); C and the decision threshold are picked on the rendered set of another seed (--val-seed,
its eval split) only. It is then scored on every real Penn-Fudan window (all three splits) and on
the real test split alone. Real-trained: the same SVM trained on the real train split, C and
threshold picked on the real eval split, scored on the real test split. Balanced accuracy (mean of
the recalls of people and background) and ROC AUC.

    python benchmarks/bench_pedestrian_transfer.py [--seed 0] [--val-seed 1] [--n-scale 1] [--hog both]

The real windows are read from ../shared/data/pedestrians_real_dev (HW2_SHARED_DATA's parent);
without them the script says so and exits 0.
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import hog_numpy  # noqa: E402

from hw2lib.cli.data import write_pedestrians  # noqa: E402
from hw2lib.datasets import pedestrian_windows  # noqa: E402
from hw2lib.pedestrians import data  # noqa: E402

C_GRID = (0.003, 0.01, 0.03, 0.1, 0.3, 1.0)


def balanced_accuracy(scores_pos, scores_neg, threshold=0.0) -> float:
    return 0.5 * (np.mean(scores_pos > threshold) + np.mean(scores_neg <= threshold))


def auc(scores_pos, scores_neg) -> float:
    """P(score of a random positive > score of a random negative), ties half (Mann-Whitney U)."""
    from scipy.stats import rankdata

    ranks = rankdata(np.concatenate([scores_pos, scores_neg]))
    n_p, n_n = len(scores_pos), len(scores_neg)
    return float((ranks[:n_p].sum() - n_p * (n_p + 1) / 2) / (n_p * n_n))


def fit(X_pos, X_neg, C):
    from sklearn.svm import LinearSVC

    X = np.vstack([X_pos, X_neg])
    y = np.r_[np.ones(len(X_pos)), -np.ones(len(X_neg))]
    return LinearSVC(C=C, class_weight="balanced", max_iter=5000, random_state=0).fit(X, y)


def best_threshold(scores_pos, scores_neg) -> float:
    """The threshold of highest balanced accuracy (midpoint between neighbouring scores)."""
    s = np.unique(np.concatenate([scores_pos, scores_neg]))
    candidates = np.r_[s[0] - 1, (s[1:] + s[:-1]) / 2, s[-1] + 1]
    values = [balanced_accuracy(scores_pos, scores_neg, t) for t in candidates]
    best = np.flatnonzero(np.isclose(values, max(values)))
    return float(candidates[best[len(best) // 2]])


def select(train, val, tag):
    """C and threshold of best balanced accuracy on `val` (the threshold's own fit on val)."""
    best = None
    for C in C_GRID:
        model = fit(train[f"{tag}_pos"], train[f"{tag}_neg"], C)
        sp, sn = model.decision_function(val["pos"]), model.decision_function(val["neg"])
        score = balanced_accuracy(sp, sn)
        if best is None or score > best[0] + 1e-9:
            best = (score, C, model, best_threshold(sp, sn))
    return best[1:]


def run(seed, val_seed, n_scale, hog_names, real_path):
    start = time.perf_counter()
    rendered = {}
    for s in sorted({seed, val_seed}):
        path = data.default_path()  # `hw2 data pedestrians`'s file when it is this seed's, else a file of its own
        if data.read_meta(path) != data._meta(s, n_scale, pedestrian_windows.VERSION):
            path = path.with_name(f"pedestrian_dataset_seed{s}_x{n_scale:g}.npz")
        write_pedestrians(seed=s, out=path, n_scale=n_scale)
        rendered[s] = data.load_npz(path)
    render_s = time.perf_counter() - start
    with np.load(real_path) as z:
        real = {k: z[k] for k in data.KEYS}
    real_all = {"pos": np.concatenate([real[f"{s}_pos"] for s in data.SPLITS]),
                "neg": np.concatenate([real[f"{s}_neg"] for s in data.SPLITS])}
    rows = []
    for name in hog_names:
        hog = hog_numpy.HOGS[name]
        R = {k: hog(rendered[seed][k]) for k in ("train_pos", "train_neg")}
        V = {"pos": hog(rendered[val_seed]["eval_pos"]), "neg": hog(rendered[val_seed]["eval_neg"])}
        A = {k: hog(v) for k, v in real_all.items()}
        T = {"pos": hog(real["test_pos"]), "neg": hog(real["test_neg"])}
        C, model, thr = select(R, V, "train")
        sp, sn = model.decision_function(A["pos"]), model.decision_function(A["neg"])
        tp, tn = model.decision_function(T["pos"]), model.decision_function(T["neg"])
        RT = {k: hog(real[k]) for k in ("train_pos", "train_neg")}
        RV = {"pos": hog(real["eval_pos"]), "neg": hog(real["eval_neg"])}
        C_real, model_real, thr_real = select(RT, RV, "train")
        rp, rn = model_real.decision_function(T["pos"]), model_real.decision_function(T["neg"])
        rows.append({"hog": name, "C": C, "threshold": thr,
                     "rendered_all_bacc": balanced_accuracy(sp, sn),
                     "rendered_all_bacc_thr": balanced_accuracy(sp, sn, thr),
                     "rendered_all_auc": auc(sp, sn), "rendered_test_bacc": balanced_accuracy(tp, tn),
                     "rendered_test_auc": auc(tp, tn),
                     "recall_people": float(np.mean(sp > 0)), "recall_background": float(np.mean(sn <= 0)),
                     "C_real": C_real, "real_test_bacc": balanced_accuracy(rp, rn, 0.0),
                     "real_test_auc": auc(rp, rn),
                     "rendered_val_bacc": balanced_accuracy(model.decision_function(V["pos"]),
                                                            model.decision_function(V["neg"]))})
    return rows, render_s


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--val-seed", type=int, default=1)
    parser.add_argument("--n-scale", type=float, default=1.0)
    parser.add_argument("--hog", choices=["original", "dalal-triggs", "both"], default="both")
    args = parser.parse_args(argv)
    real_path = data.real_dev_path()
    if not real_path.is_file():
        print(f"bench_pedestrian_transfer: real windows not found at {real_path} (set HW2_SHARED_DATA); skipped")
        return 0
    names = ["original", "dalal-triggs"] if args.hog == "both" else [args.hog]
    rows, render_s = run(args.seed, args.val_seed, args.n_scale, names, real_path)
    print(f"rendered sets: seed {args.seed} (train) and {args.val_seed} (C, threshold), n_scale {args.n_scale:g}, "
          f"{render_s:.0f} s to render or load")
    print(f"{'HOG':<13} {'trained on':<9} {'tested on':<22} {'bal. acc':>8} {'AUC':>6}  notes")
    for r in rows:
        print(f"{r['hog']:<13} {'rendered':<9} {'real, all splits':<22} {r['rendered_all_bacc']:8.3f} "
              f"{r['rendered_all_auc']:6.3f}  C={r['C']:g}, recall people {r['recall_people']:.3f} / background "
              f"{r['recall_background']:.3f}; threshold from rendered val {r['threshold']:+.2f}: "
              f"{r['rendered_all_bacc_thr']:.3f}; rendered val {r['rendered_val_bacc']:.3f}")
        print(f"{'':<13} {'rendered':<9} {'real test split':<22} {r['rendered_test_bacc']:8.3f} "
              f"{r['rendered_test_auc']:6.3f}")
        print(f"{'':<13} {'real':<9} {'real test split':<22} {r['real_test_bacc']:8.3f} {r['real_test_auc']:6.3f}"
              f"  C={r['C_real']:g} (picked on the real eval split)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
