"""HOG speed (windows per second) against skimage and OpenCV's C++ HOGDescriptor; SVM training time.

    python benchmarks/bench_hog.py [--windows 2048] [--threads 2] [--repeat 3]

Ours: the batched torch HOG of hw2lib.pedestrians (1152-d original, 3780-d Dalal-Triggs) with both
engines of the cell histograms: "plain", the student's textbook vote (hw2lib/pedestrians/hog.py, what
`hw2 svm` runs by default) and "table", the lookup-table engine (hw2lib/pedestrians/hog_engine.py,
`hw2 svm --hog-engine table`), on one thread and on `--threads` threads. References, in the same run on
the same windows: skimage.feature.hog (one window at a time, with matching settings) and
cv2.HOGDescriptor.compute (OpenCV's C++, one window at a time, 16x16 blocks = 3780-d and 8x8 blocks =
1152-d). OpenCV 5 dropped HOGDescriptor: `make bench` installs the OpenCV 4.x of
benchmarks/requirements-bench.txt into build/bench-cv4, and only this script imports it from there (the
project's OpenCV 5 is untouched). The figures are the best of `--repeat` interleaved runs (the machine
is shared). Then the SVM: 10000 minibatch steps on the HOG rows at 1 thread, through autograd and by
the hand-written subgradient, and its accuracy on the real Penn-Fudan windows when they are here.
"""

import argparse
import importlib
import sys
import time
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parent.parent
CV4 = ROOT / "build" / "bench-cv4"


def opencv4():
    """cv2 from build/bench-cv4 (OpenCV 4.x with HOGDescriptor), or None with the reason."""
    if not CV4.exists():
        return None, f"{CV4} missing (make bench installs benchmarks/requirements-bench.txt there)"
    sys.path.insert(0, str(CV4))
    try:
        for name in [m for m in sys.modules if m == "cv2" or m.startswith("cv2.")]:
            del sys.modules[name]
        cv2 = importlib.import_module("cv2")
    finally:
        sys.path.remove(str(CV4))
    if not hasattr(cv2, "HOGDescriptor"):
        return None, f"cv2 {cv2.__version__} from {cv2.__file__} has no HOGDescriptor"
    return cv2, f"OpenCV {cv2.__version__}"


def keep_freed_memory():
    """Ask glibc to keep freed blocks instead of returning them to the OS (mallopt M_MMAP_THRESHOLD,
    M_TRIM_THRESHOLD): otherwise every batch's temporaries page-fault back in, which on this VM costs
    more than the arithmetic. Returns whether it was applied."""
    import ctypes

    try:
        libc = ctypes.CDLL("libc.so.6")
    except OSError:
        return False
    return bool(libc.mallopt(-3, 256 << 20)) and bool(libc.mallopt(-1, 1 << 30))


def windows_for_bench(n):
    from hw2lib.pedestrians.data import load_npz, real_dev_path

    if real_dev_path().exists():
        z = load_npz(real_dev_path())
        real = np.concatenate([z[k] for k in ("train_pos", "train_neg", "eval_pos", "eval_neg")])
        return np.resize(real, (n, 128, 64, 3)), "real Penn-Fudan windows (repeated)"
    return np.random.default_rng(0).integers(0, 256, (n, 128, 64, 3), dtype=np.uint8), "random windows"


def best_rate(fn, n, repeat):
    fn()
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return n / best


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--windows", type=int, default=2048)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--no-mallopt", action="store_true", help="leave glibc's malloc thresholds alone")
    parser.add_argument("--compile", action="store_true",
                        help="also time the same HOG through torch.compile (inductor; compiling takes a minute)")
    args = parser.parse_args(argv)

    from hw2lib.pedestrians import hog_descriptor
    from hw2lib.pedestrians.hog import default_batch_size

    kept = not args.no_mallopt and keep_freed_memory()
    x, source = windows_for_bench(args.windows)
    print(f"{args.windows} windows 128x64 ({source}); glibc keeps freed memory: {kept}")
    cv2, cv_note = opencv4()

    from hw2lib.pedestrians.hog_engine import ENGINES

    def ours(variant, threads, batch, engine):
        def run():
            torch.set_num_threads(threads)
            return hog_descriptor(x, variant, batch_size=batch, histograms=ENGINES[engine])
        return run, len(x)

    torch.set_num_threads(1)
    one = default_batch_size()  # the library's default batch on one thread
    runs = {}
    for engine in ENGINES:
        runs.update({f"ours {engine} 1152-d, 1 thread, batch {one}": ours("original", 1, one, engine),
                     f"ours {engine} 1152-d, 1 thread, batch 8": ours("original", 1, 8, engine),
                     f"ours {engine} 1152-d, {args.threads} thr, batch 128": ours("original", args.threads, 128,
                                                                               engine),
                     f"ours {engine} 3780-d, 1 thread, batch {one}": ours("dalal-triggs", 1, one, engine)})
    if args.compile:
        torch.set_num_threads(args.threads)
        runs["ours 1152-d, torch.compile"] = (compiled_hog(x), len(x))
    runs.update(reference_runs(x, cv2, cv_note))
    rates = {name: 0.0 for name in runs}
    for _ in range(args.repeat):  # interleaved, so a busy moment hurts every contender alike
        for name, (fn, n) in runs.items():
            rates[name] = max(rates[name], best_rate(fn, n, 1))
    print_rates(rates, cv_note)
    bench_svm(x)


def compiled_hog(x, batch_size=128):
    """Our 1152-d HOG with the cell histograms compiled by torch.compile (fixed batch shape)."""
    hog_module = importlib.import_module("hw2lib.pedestrians.hog")
    cells = torch.compile(hog_module.cell_histograms, dynamic=False)
    xt = torch.from_numpy(x[: len(x) // batch_size * batch_size])
    t = time.perf_counter()
    cells(xt[:batch_size])
    print(f"torch.compile of the cell histograms: {time.perf_counter() - t:.0f} s")

    def run():
        return [hog_module.normalize_blocks(cells(xt[s:s + batch_size])) for s in range(0, len(xt), batch_size)]

    return run


def reference_runs(x, cv2, cv_note) -> dict:
    """skimage (on a sixteenth of the windows: it is slow) and OpenCV's HOGDescriptor, one window a call."""
    runs = {}
    small = x[: max(64, len(x) // 16)]
    try:
        from skimage.feature import hog as sk_hog

        runs["skimage 1152-d"] = (lambda: [sk_hog(w, 9, (8, 8), (1, 1), "L2", channel_axis=-1) for w in small],
                                  len(small))
        runs["skimage 3780-d"] = (lambda: [sk_hog(w, 9, (8, 8), (2, 2), "L2-Hys", channel_axis=-1) for w in small],
                                  len(small))
    except ImportError:
        print("skimage not installed: skipped")
    if cv2 is not None:
        cv2.setNumThreads(1)  # compute() of one window runs on one thread anyway
        bgr = np.ascontiguousarray(x[..., ::-1])
        dt = cv2.HOGDescriptor((64, 128), (16, 16), (8, 8), (8, 8), 9)
        orig = cv2.HOGDescriptor((64, 128), (8, 8), (8, 8), (8, 8), 9)
        assert dt.getDescriptorSize() == 3780 and orig.getDescriptorSize() == 1152
        runs["OpenCV 3780-d"] = (lambda: [dt.compute(w) for w in bgr], len(bgr))
        runs["OpenCV 1152-d"] = (lambda: [orig.compute(w) for w in bgr], len(bgr))
    else:
        print(f"OpenCV HOGDescriptor skipped: {cv_note}")
    return runs


def print_rates(rates, cv_note):
    """The rates side by side, as multiples of OpenCV's (or skimage's), and the target ratio."""
    ref = rates.get("OpenCV 3780-d") or rates.get("skimage 1152-d")
    ref_name = "OpenCV 3780-d" if "OpenCV 3780-d" in rates else "skimage 1152-d"
    print(f"\n{'HOG':<40}{'windows/s':>12}{'x ' + ref_name:>20}")
    for name, rate in rates.items():
        print(f"{name:<40}{rate:>12.0f}{rate / ref:>20.2f}")
    print()
    if "OpenCV 3780-d" in rates:
        for engine in ("plain", "table"):
            best = max(v for k, v in rates.items() if k.startswith(f"ours {engine} 1152-d"))
            print(f"ours {engine} 1152-d / OpenCV (the target: >= 1): 3780-d config "
                  f"{best / rates['OpenCV 3780-d']:.2f}, 1152-d config {best / rates['OpenCV 1152-d']:.2f} ({cv_note})")


def bench_svm(x):
    from hw2lib.pedestrians import DEFAULTS, balanced_accuracy, get_hog_data, hog_descriptor, train
    from hw2lib.pedestrians.data import load_npz, real_dev_path

    rng = np.random.default_rng(0)
    if real_dev_path().exists():
        data = get_hog_data(load_npz(real_dev_path()))
        xs, ys = data["x_train"], data["y_train"]
    else:
        xs = hog_descriptor(x[:1000])
        ys = np.where(rng.random((1000, 1)) < 0.5, 1.0, -1.0).astype(np.float32)
    trained = train(xs, ys, DEFAULTS["hog"])  # what hw2 svm does: autograd on the student's svm_loss
    hand = train(xs, ys, DEFAULTS["hog"], gradient="hand-written")
    print(f"\nSVM: {trained.params.steps} steps of batch {trained.params.batch_size} on {xs.shape[1]}-d HOG rows "
          f"at 1 thread: autograd on svm_loss (the default) {trained.seconds:.2f} s "
          f"({trained.params.steps / trained.seconds:.0f} steps/s); the hand-written subgradient "
          f"(--gradient hand-written) {hand.seconds:.2f} s")
    if real_dev_path().exists():
        pred = trained.predict(data["x_test"])
        print(f"real Penn-Fudan, trained and tested on its own splits: test accuracy "
              f"{np.mean(pred == data['y_test'][:, 0]):.1%}, balanced {balanced_accuracy(data['y_test'], pred):.1%}")


if __name__ == "__main__":
    main()
