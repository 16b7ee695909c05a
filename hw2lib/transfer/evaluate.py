"""Figures of Problem 4 measured against ground truth: hit rates on both/ scenes, transfer to real photos.

Ground truth comes from the generator (the pixel boxes written beside each both/ scene) and from the
real photos of ../shared/data/stop_signs_real_dev (stop_sign/ vs neg/; never copied into the repo).
"""

import os
from collections import Counter
from pathlib import Path

import numpy as np

from hw2lib.paths import SHARED_DATA
from hw2lib.transfer.classifier import Classifier
from hw2lib.transfer.data import read_boxes
from hw2lib.transfer.detect import brute_force_classification, hit
from hw2lib.transfer.images import image_files, load_image

REAL_STOP_SIGNS = Path(os.environ.get("HW2_STOP_SIGNS_REAL", SHARED_DATA.parent / "stop_signs_real_dev"))


def real_stop_signs_dir() -> Path | None:
    """The real stop-sign photos (stop_sign/, neg/), or None when they are not on this machine."""
    ok = (REAL_STOP_SIGNS / "stop_sign").is_dir() and (REAL_STOP_SIGNS / "neg").is_dir()
    return REAL_STOP_SIGNS if ok else None


def stop_sign_or_not(clf: Classifier, folder=None) -> dict:
    """Balanced accuracy of "stop sign or not" on real photos: mean of the stop_sign recall and the neg
    specificity (any label other than stop_sign counts as "not": a street may come out pedestrian)."""
    folder = Path(folder) if folder else real_stop_signs_dir()
    if folder is None:
        raise FileNotFoundError(f"real stop-sign photos not found at {REAL_STOP_SIGNS}")
    k = clf.labels.index("stop_sign")
    out = {}
    for name in ("stop_sign", "neg"):
        files = image_files(folder / name)
        probs = clf.probabilities_of_files(files)
        called = probs.argmax(axis=1) == k
        out[name] = {"n": len(files), "called_stop_sign": int(called.sum()),
                     "files_wrong": [f.name for f, c in zip(files, called, strict=True) if c != (name == "stop_sign")],
                     "p_stop": probs[:, k]}
    recall = out["stop_sign"]["called_stop_sign"] / out["stop_sign"]["n"]
    specificity = 1 - out["neg"]["called_stop_sign"] / out["neg"]["n"]
    auc = roc_auc(out["stop_sign"].pop("p_stop"), out["neg"].pop("p_stop"))
    return {"balanced_accuracy": (recall + specificity) / 2, "recall": recall, "specificity": specificity,
            "auc": auc, "folder": str(folder), **out}


def roc_auc(positive_scores, negative_scores) -> float:
    """Area under the ROC curve = P(score of a random positive > that of a random negative), ties half."""
    p, n = np.asarray(positive_scores)[:, None], np.asarray(negative_scores)[None, :]
    return float(np.mean((p > n) + 0.5 * (p == n)))


def hit_rates(clf: Classifier, both_dir, schemes=("brute", "conv"), nH: int = 8, nW: int = 8) -> dict:
    """Per scheme and class, the fraction of both/ scenes whose highest-probability cell overlaps the object.

    conv ranks its cells by log-odds (`classifier.log_odds`): the head's cell logits spread over tens of
    nats, so many cells' probabilities round to exactly 1.0 and the first of them in row order would win."""
    both_dir = Path(both_dir)
    scenes = image_files(both_dir)
    if not scenes:
        raise FileNotFoundError(f"{both_dir}: no both/ scenes")
    run = {"brute": lambda im: brute_force_classification(clf, im, nH, nW),
           "conv": lambda im: clf.grid_log_odds(im)}
    hits = {s: {c: [] for c in ("stop_sign", "pedestrian")} for s in schemes}
    for path in scenes:
        image, boxes = load_image(path), read_boxes(path.with_suffix(".json"))
        for s in schemes:
            probs = run[s](image)
            for c in hits[s]:
                hits[s][c].append(hit(probs, clf.labels.index(c), boxes[c], image.shape))
    return {s: {c: float(np.mean(v)) for c, v in per.items()} | {"n": len(scenes)} for s, per in hits.items()}


# Stop-sign width bands, lo <= width < hi px.
WIDTH_BANDS = {f"sign {lo}-{min(hi, 150)} px": (lo, hi)
               for lo, hi in ((20, 50), (50, 65), (65, 80), (80, 100), (100, 151))}
OCCLUDER_HIDES = 0.05  # the occluder-box stratum: the box hides at least this share of the target
CLOSE_UP = ("no sign close up", "close-up other sign", "close-up look-alike")
# The strata in the order they are reported: name -> test on a views.json entry.
STRATA = {
    **{name: lambda f, lo=lo, hi=hi: lo <= f["sign_width_px"] < hi for name, (lo, hi) in WIDTH_BANDS.items()},
    "no sign close up": lambda f: not f["close_other_sign"],
    "close-up other sign": lambda f: f["close_other_sign"] and not f["close_lookalike"],
    "close-up look-alike": lambda f: f["close_lookalike"],
    "occluder box hides some": lambda f: f["occluder_hides"] >= OCCLUDER_HIDES,
}
STRATA_OF = {"stop_sign": list(STRATA), "pedestrian": [*CLOSE_UP, "occluder box hides some"], "neg": list(CLOSE_UP)}


def accuracy_by_stratum(result: dict, views: dict, split: str = "test") -> list[dict]:
    """Accuracy of a `classify` result on a rendered set, per class and per stratum of what the images show
    (`hw2lib.datasets.stop_signs.read_views`): every class by the sign close up (none, a plain one, a red-faced
    look-alike), stop signs also by width band, stop signs and pedestrians also when the occluder box hides some of them
    (>= OCCLUDER_HIDES). An image counts in each of its strata; empty strata are left out. Rows {"label", "stratum",
    "n", "correct", "accuracy", "called": {label: n} of the wrong ones, "width_px": [lo, hi) of a width band
    or None} in STRATA's order, class by class."""
    entries = {k[len(split) + 1:]: v for k, v in views.items() if k.startswith(f"{split}/")}
    if len(entries) != result["n_images"]:
        raise ValueError(f"views.json describes {len(entries)} {split} images, the classified folder held "
                         f"{result['n_images']}: not the folder the views were rendered with")
    wrong = {Path(m["file"]).as_posix(): m["predicted"] for m in result["misclassified_as"]}
    unknown = sorted(set(wrong) - set(entries))
    if unknown:
        raise ValueError(f"misclassified {', '.join(unknown[:3])} not in views.json: not the folder the views "
                         f"were rendered with")
    rows = []
    for label in sorted(STRATA_OF):
        for stratum in STRATA_OF[label]:
            names = [n for n, f in entries.items() if f["label"] == label and STRATA[stratum](f)]
            if not names:
                continue
            called = dict(Counter(wrong[n] for n in names if n in wrong))
            correct = len(names) - sum(called.values())
            rows.append({"label": label, "stratum": stratum, "n": len(names), "correct": correct,
                         "accuracy": correct / len(names), "called": called,
                         "width_px": list(WIDTH_BANDS[stratum]) if stratum in WIDTH_BANDS else None})
    return rows
