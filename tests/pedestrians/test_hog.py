"""HOG (Problem 3) against an independent per-pixel reference and against skimage.feature.hog."""

import math

import numpy as np
import pytest

from hw2lib.pedestrians.hog import cell_histograms, descriptor_size, hog, hog_descriptor


def reference_cells(image, p=8, bins=9, interpolate=True):
    """Slow, literal HOG cell histograms: one pixel at a time, in plain Python floats."""
    img = image.astype(float)
    H, W, C = img.shape
    out = np.zeros((H // p, W // p, bins))
    for r in range(H):
        for c in range(W):
            best = (-1.0, 0.0, 0.0)
            for ch in range(C):
                dr = img[r + 1, c, ch] - img[r - 1, c, ch] if 0 < r < H - 1 else 0.0
                dc = img[r, c + 1, ch] - img[r, c - 1, ch] if 0 < c < W - 1 else 0.0
                if dr * dr + dc * dc > best[0]:
                    best = (dr * dr + dc * dc, dr, dc)
            mag = math.sqrt(best[0])
            angle = math.degrees(math.atan2(best[1], best[2])) % 180.0  # unsigned, degrees
            pos = angle / (180.0 / bins)
            k = int(math.floor(pos)) % bins
            f = pos - math.floor(pos) if interpolate else 0.0
            out[r // p, c // p, k] += mag * (1 - f)
            out[r // p, c // p, (k + 1) % bins] += mag * f
    return out


@pytest.fixture(scope="module")
def windows():
    rng = np.random.default_rng(3)
    noise = rng.integers(0, 256, (2, 24, 16, 3), dtype=np.uint8)
    rr, cc = np.mgrid[:24, :16]
    # smooth structure too: a colour ramp and a disc, so orientations cover all bins smoothly
    ramp = np.stack([(7 * rr + 3 * cc) % 256, (200 - 5 * cc) % 256, 9 * rr % 256], -1).astype(np.uint8)
    disc = np.where(((rr - 11) ** 2 + (cc - 7) ** 2 < 30)[..., None], [250, 30, 90], [10, 140, 60]).astype(np.uint8)
    return np.concatenate([noise, ramp[None], disc[None]])


@pytest.mark.parametrize("interpolate", [True, False])
def test_cell_histograms_match_per_pixel_reference(windows, interpolate):
    ours = cell_histograms(windows, interpolate=interpolate).numpy()
    assert ours.shape == (4, 3, 2, 9)
    for i, w in enumerate(windows):
        np.testing.assert_allclose(ours[i], reference_cells(w, interpolate=interpolate), rtol=1e-4, atol=1e-2)


def test_extreme_gradients_and_float_windows_match_reference(windows):
    # 0/255 noise: gradients of +-255 (the largest a uint8 window has) and many channel ties
    binary = np.random.default_rng(5).integers(0, 2, (2, 24, 16, 3)).astype(np.uint8) * 255
    x = np.concatenate([windows, binary])
    ours = cell_histograms(x).numpy()
    for i in (-2, -1):
        np.testing.assert_allclose(ours[i], reference_cells(x[i]), rtol=1e-4, atol=1e-2)
    # float windows of the same values: the same histograms
    np.testing.assert_allclose(cell_histograms(x.astype(np.float32)).numpy(), ours, rtol=1e-5, atol=1e-2)
    np.testing.assert_allclose(cell_histograms(x.astype(np.float32), interpolate=False).numpy(),
                               cell_histograms(x, interpolate=False).numpy(), rtol=1e-5, atol=1e-2)


def test_interpolation_splits_votes_between_bin_centres():
    # a vertical ramp I = 2 r has g_row = 4, g_col = 0: theta = 90 deg = 4.5 bins: half to bins 4 and 5
    img = np.repeat((2 * np.arange(16))[:, None, None], 8, 1).repeat(3, 2).astype(np.uint8)
    cells = cell_histograms(img).numpy()
    interior = cells[0, 0, 0]
    assert interior[4] == pytest.approx(interior[5]) and interior[4] > 0
    assert np.count_nonzero(interior) == 2


def test_descriptor_shapes_and_normalisation(windows):
    x = np.random.default_rng(0).integers(0, 256, (3, 128, 64, 3), dtype=np.uint8)
    cells, d = hog(x)
    assert cells.shape == (3, 16, 8, 9) and d.shape == (3, 1152) == (3, descriptor_size())
    np.testing.assert_allclose(np.linalg.norm(d.numpy().reshape(3, 128, 9), axis=-1), 1, rtol=1e-5)
    dt = hog_descriptor(x, "dalal-triggs")
    assert dt.shape == (3, 3780) == (3, descriptor_size(variant="dalal-triggs"))
    blocks = dt.reshape(3, 105, 36)
    np.testing.assert_allclose(np.linalg.norm(blocks, axis=-1), 1, rtol=1e-5)
    # batching does not change the numbers
    np.testing.assert_allclose(hog_descriptor(x, batch_size=2), hog_descriptor(x, batch_size=128), atol=1e-6)


def test_flat_window_gives_zero_descriptor():
    x = np.full((1, 128, 64, 3), 77, np.uint8)
    assert not hog_descriptor(x).any()


def test_bad_shapes_are_clear_errors():
    with pytest.raises(ValueError, match="whole number of 8x8"):
        cell_histograms(np.zeros((1, 20, 16, 3), np.uint8))
    with pytest.raises(ValueError, match=r"\(N, H, W, 3\)"):
        cell_histograms(np.zeros((1, 16, 16), np.uint8))
    with pytest.raises(ValueError, match="unknown variant"):
        hog_descriptor(np.zeros((1, 16, 16, 3), np.uint8), "sift")


@pytest.mark.parametrize("variant,blocks,norm", [("original", (1, 1), "L2"), ("dalal-triggs", (2, 2), "L2-Hys")])
def test_grey_windows_match_skimage(variant, blocks, norm):
    feature = pytest.importorskip("skimage.feature")
    rng = np.random.default_rng(7)
    grey = rng.integers(0, 256, (3, 128, 64), dtype=np.uint8)
    rgb = np.repeat(grey[..., None], 3, -1)  # every channel equal: the strongest channel is the grey one
    # skimage votes each pixel wholly into bin floor(theta / 20 deg) and averages over the cell
    # (a constant factor that normalisation removes): compare with our hard-binned votes
    ours = hog(rgb, cells_in_block=blocks[0], method=norm, interpolate=False)[1].numpy()
    theirs = np.stack([feature.hog(g, orientations=9, pixels_per_cell=(8, 8), cells_per_block=blocks,
                                   block_norm=norm, feature_vector=True) for g in grey])
    assert ours.shape == theirs.shape
    np.testing.assert_allclose(ours, theirs, atol=2e-4)


def test_package_hog_is_the_function_whatever_was_imported_first():
    import importlib

    import hw2lib.pedestrians as ped

    module = importlib.import_module("hw2lib.pedestrians.hog")
    assert ped.hog is module.hog and callable(ped.hog)
    cells, descriptor = ped.hog(np.zeros((1, 16, 16, 3), np.uint8))
    assert tuple(cells.shape)[:3] == (1, 2, 2)
