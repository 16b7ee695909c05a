"""Problem 1 benchmark: our Zhang calibration vs cv2.calibrateCamera (k1, k2 only) on the same corners.

Runs on the committed synthetic set (with its ground truth) and, when present, the course's Astra set.
Prints RMS, each intrinsic and wall time side by side, with the ratios ours / OpenCV. The times are
the solve only (closed form + refinement on the same detected corners; `hw2 calibrate --json` reports
it as "seconds_solve"), best of --repeat, ours and OpenCV's interleaved so that a change of machine
load hits both. Target: ours within 2x of OpenCV's calibrateCamera. Not a test.

    python benchmarks/bench_calibration.py [--repeat 5]
"""

import argparse
import time

import numpy as np

from hw2lib import calibration as cal
from hw2lib.calibration import boards as cb
from hw2lib.calibration import corners
from hw2lib.paths import CHESSBOARDS_DIR, shared_path

N_COLS, N_ROWS, SQUARE = 7, 9, 0.0205


def best_times(fns, repeat):
    """Best-of-`repeat` time of each function, the functions run in turn each round."""
    times, outs = [[] for _ in fns], [None] * len(fns)
    for _ in range(repeat):
        for i, fn in enumerate(fns):
            start = time.perf_counter()
            outs[i] = fn()
            times[i].append(time.perf_counter() - start)
    return [min(t) for t in times], outs


def compare(name, directory, repeat, truth=None):
    start = time.perf_counter()
    det = corners.detect_folder(directory, N_COLS, N_ROWS)
    t_detect = time.perf_counter() - start
    (t_ours, t_cv), (ours, (rms_cv, K_cv, k_cv, _, _)) = best_times(
        [lambda: cal.calibrate(det.corners, N_COLS, N_ROWS, SQUARE, det.image_size),
         lambda: cal.calibrate_opencv(det.corners, N_COLS, N_ROWS, SQUARE, det.image_size)], repeat)
    print(f"\n== {name}: {len(det.corners)} of {det.n_images} boards, corner extraction {t_detect:.2f} s")
    header = f"{'':<10}{'ours':>14}{'OpenCV':>14}{'ours/OpenCV':>14}"
    if truth is not None:
        header += f"{'truth':>14}{'ours-truth':>14}{'cv-truth':>14}"
    print(header)
    rows = [("fx", ours.A[0, 0], K_cv[0, 0]), ("fy", ours.A[1, 1], K_cv[1, 1]),
            ("cx", ours.A[0, 2], K_cv[0, 2]), ("cy", ours.A[1, 2], K_cv[1, 2]),
            ("k1", ours.dist_k[0], k_cv[0]), ("k2", ours.dist_k[1], k_cv[1]),
            ("RMS px", ours.rms_px, rms_cv), ("time s", t_ours, t_cv)]
    true_vals = {}
    if truth is not None:
        K, k = truth["K"], truth["dist_k"]
        true_vals = {"fx": K[0, 0], "fy": K[1, 1], "cx": K[0, 2], "cy": K[1, 2], "k1": k[0], "k2": k[1]}
    for label, a, b in rows:
        line = f"{label:<10}{a:>14.6g}{b:>14.6g}{a / b:>14.6f}"
        if label in true_vals:
            line += f"{true_vals[label]:>14.6g}{a - true_vals[label]:>+14.3g}{b - true_vals[label]:>+14.3g}"
        print(line)
    worst = int(np.argmax(ours.per_image_rms))
    print(f"per-view RMS: median {np.median(ours.per_image_rms):.3f} px, worst {det.files[worst].name} "
          f"{ours.per_image_rms[worst]:.3f} px; outliers flagged: {[det.files[o['index']].name for o in ours.outliers]}"
          f"; LM evaluations {ours.nfev}")
    ratio = t_ours / t_cv
    print(f"solve time ours / OpenCV: {ratio:.2f} ({'within' if ratio <= 2 else 'OVER'} the 2x target); "
          f"RMS ours - OpenCV {ours.rms_px - rms_cv:+.2e} px")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=20, help="timing repeats (best of)")
    args = parser.parse_args()
    compare("synthetic (hw2lib/data/chessboards)", CHESSBOARDS_DIR, args.repeat, cb.load_ground_truth(CHESSBOARDS_DIR))
    astra = shared_path("astra_23")
    if astra is None:
        print("\n== Astra set not found (set HW2_SHARED_DATA); skipped")
    else:
        compare("Astra (course images)", astra, args.repeat)


if __name__ == "__main__":
    main()
