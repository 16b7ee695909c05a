"""Problem 2's figures: scans, their segments and the true room. Plotting only: the numbers come
from the rest of hw2lib.lines, which never imports this module."""

import math

import matplotlib.pyplot as plt
import numpy as np

from hw2lib.viz import draw_room


def params_text(params) -> str:
    """The parameters of a panel, on two lines."""
    threshold = f"threshold {params['LINE_POINT_DIST_THRESHOLD']:.3g} m"
    if params.get("NOISE_K") is not None:
        threshold = f"threshold max({params['LINE_POINT_DIST_THRESHOLD']:.3g} m, {params['NOISE_K']:.3g} sigma)"
    text = (f"{threshold}, min points {params['MIN_POINTS_PER_SEGMENT']}, "
            f"min length {params['MIN_SEG_LENGTH']:.3g} m\nmax p2p {params['MAX_P2P_DIST']:.3g} m")
    text += (f", gap test {params['MAX_GAP_BEAMS']:.3g} beams" if params.get("MAX_GAP_BEAMS") is not None
             else ", no gap test")
    if params.get("MAX_GAP_DIST") is not None:
        text += f", gap cut {params['MAX_GAP_DIST']:.3g} m"
    if params.get("ADAPTIVE_LAMBDA") is not None:
        text += f", adaptive lambda {math.degrees(params['ADAPTIVE_LAMBDA']):.0f} deg"
    return text


def draw_scan_lines(ax, lines, params, quality=None, title=None):
    """One scan: the room, the valid returns, the robot and the extracted segments.

    With `quality` (a `hw2lib.lines.quality.LineQuality`), segments off the boundary are drawn red and
    segments that bridge two objects orange.
    """
    draw_room(ax)
    x = lines.x_r + lines.rho * np.cos(lines.theta)
    y = lines.y_r + lines.rho * np.sin(lines.theta)
    ax.plot(x, y, ".", ms=2.5, color="tab:blue", label="returns", zorder=2)
    ax.plot(lines.x_r, lines.y_r, "k^", ms=8, label="robot", zorder=4)
    colors = np.full(lines.n_lines, "tab:green", dtype=object)
    if quality is not None:
        colors[quality.bridging] = "tab:orange"
        colors[quality.max_error > 0.05] = "tab:red"
    for seg, color in zip(lines.segend, colors, strict=True):
        ax.plot(seg[[0, 2]], seg[[1, 3]], "-", color=color, lw=2.2, zorder=3)
    ax.plot([], [], "-", color="tab:green", lw=2.2, label=f"{lines.n_lines} segments")
    if quality is not None and quality.n_bridging:
        ax.plot([], [], "-", color="tab:orange", lw=2.2, label="bridging two objects")
    heading = title or f"{lines.source.split('/')[-1]}"
    if quality is not None:
        heading += (f"\non boundary {quality.on_boundary:.0%}, coverage {quality.coverage:.1%}, "
                    f"bridging {quality.n_bridging}")
    ax.set_title(heading, fontsize=10)
    ax.text(0.5, -0.11, params_text(params), transform=ax.transAxes, ha="center", va="top", fontsize=9)
    ax.legend(loc="upper right", fontsize=7, framealpha=0.9)


def _panel_figure(draw, extracted, params, qualities, out, titles, panel_size):
    """One panel per scan drawn by `draw(ax, lines, params, quality, title)`; `params` one dict or one
    per panel. Saves to `out` (atomically, in the format of its suffix) if given."""
    n = len(extracted)
    fig, axes = plt.subplots(1, n, figsize=(panel_size[0] * n, panel_size[1]), squeeze=False)
    per_panel = params if isinstance(params, (list, tuple)) else [params] * n
    for i, (ax, lines) in enumerate(zip(axes[0], extracted, strict=True)):
        draw(ax, lines, per_panel[i], None if qualities is None else qualities[i],
             None if titles is None else titles[i])
    fig.tight_layout()
    if out is not None:
        from hw2lib.safe_io import save_figure

        save_figure(fig, out, dpi=110, bbox_inches="tight")
        plt.close(fig)
    return fig


def plot_scan_lines(extracted, params, qualities=None, out=None, titles=None):
    """Side-by-side panels, one per scan (the handout's Problem 2 figures); `params` one dict or one
    per panel. Saves to `out` if given."""
    return _panel_figure(draw_scan_lines, extracted, params, qualities, out, titles, (5.4, 6.0))


def draw_real_scan_lines(ax, lines, params, quality=None, title=None):
    """One real scan (no true room): its valid returns, the robot and the segments; with `quality` (a
    `hw2lib.lines.quality.ReturnsQuality`) the segments with a stretch farther than 15 cm from every
    return drawn red, and the two figures in the title."""
    x = lines.x_r + lines.rho * np.cos(lines.theta)
    y = lines.y_r + lines.rho * np.sin(lines.theta)
    ax.plot(x, y, ".", ms=3, color="0.25", label=f"{len(x)} valid returns", zorder=2)
    ax.plot(lines.x_r, lines.y_r, "k^", ms=8, label="robot", zorder=5)
    bad = np.zeros(lines.n_lines, bool) if quality is None else quality.worst_gap > 0.15
    for seg, b in zip(lines.segend, bad, strict=True):
        ax.plot(seg[[0, 2]], seg[[1, 3]], "-", color="tab:red" if b else "tab:green", lw=2.5, alpha=0.85, zorder=3)
    ax.plot([], [], "-", color="tab:green", lw=2.2, label=f"{lines.n_lines - bad.sum()} segments")
    if bad.any():
        ax.plot([], [], "-", color="tab:red", lw=2.2, label=f"{bad.sum()} with a stretch > 15 cm from every return")
    heading = title or lines.source
    if quality is not None:
        heading += (f"\n{quality.returns_on_segments:.0%} of returns within 5 cm of a segment, "
                    f"{quality.n_unsupported} of {quality.n_segments} segments unsupported")
    ax.set_title(heading, fontsize=9)
    ax.set_aspect("equal", adjustable="box")
    if len(x) > 10:  # frame the bulk of the returns (a few far ones, through windows, would shrink the rest)
        lo, hi = np.percentile(np.column_stack([x, y]), [3, 97], axis=0)
        pad = 0.1 * (hi - lo).max() + 0.5
        ax.set_xlim(min(lo[0], lines.x_r) - pad, max(hi[0], lines.x_r) + pad)
        ax.set_ylim(min(lo[1], lines.y_r) - pad, max(hi[1], lines.y_r) + pad)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.annotate(params_text(params), xy=(0.5, 0), xycoords="axes fraction", xytext=(0, -36),  # under the x label
                textcoords="offset points", ha="center", va="top", fontsize=8)
    ax.legend(loc="best", fontsize=7, framealpha=0.9)


def plot_real_scan_lines(extracted, params, qualities=None, out=None, titles=None):
    """Side-by-side panels of real scans (`draw_real_scan_lines`); `params` one dict or one per panel.
    Saves to `out` if given."""
    return _panel_figure(draw_real_scan_lines, extracted, params, qualities, out, titles, (5.6, 5.8))
