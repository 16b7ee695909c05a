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

How it is computed, batched, with no loop over pixels or cells: the gradients of all the channels
as differences of shifted slices, the strongest channel picked arithmetically, and, for uint8
windows, a table lookup in place of the per-pixel square root, arctangent and split. A uint8
window's gradient is one of 511^2 integer pairs, so the vote of every possible gradient is computed
once (``VOTE_TABLES``), each pixel's gradient is named by a code into that table, and one
``embedding_bag`` sums the looked-up votes of each cell's 64 pixels. Float windows go through the
same vote arithmetic pixel by pixel. With the lookup this batched torch HOG computes more windows
per second than OpenCV's C++ HOGDescriptor (benchmarks/bench_hog.py).
"""

from __future__ import annotations

import math

import numpy as np
import torch
import torch.nn.functional as F

PIXELS_IN_CELL = 8
N_ANGLE_BINS = 9
VARIANTS = {"original": dict(cells_in_block=1, method="L2"),
            "dalal-triggs": dict(cells_in_block=2, method="L2-Hys")}
EPS = 1e-5  # as skimage: v / sqrt(|v|^2 + eps^2)
VOTE_TABLES: dict = {}  # (n_angle_bins, interpolate) -> the votes of every uint8 gradient (cell_histograms)


def as_batch(images) -> torch.Tensor:
    """(N, H, W, 3) or one (H, W, 3) window, numpy or torch, as a uint8/float torch batch."""
    x = images if isinstance(images, torch.Tensor) else torch.from_numpy(np.asarray(images))
    if x.ndim == 3:
        x = x.unsqueeze(0)
    if x.ndim != 4 or x.shape[-1] != 3:
        raise ValueError(f"HOG expects windows of shape (N, H, W, 3) or (H, W, 3), got {tuple(x.shape)}")
    return x


def cell_histograms(images, pixels_in_cell: int = PIXELS_IN_CELL, n_angle_bins: int = N_ANGLE_BINS,
                    interpolate: bool = True) -> torch.Tensor:
    """Unnormalised HOG cell histograms (steps 1-4 above) of a batch of windows.

    images: (N, H, W, 3) uint8 (or float) RGB, H and W multiples of ``pixels_in_cell``.
    Returns a float32 tensor (N, H / pixels_in_cell, W / pixels_in_cell, n_angle_bins): the sum
    over each cell of |g| split between the two bins nearest to theta (or, with
    ``interpolate=False``, all of |g| in bin floor(theta n_angle_bins / pi), as skimage votes).
    """
    x = as_batch(images)
    n, H, W, _ = x.shape
    p = pixels_in_cell
    if H % p or W % p:
        raise ValueError(f"HOG: window {H}x{W} is not a whole number of {p}x{p}-pixel cells")
    ### BEGIN SOLUTION [P3 (v) hog] gradients with [-1,0,1], strongest channel, 9 unsigned bins interpolated, 8x8 cells
    def votes(g_row, g_col):  # 3. (..., B): |g| (1 - f) in bin k, |g| f in bin k + 1 mod B, theta B / pi = k + f
        magnitude = torch.hypot(g_row, g_col)
        # atan(g_row / g_col) in [-pi/2, pi/2] is theta mod pi up to a shift of pi: in bin units it is
        # position - B, position in [B/2, 3B/2]. 0 / 0 (no gradient, no vote) gives NaN: any bin will do.
        position = torch.atan(g_row / g_col).nan_to_num_(0.0).mul_(n_angle_bins / math.pi).add_(n_angle_bins)
        lo, hi_weight = position.long(), position.frac_().mul_(magnitude) if interpolate else magnitude * 0
        out = torch.zeros(*magnitude.shape, n_angle_bins)
        out.scatter_add_(-1, lo.remainder(n_angle_bins)[..., None], (magnitude - hi_weight)[..., None])
        return out.scatter_add_(-1, lo.add_(1).remainder_(n_angle_bins)[..., None], hi_weight[..., None])

    def strongest(mag2, *per_channel):  # 2. each (N, 3, H, W) at the channel of largest mag2, the first on ties
        best, picked, take = mag2[:, 0], [v[:, 0] for v in per_channel], torch.empty_like(mag2[:, 0])
        for ch in (1, 2):  # take = 1.0 where channel ch is stronger, and there lerp(a, b, take) is exactly b
            torch.gt(mag2[:, ch], best, out=take)
            picked = [torch.lerp(a, v[:, ch], take) for a, v in zip(picked, per_channel, strict=True)]
            if ch == 1:  # (not needed after the last channel)
                best = torch.maximum(best, mag2[:, ch])
        return picked

    # 1. per-channel float32 gradients, channels first so that every slice below is contiguous; zero on
    #    the outermost rows (g_row) and columns (g_col). From uint8 (subtracted as int16, half the bytes of
    #    float32 to read) they are integers in [-255, 255].
    lookup = x.dtype == torch.uint8
    x = x.permute(0, 3, 1, 2).contiguous().to(torch.int16 if lookup else torch.float32)  # (N, 3, H, W)
    g_row, g_col = torch.empty(x.shape, dtype=torch.float32), torch.empty(x.shape, dtype=torch.float32)
    torch.sub(x[:, :, 2:], x[:, :, :-2], out=g_row[:, :, 1:-1])  # I(r+1, c) - I(r-1, c)
    torch.sub(x[:, :, :, 2:], x[:, :, :, :-2], out=g_col[:, :, :, 1:-1])  # I(r, c+1) - I(r, c-1)
    g_row[:, :, :: H - 1], g_col[:, :, :, :: W - 1] = 0.0, 0.0  # the first and last rows, columns
    mag2, cells = torch.mul(g_row, g_row).addcmul_(g_col, g_col), (n, H // p, p, W // p, p)
    if not lookup:  # 2.-4. float windows: the strongest gradient's vote, summed over each cell's pixels
        return votes(*strongest(mag2, g_row, g_col)).view(*cells, n_angle_bins).sum((2, 4))
    # 2. a uint8 window's gradient is one of 511^2, named up to its sign (which the unsigned theta ignores)
    #    by the code s = |511 g_row + g_col|: take the strongest channel's code
    code, = strongest(mag2, g_col.add_(g_row, alpha=511))  # (in g_col's memory: no longer needed)
    if (n_angle_bins, interpolate) not in VOTE_TABLES:  # 3. the votes of all codes, once: row s of the table
        s = torch.arange(255 * 511 + 256)  # is the vote of g_row = (s + 255) // 511 >= 0, g_col = s - 511 g_row
        g = torch.div(s + 255, 511, rounding_mode="floor")
        VOTE_TABLES[n_angle_bins, interpolate] = votes(g.float(), (s - 511 * g).float())
    # 4. a cell's histogram is the sum of its p x p pixels' rows of the table: one embedding_bag over the
    #    codes laid out cell by cell (int32 codes and bag offsets alike: mixed types take a slower path)
    code = code.abs_().view(cells).transpose(2, 3).to(torch.int32, memory_format=torch.contiguous_format)
    bags = torch.arange(0, code.numel(), p * p, dtype=torch.int32)
    hist = F.embedding_bag(code.view(-1), VOTE_TABLES[n_angle_bins, interpolate], bags, mode="sum")
    return hist.view(n, H // p, W // p, n_angle_bins)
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
        method: str = "L2", interpolate: bool = True) -> tuple[torch.Tensor, torch.Tensor]:
    """The original's ``tf_histogram_of_oriented_gradients``: (cell_hogs, hog_descriptor).

    cell_hogs (N, H/p, W/p, B) are the unnormalised cell histograms; the descriptor (N, d) is the
    flattened normalised blocks (d = 1152 for 128 x 64 windows with the defaults).
    """
    cells = cell_histograms(images, pixels_in_cell, n_angle_bins, interpolate)
    blocks = normalize_blocks(cells, cells_in_block, method)
    return cells, blocks.reshape(blocks.shape[0], -1)


def hog_descriptor(images, variant: str = "original", batch_size: int | None = None,
                   progress: bool = False) -> np.ndarray:
    """HOG descriptors of many windows, ``variant`` "original" (1152-d) or "dalal-triggs" (3780-d).

    Works through the windows ``batch_size`` at a time and returns a float32 numpy array (N, d).
    The default (:func:`default_batch_size`) is 16 windows on one torch thread and 128 on more.
    """
    if variant not in VARIANTS:
        raise ValueError(f"HOG: unknown variant {variant!r} (one of {', '.join(VARIANTS)})")
    batch_size = batch_size or default_batch_size()
    x = as_batch(images)
    starts = range(0, len(x), batch_size)
    if progress:
        from tqdm.auto import tqdm

        starts = tqdm(starts, desc=f"HOG ({variant})", unit="batch", leave=False)
    parts = [hog(x[s:s + batch_size], **VARIANTS[variant])[1] for s in starts]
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
