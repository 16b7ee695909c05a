"""The table engine (hw2lib/pedestrians/hog_engine.py) against the student's `hog.cell_histograms`.

The engine is an optimisation only: on uint8 windows (its table path) and float windows (its per-pixel
path) it must give the student's numbers, and the student's file must not name it.
"""

import numpy as np
import pytest

from hw2lib.paths import REPO_ROOT
from hw2lib.pedestrians import hog_engine
from hw2lib.pedestrians.hog import cell_histograms, hog_descriptor


def _windows():
    rng = np.random.default_rng(12)
    noise = rng.integers(0, 256, (6, 128, 64, 3), dtype=np.uint8)
    binary = rng.integers(0, 2, (2, 128, 64, 3)).astype(np.uint8) * 255  # +-255 gradients, channel ties
    rr, cc = np.mgrid[:128, :64]
    ramps = np.stack([np.stack([(a * rr + b * cc) % 256, (200 - b * cc) % 256, (a * rr) % 256], -1)
                      for a, b in [(1, 0), (0, 1), (3, -2), (-1, 4)]]).astype(np.uint8)
    flat = np.full((1, 128, 64, 3), 93, np.uint8)
    return np.concatenate([noise, binary, ramps, flat])


@pytest.mark.parametrize("interpolate", [True, False])
@pytest.mark.parametrize("dtype", [np.uint8, np.float32])
def test_engine_equals_the_student_function(interpolate, dtype):
    x = _windows().astype(dtype)
    ours = cell_histograms(x, interpolate=interpolate).numpy()
    engine = hog_engine.cell_histograms(x, interpolate=interpolate).numpy()
    assert engine.shape == ours.shape == (len(x), 16, 8, 9) and ours.max() > 1000
    np.testing.assert_allclose(engine, ours, rtol=1e-5, atol=5e-3)


def test_engine_equals_on_rendered_windows():
    from hw2lib.datasets import pedestrian_windows

    pos, neg = pedestrian_windows.render_split(3, "test", 32, 32)  # people and background as `hw2 data` renders them
    x = np.concatenate([pos, neg])
    assert x.shape == (64, 128, 64, 3) and x.dtype == np.uint8
    for variant in ("original", "dalal-triggs"):
        np.testing.assert_allclose(hog_descriptor(x, variant, histograms=hog_engine.cell_histograms),
                                   hog_descriptor(x, variant), atol=1e-5)


def test_student_file_does_not_name_the_engine():
    text = (REPO_ROOT / "hw2lib" / "pedestrians" / "hog.py").read_text().lower()
    for word in ("embedding_bag", "vote_tables", "lookup table", "hog_engine", "lerp"):
        assert word not in text, word
