"""Rendered-to-real transfer through the workbook's own command: `hw2 svm --type hog --test-data REAL.npz`.

`hw2 data pedestrians` renders the set (seed 0: 2000 / 4000 training windows) and, beside it, the eval
split of render seed 1; `hw2 svm` trains on the rendered windows only, through the student's HOG and
loss, and chooses lambda and its decision threshold on seed 1's split alone (no real window is used
for any choice). Scored on every real Penn-Fudan window (all three splits: the model has seen none of
them), it must clear 0.92 balanced accuracy with both HOG variants. Measured (seed 0): 0.945
original and 0.950 Dalal-Triggs (on the real test split alone, 128 windows: 0.919 and 0.923).
"""

import json

import numpy as np
import pytest

from hw2lib.cli import main
from hw2lib.pedestrians import data

BOUND = 0.92


@pytest.fixture(scope="module")
def real_path():
    path = data.real_dev_path()
    if not path.is_file():
        pytest.skip(f"real pedestrian windows not found at {path} (set HW2_SHARED_DATA to the folder next to "
                    "pedestrians_real_dev/)")
    return path


@pytest.fixture(scope="module")
def rendered(real_path):
    """`hw2 data pedestrians` at its full size (cached in data/generated when it is there already)."""
    from hw2lib.cli.data import write_pedestrians
    from hw2lib.sim import render

    if render.choose_backend() == "raycast":
        pytest.skip("the pedestrian scenes render with OpenGL (EGL or OSMesa), and none is available here")
    return write_pedestrians(seed=0, n_scale=1.0, show_progress=False)


@pytest.mark.parametrize("variant", ["original", "dalal-triggs"])
def test_hw2_svm_trained_on_rendered_windows_separates_real_pedestrians(variant, rendered, real_path, tmp_path,
                                                                        capsys, monkeypatch):
    from hw2lib.datasets import pedestrian_windows

    def no_rendering(*args, **kwargs):
        raise AssertionError("hw2 svm must not render")

    monkeypatch.setattr(pedestrian_windows, "render_split", no_rendering)
    monkeypatch.setattr(pedestrian_windows, "render_dataset", no_rendering)
    status = main(["svm", "--type", "hog", "--hog", variant, "--test-data", str(real_path), "--logdir",
                   str(tmp_path), "--json"])
    assert status == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    print({k: result[k] for k in ("test_balanced_accuracy", "test_balanced_accuracy_at_zero", "lambda", "threshold",
                                  "test_recall_people", "test_recall_background")})
    assert result["selection"]["source"].startswith(rendered["selection_path"])
    with np.load(real_path) as z:
        assert result["test_size"] == sum(len(z[f"{s}_{k}"]) for s in data.SPLITS for k in ("pos", "neg")) == 680
    assert result["test_balanced_accuracy"] >= BOUND, result["selection"]


def test_the_real_dev_npz_loads_like_the_original_file(real_path):
    arrays = data.load_npz(real_path)  # its extra *_source keys are ignored
    assert sorted(arrays) == sorted(data.KEYS)
    assert sum(len(arrays[f"{s}_pos"]) for s in data.SPLITS) == 411
