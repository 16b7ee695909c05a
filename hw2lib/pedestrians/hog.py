"""Histograms of oriented gradients for Problem 3: the original's HOG.py, batched in torch.

The original (``tf_histogram_of_oriented_gradients``) computes, for a batch of RGB windows,

1. the image gradient with the [-1, 0, 1] kernels along rows and columns, per colour channel;
2. per pixel, the gradient of the channel with the largest magnitude (Dalal & Triggs 2005, Sec. 6.2);
3. its unsigned orientation theta = atan2(g_row, g_col) mod pi, voted with weight |g| into
   ``n_angle_bins`` = 9 bins whose centres are k pi / 9, split linearly between the two nearest
   bin centres (bin k gets |g| (1 - f), bin k + 1 mod 9 gets |g| f, with theta 9 / pi = k + f);
4. the votes summed over 8 x 8-pixel cells: a (H/8, W/8, 9) array of cell histograms;
5. blocks of ``cells_in_block`` x ``cells_in_block`` cells, each L2-normalised (one cell per
   block in the original: 16 x 8 x 9 = 1152 numbers for a 128 x 64 window).

The Dalal-Triggs variant takes 2 x 2-cell blocks at a stride of one cell with L2-Hys
normalisation (L2, clip at 0.2, L2 again): 15 x 7 x 2 x 2 x 9 = 3780 numbers, laid out as
skimage.feature.hog lays them out. Like skimage, it leaves out the paper's Gaussian block window
and spatial (trilinear) vote interpolation.

Two departures from the original, both to match Dalal-Triggs and skimage: theta is measured from
the column axis towards the row axis (the original swapped the two kernels' names, so its
angles are pi/2 - theta), and the gradient at the outermost rows and columns is zero (the
original's zero "SAME" padding drew a strong false edge along every window border).

Steps 1-4 are `cell_histograms` (part (v)), step 5 `normalize_blocks`; `hog` joins them and
`hog_descriptor` runs them over many windows in batches.
"""

from __future__ import annotations

import math

import numpy as np
import torch

PIXELS_IN_CELL = 8
N_ANGLE_BINS = 9
VARIANTS = {"original": dict(cells_in_block=1, method="L2"),
            "dalal-triggs": dict(cells_in_block=2, method="L2-Hys")}
EPS = 1e-5  # as skimage: v / sqrt(|v|^2 + eps^2)


def as_batch(images) -> torch.Tensor:
    """(N, H, W, 3) or one (H, W, 3) window, numpy or torch, as a uint8/float torch batch."""
    x = images if isinstance(images, torch.Tensor) else torch.from_numpy(np.asarray(images))
    if x.ndim == 3:
        x = x.unsqueeze(0)
    if x.ndim != 4 or x.shape[-1] != 3:
        raise ValueError(f"HOG expects windows of shape (N, H, W, 3) or (H, W, 3), got {tuple(x.shape)}")
    return x


def check_cells(x: torch.Tensor, pixels_in_cell: int) -> None:
    """ValueError unless the windows' height and width are whole numbers of cells."""
    H, W = x.shape[1:3]
    if H % pixels_in_cell or W % pixels_in_cell:
        raise ValueError(f"HOG: window {H}x{W} is not a whole number of {pixels_in_cell}x{pixels_in_cell}-pixel cells")


def cell_histograms(images, pixels_in_cell: int = PIXELS_IN_CELL, n_angle_bins: int = N_ANGLE_BINS,
                    interpolate: bool = True) -> torch.Tensor:
    """Unnormalised HOG cell histograms (steps 1-4 above) of a batch of windows.

    images: (N, H, W, 3) uint8 (or float) RGB, H and W multiples of ``pixels_in_cell``.
    Returns a float32 tensor (N, H / pixels_in_cell, W / pixels_in_cell, n_angle_bins): the sum
    over each cell of |g| split between the two bins nearest to theta (or, with
    ``interpolate=False``, all of |g| in bin floor(theta n_angle_bins / pi), as skimage votes).
    """
    x = as_batch(images)
    check_cells(x, pixels_in_cell)
    n, H, W, _ = x.shape
    p, B = pixels_in_cell, n_angle_bins
    ### BEGIN SOLUTION [P3 (v) hog] gradients with [-1,0,1], strongest channel, 9 unsigned bins interpolated, 8x8 cells
    I = x.to(torch.float32)  # (N, H, W, 3)
    # 1. g_row = I(r+1, c) - I(r-1, c), g_col = I(r, c+1) - I(r, c-1), per channel; zero on the window border
    g_row, g_col = torch.zeros_like(I), torch.zeros_like(I)
    g_row[:, 1:-1] = I[:, 2:] - I[:, :-2]
    g_col[:, :, 1:-1] = I[:, :, 2:] - I[:, :, :-2]
    # 2. per pixel, the channel with the largest |g| (the first of equals)
    magnitude = torch.sqrt(g_row**2 + g_col**2)  # (N, H, W, 3)
    channel = magnitude.argmax(dim=-1, keepdim=True)
    g_row, g_col = g_row.gather(-1, channel)[..., 0], g_col.gather(-1, channel)[..., 0]
    magnitude = magnitude.gather(-1, channel)[..., 0]  # (N, H, W)
    # 3. theta = atan2(g_row, g_col) mod pi; theta B / pi = k + f: bin k gets |g| (1 - f), bin k + 1 gets |g| f
    theta = torch.remainder(torch.atan2(g_row, g_col), math.pi)
    position = theta * B / math.pi
    k = torch.floor(position)
    f = position - k if interpolate else torch.zeros_like(position)
    k = k.long() % B
    votes = torch.zeros(n, H, W, B)
    votes.scatter_add_(-1, k[..., None], (magnitude * (1 - f))[..., None])
    votes.scatter_add_(-1, ((k + 1) % B)[..., None], (magnitude * f)[..., None])
    # 4. each cell's histogram: the sum of the votes of its p x p pixels
    return votes.reshape(n, H // p, p, W // p, p, B).sum(dim=(2, 4))
    ### END SOLUTION


def normalize_blocks(cell_hogs: torch.Tensor, cells_in_block: int = 1, method: str = "L2") -> torch.Tensor:
    """Blocks of b x b cells at a stride of one cell, each normalised (step 5).

    cell_hogs: (N, Hc, Wc, B). Returns (N, Hc - b + 1, Wc - b + 1, b, b, B).
    "L2": v / sqrt(|v|^2 + eps^2); "L2-Hys": the same, clipped at 0.2 and normalised again
    (Dalal & Triggs 2005, Sec. 6.4).
    """
    b = cells_in_block
    n, hc, wc, nb = cell_hogs.shape
    if b > min(hc, wc):
        raise ValueError(f"HOG: {b}x{b}-cell blocks do not fit in {hc}x{wc} cells")
    blocks = cell_hogs.unfold(1, b, 1).unfold(2, b, 1)  # (N, hb, wb, B, b, b)
    blocks = blocks.permute(0, 1, 2, 4, 5, 3).reshape(n, hc - b + 1, wc - b + 1, b * b * nb)

    def l2(v):
        return v * torch.linalg.vecdot(v, v).add_(EPS**2).rsqrt_().unsqueeze(-1)

    if method == "L2":
        out = l2(blocks)
    elif method == "L2-Hys":
        out = l2(l2(blocks).clamp_(max=0.2))
    else:
        raise ValueError(f"HOG: unknown block normalisation {method!r} (L2 or L2-Hys)")
    return out.reshape(n, hc - b + 1, wc - b + 1, b, b, nb)


def hog(images, pixels_in_cell: int = PIXELS_IN_CELL, cells_in_block: int = 1, n_angle_bins: int = N_ANGLE_BINS,
        method: str = "L2", interpolate: bool = True, histograms=None) -> tuple[torch.Tensor, torch.Tensor]:
    """The original's ``tf_histogram_of_oriented_gradients``: (cell_hogs, hog_descriptor).

    cell_hogs (N, H/p, W/p, B) are the unnormalised cell histograms; the descriptor (N, d) is the
    flattened normalised blocks (d = 1152 for 128 x 64 windows with the defaults). histograms: the
    function that computes the cell histograms, with `cell_histograms`' arguments (default: it).
    """
    cells = (histograms or cell_histograms)(images, pixels_in_cell, n_angle_bins, interpolate)
    blocks = normalize_blocks(cells, cells_in_block, method)
    return cells, blocks.reshape(blocks.shape[0], -1)


def hog_descriptor(images, variant: str = "original", batch_size: int | None = None,
                   progress: bool = False, histograms=None) -> np.ndarray:
    """HOG descriptors of many windows, ``variant`` "original" (1152-d) or "dalal-triggs" (3780-d).

    Works through the windows ``batch_size`` at a time and returns a float32 numpy array (N, d).
    The default (:func:`default_batch_size`) is 16 windows on one torch thread and 128 on more.
    histograms: the cell histograms' function (default `cell_histograms`), as in `hog`.
    """
    if variant not in VARIANTS:
        raise ValueError(f"HOG: unknown variant {variant!r} (one of {', '.join(VARIANTS)})")
    batch_size = batch_size or default_batch_size()
    x = as_batch(images)
    starts = range(0, len(x), batch_size)
    if progress:
        from tqdm.auto import tqdm

        starts = tqdm(starts, desc=f"HOG ({variant})", unit="batch", leave=False)
    parts = [hog(x[s:s + batch_size], histograms=histograms, **VARIANTS[variant])[1] for s in starts]
    if not parts:
        return np.zeros((0, descriptor_size(tuple(x.shape[1:3]), variant)), np.float32)
    return torch.cat(parts).numpy()


def default_batch_size() -> int:
    """Windows per batch: 16 on one torch thread (temporaries of a few MB, reused by the allocator;
    fewer pay more per-operation overhead, more spill out of the cache) and 128 on more (enough work
    per operation to share out). benchmarks/bench_hog.py measures the choice."""
    return 16 if torch.get_num_threads() == 1 else 128


def descriptor_size(window=(128, 64), variant: str = "original") -> int:
    """Length of the descriptor of a window (rows, cols): 1152 / 3780 for 128 x 64."""
    b = VARIANTS[variant]["cells_in_block"]
    hc, wc = window[0] // PIXELS_IN_CELL, window[1] // PIXELS_IN_CELL
    return (hc - b + 1) * (wc - b + 1) * b * b * N_ANGLE_BINS
