"""Rendered-to-real transfer: a HOG + linear SVM trained only on rendered windows, scored on real ones.

The full figure (2000 / 4000 rendered training windows, both HOG variants, side by side with a
real-trained SVM) is benchmarks/bench_pedestrian_transfer.py's. Here a smaller rendered set that CI
can afford (TRAIN windows of seed 0; C picked on the eval split of seed 1, rendered too: no real
window is used for any choice) must clear the issue's 0.92 on every real Penn-Fudan window (all
three splits) with the Dalal-Triggs HOG, the steadier of the two variants.
"""

import importlib.util

import numpy as np
import pytest

from hw2lib.paths import REPO_ROOT
from hw2lib.pedestrians import data
from hw2lib.sim import pedestrian_windows

TRAIN = (400, 800)  # positives, negatives
VAL = (80, 160)
BOUND = 0.92  # measured 0.933 at this size (0.945 with the full 2000 / 4000 set, benchmark)


def _bench():
    spec = importlib.util.spec_from_file_location("bench_transfer", REPO_ROOT / "benchmarks" /
                                                  "bench_pedestrian_transfer.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def real():
    path = data.real_dev_path()
    if not path.is_file():
        pytest.skip(f"real pedestrian windows not found at {path} (set HW2_SHARED_DATA to the folder next to "
                    "pedestrians_real_dev/)")
    with np.load(path) as z:
        return {kind: np.concatenate([z[f"{s}_{kind}"] for s in data.SPLITS]) for kind in ("pos", "neg")}


def test_rendered_trained_svm_separates_real_pedestrians(real):
    pytest.importorskip("sklearn")
    from hw2lib.sim import render

    if render.choose_backend() == "raycast":
        pytest.skip("the pedestrian scenes render with OpenGL (EGL or OSMesa), and none is available here")
    bench = _bench()
    hog = bench.hog_numpy.hog_dalal_triggs
    train_pos, train_neg = pedestrian_windows.render_split(0, "train", *TRAIN)
    val_pos, val_neg = pedestrian_windows.render_split(1, "eval", *VAL)
    train = {"train_pos": hog(train_pos), "train_neg": hog(train_neg)}
    val = {"pos": hog(val_pos), "neg": hog(val_neg)}
    C, model, threshold = bench.select(train, val, "train")
    sp, sn = model.decision_function(hog(real["pos"])), model.decision_function(hog(real["neg"]))
    bacc, auc = bench.balanced_accuracy(sp, sn), bench.auc(sp, sn)
    print(f"rendered-trained (C={C:g}) on {len(sp)} + {len(sn)} real windows: balanced accuracy {bacc:.3f}, "
          f"AUC {auc:.3f}")
    assert auc > 0.95, f"the ranking does not transfer: AUC {auc:.3f}"
    assert bacc >= BOUND, f"balanced accuracy on real windows {bacc:.3f} < {BOUND}"


def test_the_real_dev_npz_loads_like_the_original_file(real):
    arrays = data.load_npz(data.real_dev_path())  # its extra *_source keys are ignored
    assert sorted(arrays) == sorted(data.KEYS)
    assert sum(len(arrays[f"{s}_pos"]) for s in data.SPLITS) == len(real["pos"]) == 411
