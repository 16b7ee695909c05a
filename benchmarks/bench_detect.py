"""Problem 4 figures: brute-force 8x8 vs convolutional detection per image, bottleneck speed, accuracy.

    python benchmarks/bench_detect.py [--repeat 3] [--size full|quick] [--no-accuracy]

Speed, side by side in one run on this machine's cores (torch threads <= 2): seconds per image of
brute force (64 padded windows batched through EfficientNet-Lite0) and of the convolutional scheme
(one forward pass, the final layer on the 7x7 grid), their ratio (measured anchor 77x, target >= 20x),
and bottleneck images per second at batch 16 (anchor 45/s). Medians of --repeat runs after a warm-up.

Accuracy (unless --no-accuracy): the rendered set of `hw2 data signs` (cached), a final layer retrained
with `hw2 retrain`'s defaults, its rendered test accuracy (target >= 0.95) and that accuracy per stratum of
what the images show (views.json: sign width, close-up signs, occluder), the both/ hit rates of brute
and conv (target >= 0.8 each), and "stop sign or not" balanced accuracy on the real photos of
../shared/data/stop_signs_real_dev (target >= 0.9; skipped when the folder is absent).
"""

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from hw2lib.transfer import backbone
from hw2lib.transfer.classifier import Classifier
from hw2lib.transfer.detect import brute_force_classification, convolutional_classification


def _median_seconds(fn, repeat):
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def speed(repeat: int) -> dict:
    rng = np.random.default_rng(0)
    image = rng.integers(0, 256, (300, 300, 3)).astype(np.uint8)
    clf = Classifier(torch.zeros(1280, 3), torch.zeros(3), ["a", "b", "c"])
    with torch.inference_mode():
        clf.net.bottleneck(torch.zeros(16, 3, 224, 224))  # warm-up
    brute = _median_seconds(lambda: brute_force_classification(clf, image), repeat)
    conv = _median_seconds(lambda: convolutional_classification(clf, image), max(repeat, 5))
    x = backbone.to_input([image] * 16)
    with torch.inference_mode():
        batch = _median_seconds(lambda: clf.net.bottleneck(x), repeat)
    return {"brute_s": brute, "conv_s": conv, "ratio": brute / conv, "bottleneck_per_s": 16 / batch}


def accuracy(size: str) -> dict:
    from hw2lib.datasets.stop_signs import read_views, write_signs
    from hw2lib.transfer.classifier import classify, load_classifier
    from hw2lib.transfer.evaluate import accuracy_by_stratum, hit_rates, real_stop_signs_dir, stop_sign_or_not
    from hw2lib.transfer.retrain import retrain

    start = time.perf_counter()
    data = write_signs(seed=0, size=size)
    render_s = time.perf_counter() - start
    root = Path(data["dir"])
    with tempfile.TemporaryDirectory() as model:
        info = retrain(root / "train", model_dir=model, progress=False)
        test = classify(root / "test", model, progress=False)
        clf = load_classifier(model)
        hits = hit_rates(clf, root / "both")
        real = stop_sign_or_not(clf) if real_stop_signs_dir() else None
    return {"render_s": render_s, "cached": data["cached"], "validation": info["validation_accuracy"],
            "test": test["accuracy"], "hits": hits, "real": real, "strata": accuracy_by_stratum(test, read_views(root))}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--size", default="full", choices=["full", "quick"])
    parser.add_argument("--no-accuracy", action="store_true")
    args = parser.parse_args()
    torch.set_num_threads(min(2, torch.get_num_threads()))
    s = speed(args.repeat)
    print(f"{'per image (300x300)':<34}{'ours':>12}{'anchor':>12}")
    print(f"{'brute force 8x8 (64 windows)':<34}{s['brute_s']:>11.3f}s")
    print(f"{'convolutional 7x7 (one pass)':<34}{s['conv_s']:>11.4f}s")
    print(f"{'ratio brute / conv':<34}{s['ratio']:>11.1f}x{'77x':>12}   (target >= 20x)")
    print(f"{'bottleneck images/s, batch 16':<34}{s['bottleneck_per_s']:>12.1f}{'45':>12}")
    if args.no_accuracy:
        return
    a = accuracy(args.size)
    how = "cached" if a["cached"] else f"rendered in {a['render_s']:.0f} s"
    print(f"\nrendered set ({args.size}): {how}")
    print(f"{'rendered test accuracy':<34}{a['test']:>12.3f}{'>= 0.95':>12}")
    for r in a["strata"]:
        called = "".join(f", {n} -> {label}" for label, n in sorted(r["called"].items()))
        print(f"{'  ' + r['label'] + ': ' + r['stratum']:<44}{r['accuracy']:>6.3f}   ({r['correct']}/{r['n']}{called})")
    for scheme in ("brute", "conv"):
        h = a["hits"][scheme]
        print(f"{'both/ hit rate ' + scheme + ' (sign, person)':<34}{h['stop_sign']:>6.2f},{h['pedestrian']:>5.2f}"
              f"{'>= 0.8':>12}   ({h['n']} scenes)")
    if a["real"] is None:
        print("real stop-sign photos: folder absent, skipped")
    else:
        r = a["real"]
        print(f"{'real stop sign or not, balanced':<34}{r['balanced_accuracy']:>12.3f}{'>= 0.90':>12}   "
              f"(recall {r['recall']:.2f}, specificity {r['specificity']:.2f}, AUC {r['auc']:.2f}; "
              f"{r['stop_sign']['n']} + {r['neg']['n']} photos)")


if __name__ == "__main__":
    main()
