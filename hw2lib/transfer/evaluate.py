"""Figures of Problem 4 measured against ground truth: hit rates on both/ scenes, transfer to real photos.

Ground truth comes from the generator (the pixel boxes written beside each both/ scene) and from the
real photos of ../shared/data/stop_signs_real_dev (stop_sign/ vs neg/; never copied into the repo).
"""

import os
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


WIDTH_BANDS = ((20, 50), (50, 65), (65, 80), (80, 100), (100, 151))  # px, stop-sign width bands


def _strata(facts: dict) -> list[str]:
    """The strata a rendered image belongs to (its label's; see `accuracy_by_stratum`)."""
    label, out = facts["label"], []
    if label == "stop_sign":
        w = facts["sign_width_px"]
        out += [f"sign {lo}-{hi - 1} px" for lo, hi in WIDTH_BANDS if lo <= w < hi]
    if label == "neg":
        out.append("close-up look-alike" if facts["close_lookalike"] else
                   "close-up other sign" if facts["close_other_sign"] else "no sign close up")
    else:
        out.append("another sign close up" if facts["close_other_sign"] else "no other sign close up")
        if facts["occluded"]:
            out.append("occluder box")
    return out


def accuracy_by_stratum(result: dict, views: dict, split: str = "test") -> list[dict]:
    """Accuracy of a `classify` result on a rendered set, per class and per stratum of what the images show
    (`sign_dataset.read_views`): stop signs by width band, with or without another sign close up, partly
    hidden by the occluder box; pedestrians likewise; negatives by their close-up sign (none, plain, red
    look-alike). An image counts in each of its strata.
    Rows {"label", "stratum", "n", "correct", "accuracy", "width_px": [lo, hi] of a width band or None} in a
    fixed order."""
    entries = {k[len(split) + 1:]: v for k, v in views.items() if k.startswith(f"{split}/")}
    if len(entries) != result["n_images"]:
        raise ValueError(f"views.json describes {len(entries)} {split} images, the classified folder held "
                         f"{result['n_images']}: not the folder the views were rendered with")
    wrong = set(result["misclassified"])
    counts = {}
    for name, facts in entries.items():
        for stratum in _strata(facts):
            n, ok = counts.get((facts["label"], stratum), (0, 0))
            counts[facts["label"], stratum] = (n + 1, ok + (name not in wrong))
    order = [f"sign {lo}-{hi - 1} px" for lo, hi in WIDTH_BANDS] + [
        "no sign close up", "close-up other sign", "close-up look-alike", "no other sign close up",
        "another sign close up", "occluder box"]
    bands = {f"sign {lo}-{hi - 1} px": [lo, hi - 1] for lo, hi in WIDTH_BANDS}
    rows = [{"label": label, "stratum": stratum, "n": n, "correct": ok, "accuracy": ok / n,
             "width_px": bands.get(stratum)} for (label, stratum), (n, ok) in counts.items()]
    return sorted(rows, key=lambda r: (r["label"], order.index(r["stratum"])))
