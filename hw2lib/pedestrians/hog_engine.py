"""A faster engine for the HOG cell histograms: the same numbers as `hog.cell_histograms`, by table lookup.

`hog.cell_histograms` (the student's part (v)) is the textbook vote, pixel by pixel in tensors. This
module computes the same histograms with the performance work kept out of the student file:

- the gradients of all channels as differences of shifted slices into preallocated buffers, channels
  first so that every slice is contiguous (from uint8 subtracted as int16, half the bytes to read);
- the strongest channel picked arithmetically (`torch.lerp` with a 0/1 weight) instead of a gather;
- for uint8 windows, a table lookup in place of the per-pixel square root, arctangent and split. A
  uint8 window's gradient is one of 511^2 integer pairs, so the vote of every possible gradient is
  computed once (``VOTE_TABLES``), each pixel's gradient is named by a code into that table, and one
  ``embedding_bag`` sums the looked-up votes of each cell's 64 pixels. Float windows go through the
  same vote arithmetic pixel by pixel.

`hw2 svm --hog-engine table` and benchmarks/bench_hog.py use it; tests/pedestrians/test_hog_engine.py
holds it equal to `hog.cell_histograms` on uint8 and float windows.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F

from hw2lib.pedestrians.hog import N_ANGLE_BINS, PIXELS_IN_CELL, as_batch, check_cells

VOTE_TABLES: dict = {}  # (n_angle_bins, interpolate) -> the votes of every uint8 gradient


def _votes(g_row, g_col, n_angle_bins, interpolate):
    """(..., B): |g| (1 - f) in bin k, |g| f in bin k + 1 mod B, theta B / pi = k + f."""
    magnitude = torch.hypot(g_row, g_col)
    # atan(g_row / g_col) in [-pi/2, pi/2] is theta mod pi up to a shift of pi: in bin units it is
    # position - B, position in [B/2, 3B/2]. 0 / 0 (no gradient, no vote) gives NaN: any bin will do.
    position = torch.atan(g_row / g_col).nan_to_num_(0.0).mul_(n_angle_bins / math.pi).add_(n_angle_bins)
    lo, hi_weight = position.long(), position.frac_().mul_(magnitude) if interpolate else magnitude * 0
    out = torch.zeros(*magnitude.shape, n_angle_bins)
    out.scatter_add_(-1, lo.remainder(n_angle_bins)[..., None], (magnitude - hi_weight)[..., None])
    return out.scatter_add_(-1, lo.add_(1).remainder_(n_angle_bins)[..., None], hi_weight[..., None])


def _strongest(mag2, *per_channel):
    """Each (N, 3, H, W) of per_channel at the channel of largest mag2, the first on ties."""
    best, picked, take = mag2[:, 0], [v[:, 0] for v in per_channel], torch.empty_like(mag2[:, 0])
    for ch in (1, 2):  # take = 1.0 where channel ch is stronger, and there lerp(a, b, take) is exactly b
        torch.gt(mag2[:, ch], best, out=take)
        picked = [torch.lerp(a, v[:, ch], take) for a, v in zip(picked, per_channel, strict=True)]
        if ch == 1:  # (not needed after the last channel)
            best = torch.maximum(best, mag2[:, ch])
    return picked


def _gradients(x):
    """(g_row, g_col, mag2, lookup) of a batch (N, H, W, 3): float32 (N, 3, H, W), zero on the border."""
    n, H, W, _ = x.shape
    lookup = x.dtype == torch.uint8
    x = x.permute(0, 3, 1, 2).contiguous().to(torch.int16 if lookup else torch.float32)  # (N, 3, H, W)
    g_row, g_col = torch.empty(x.shape, dtype=torch.float32), torch.empty(x.shape, dtype=torch.float32)
    torch.sub(x[:, :, 2:], x[:, :, :-2], out=g_row[:, :, 1:-1])  # I(r+1, c) - I(r-1, c)
    torch.sub(x[:, :, :, 2:], x[:, :, :, :-2], out=g_col[:, :, :, 1:-1])  # I(r, c+1) - I(r, c-1)
    g_row[:, :, :: H - 1], g_col[:, :, :, :: W - 1] = 0.0, 0.0  # the first and last rows, columns
    return g_row, g_col, torch.mul(g_row, g_row).addcmul_(g_col, g_col), lookup


def vote_table(n_angle_bins: int, interpolate: bool) -> torch.Tensor:
    """(255 * 511 + 256, B): row s is the vote of g_row = (s + 255) // 511 >= 0, g_col = s - 511 g_row."""
    if (n_angle_bins, interpolate) not in VOTE_TABLES:
        s = torch.arange(255 * 511 + 256)
        g = torch.div(s + 255, 511, rounding_mode="floor")
        VOTE_TABLES[n_angle_bins, interpolate] = _votes(g.float(), (s - 511 * g).float(), n_angle_bins, interpolate)
    return VOTE_TABLES[n_angle_bins, interpolate]


def cell_histograms(images, pixels_in_cell: int = PIXELS_IN_CELL, n_angle_bins: int = N_ANGLE_BINS,
                    interpolate: bool = True) -> torch.Tensor:
    """`hog.cell_histograms` (same arguments, same result to float rounding), by table lookup for uint8."""
    x = as_batch(images)
    check_cells(x, pixels_in_cell)
    n, H, W, _ = x.shape
    p = pixels_in_cell
    g_row, g_col, mag2, lookup = _gradients(x)
    cells = (n, H // p, p, W // p, p)
    if not lookup:  # float windows: the strongest gradient's vote, summed over each cell's pixels
        picked = _strongest(mag2, g_row, g_col)
        return _votes(*picked, n_angle_bins, interpolate).view(*cells, n_angle_bins).sum((2, 4))
    # a uint8 window's gradient is one of 511^2, named up to its sign (which the unsigned theta ignores)
    # by the code s = |511 g_row + g_col|: take the strongest channel's code
    code, = _strongest(mag2, g_col.add_(g_row, alpha=511))  # (in g_col's memory: no longer needed)
    table = vote_table(n_angle_bins, interpolate)
    # a cell's histogram is the sum of its p x p pixels' rows of the table: one embedding_bag over the
    # codes laid out cell by cell (int32 codes and bag offsets alike: mixed types take a slower path)
    code = code.abs_().view(cells).transpose(2, 3).to(torch.int32, memory_format=torch.contiguous_format)
    bags = torch.arange(0, code.numel(), p * p, dtype=torch.int32)
    hist = F.embedding_bag(code.view(-1), table, bags, mode="sum")
    return hist.view(n, H // p, W // p, n_angle_bins)


ENGINES = {"plain": None, "table": cell_histograms}  # name -> the `histograms` argument of hog.hog_descriptor
