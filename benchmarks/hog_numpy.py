"""A small batched numpy HOG for the rendered-to-real study (hw2lib.pedestrians.hog replaces it).

Original variant (the original course's Problem 3): [-1, 0, 1] gradients (zero outside the window), per pixel the
colour channel of largest magnitude, unsigned orientation (mod pi) into 9 bins with linear
interpolation between bin centres, 8 x 8-pixel cells, L2 per cell: 16 x 8 x 9 = 1152 for 128 x 64.
Dalal-Triggs: 2 x 2-cell blocks at a stride of one cell, L2-Hys (clip 0.2): 15 x 7 x 36 = 3780.
"""

import numpy as np

BINS, CELL, EPS = 9, 8, 1e-6


def cell_histograms(images: np.ndarray, batch: int = 256) -> np.ndarray:
    """(N, H, W, 3) uint8 -> (N, H/8, W/8, 9) unnormalised cell histograms of gradient magnitude."""
    out = []
    for i in range(0, len(images), batch):
        x = images[i:i + batch].astype(np.float32)
        gx = np.zeros_like(x)
        gy = np.zeros_like(x)
        gx[:, :, 1:-1] = x[:, :, 2:] - x[:, :, :-2]
        gx[:, :, 0], gx[:, :, -1] = x[:, :, 1], -x[:, :, -2]
        gy[:, 1:-1] = x[:, 2:] - x[:, :-2]
        gy[:, 0], gy[:, -1] = x[:, 1], -x[:, -2]
        mag = np.hypot(gx, gy)
        best = mag.argmax(axis=3)[..., None]
        m = np.take_along_axis(mag, best, 3)[..., 0]
        theta = np.mod(np.arctan2(np.take_along_axis(gy, best, 3)[..., 0], np.take_along_axis(gx, best, 3)[..., 0]),
                       np.pi)
        pos = theta / (np.pi / BINS) - 0.5
        lo = np.floor(pos).astype(np.int64)
        w_hi = (pos - lo).astype(np.float32)
        n, H, W = m.shape
        n_cells = (H // CELL) * (W // CELL)
        cell = (np.arange(H)[:, None] // CELL) * (W // CELL) + np.arange(W)[None, :] // CELL
        base = (np.arange(n)[:, None, None] * n_cells + cell[None]) * BINS
        index = np.concatenate([(base + lo % BINS).ravel(), (base + (lo + 1) % BINS).ravel()])
        weight = np.concatenate([(m * (1 - w_hi)).ravel(), (m * w_hi).ravel()])
        hist = np.bincount(index, weight, minlength=n * n_cells * BINS).astype(np.float32)
        out.append(hist.reshape(n, H // CELL, W // CELL, BINS))
    return np.concatenate(out)


def hog_original(images: np.ndarray) -> np.ndarray:
    """1152-d: L2 per cell."""
    h = cell_histograms(images)
    h = h / np.sqrt((h ** 2).sum(axis=3, keepdims=True) + EPS)
    return h.reshape(len(h), -1)


def hog_dalal_triggs(images: np.ndarray) -> np.ndarray:
    """3780-d: 2 x 2-cell blocks, stride one cell, L2-Hys."""
    h = cell_histograms(images)
    blocks = np.concatenate([h[:, :-1, :-1], h[:, :-1, 1:], h[:, 1:, :-1], h[:, 1:, 1:]], axis=3)
    blocks = blocks / np.sqrt((blocks ** 2).sum(axis=3, keepdims=True) + EPS)
    blocks = np.minimum(blocks, 0.2)
    blocks = blocks / np.sqrt((blocks ** 2).sum(axis=3, keepdims=True) + EPS)
    return blocks.reshape(len(h), -1)


HOGS = {"original": hog_original, "dalal-triggs": hog_dalal_triggs}
