"""Figures of Problem 3: toy decision boundaries, HOG glyphs, SVM-weighted HOG, windows, confusions."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from hw2lib.viz import draw_confusion, draw_hog_glyphs

POS_COLOR, NEG_COLOR = "powderblue", "indianred"  # the original's colours


def _save(fig, out):
    if out is not None:
        from hw2lib import safe_io

        safe_io.save_figure(fig, out, dpi=110, bbox_inches="tight")
        plt.close(fig)
    return fig


def plot_toy(data, trained, feature_fn, feature_name="identity", out=None):
    """The original's P1_svm.png: training points by label; test points by prediction with the
    misclassified ones marked (red: predicted +1, blue: predicted -1), and the SVM's boundary."""
    x_tr, y_tr, x_te, y_te = data["x_train"], data["y_train"][:, 0], data["x_test"], data["y_test"][:, 0]
    pred = trained.predict(feature_fn(x_te))
    wrong = pred != y_te
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    axes[0].scatter(x_tr[:, 0], x_tr[:, 1], c=np.where(y_tr > 0, POS_COLOR, NEG_COLOR), s=12, alpha=0.6)
    axes[0].set_title(f"training set ({len(x_tr)} points), labels")
    axes[1].scatter(x_te[:, 0], x_te[:, 1], c=np.where(pred > 0, POS_COLOR, NEG_COLOR), s=12, alpha=0.6)
    for sign, colour in ((1, "red"), (-1, "blue")):
        marked = wrong & (pred == sign)
        axes[1].scatter(x_te[marked, 0], x_te[marked, 1], c=colour, s=18,
                        label=f"misclassified as {sign:+d} ({marked.sum()})")
    axes[1].set_title(f"test set with {feature_name} features: {100 * (1 - wrong.mean()):.2f}% correct")
    lo, hi = np.percentile(np.vstack([x_tr, x_te]), [0.5, 99.5], axis=0)
    g1, g2 = np.meshgrid(np.linspace(lo[0], hi[0], 300), np.linspace(lo[1], hi[1], 300))
    score = trained.scores(feature_fn(np.stack([g1.ravel(), g2.ravel()], 1).astype(np.float32))).reshape(g1.shape)
    for ax in axes:
        ax.contour(g1, g2, score, levels=[-1, 0, 1], colors="k", linestyles=["--", "-", "--"], linewidths=1)
        ax.set_xlabel("$x_1$")
        ax.set_ylabel("$x_2$")
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
    for ax in axes:  # the class colours: labels on the left, predictions on the right
        ax.scatter([], [], c=POS_COLOR, s=12, label="+1 (label)" if ax is axes[0] else "predicted +1")
        ax.scatter([], [], c=NEG_COLOR, s=12, label="-1 (label)" if ax is axes[0] else "predicted -1")
    axes[0].plot([], [], "k-", label="$xW - b = 0$")
    axes[0].legend(loc="lower right", fontsize=8)
    axes[1].plot([], [], "k-", label="$xW - b = 0$")
    axes[1].plot([], [], "k--", label="margin $xW - b = \\pm 1$")
    axes[1].legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    return _save(fig, out)


def plot_hog_window(ax, window, cells, title=None, color="yellow"):
    """A window with its HOG cell histograms drawn over it."""
    ax.imshow(window)
    draw_hog_glyphs(ax, cells, color=color, lw=0.8)
    ax.set_xticks([])
    ax.set_yticks([])
    if title:
        ax.set_title(title, fontsize=8)


def plot_hog_grid(windows, cells, titles=None, out=None, ncols=8):
    """Several windows with their HOG glyphs."""
    n = len(windows)
    nrows = -(-n // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(1.5 * ncols, 3.0 * nrows), squeeze=False)
    for i, ax in enumerate(axes.flat):
        if i < n:
            plot_hog_window(ax, windows[i], cells[i], None if titles is None else titles[i])
        else:
            ax.axis("off")
    fig.tight_layout()
    return _save(fig, out)


def plot_weighted_hog(W, window=None, window_cells=None, shape=(16, 8, 9), out=None):
    """The SVM's weights as HOG glyphs: max(W, 0) (evidence for a person) and max(-W, 0) (against).

    W: the 1152-d original-variant weights, reshaped to the (16, 8, 9) cells of the descriptor. With a
    window and its normalised HOG cells, also that window's HOG weighted by each part (Dalal & Triggs
    2005, Fig. 6).
    """
    w = np.asarray(W, float).reshape(shape)
    panels = [("positive weights", np.maximum(w, 0)), ("negative weights", np.maximum(-w, 0))]
    if window_cells is not None:
        h = np.asarray(window_cells, float).reshape(shape)
        panels += [("window HOG x positive", h * np.maximum(w, 0)), ("window HOG x negative", h * np.maximum(-w, 0))]
    fig, axes = plt.subplots(1, len(panels) + (window is not None), figsize=(2.0 * (len(panels) + 1), 4.0))
    axes = np.atleast_1d(axes)
    if window is not None:
        axes[0].imshow(window)
        axes[0].set_title("window", fontsize=9)
    for ax, (title, cells) in zip(axes[int(window is not None):], panels, strict=True):
        ax.imshow(np.zeros((shape[0] * 8, shape[1] * 8)), cmap="gray", vmin=0, vmax=1)
        draw_hog_glyphs(ax, cells, color="white" if "positive" in title else "orange", lw=1.2)
        ax.set_title(title, fontsize=9)
    for ax in axes:
        ax.set_xticks([])
        ax.set_yticks([])
    fig.tight_layout()
    return _save(fig, out)


def plot_windows(windows, titles=None, out=None, ncols=10, suptitle=None):
    """A grid of windows (e.g. the misclassified test windows): at most `ncols` per row, and no more
    columns than windows, so no panel is left empty on a single row."""
    n = max(len(windows), 1)
    ncols = min(ncols, n)
    nrows = -(-n // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(1.2 * ncols, 2.5 * nrows), squeeze=False)
    for i, ax in enumerate(axes.flat):
        if i < len(windows):
            ax.imshow(windows[i])
            if titles is not None:
                ax.set_title(titles[i], fontsize=7)
        ax.axis("off")
    if suptitle:
        fig.suptitle(suptitle, fontsize=10)
    fig.tight_layout()
    return _save(fig, out)


def confusion(y_true, y_pred) -> np.ndarray:
    """2 x 2 counts, rows true (person, background), columns predicted."""
    y_true, y_pred = np.asarray(y_true).reshape(-1), np.asarray(y_pred).reshape(-1)
    return np.array([[np.sum((y_true == t) & (y_pred == p)) for p in (1, -1)] for t in (1, -1)])


def plot_confusions(results, out=None):
    """Confusion matrices side by side: results is a list of (title, y_true, y_pred)."""
    fig, axes = plt.subplots(1, len(results), figsize=(3.6 * len(results), 3.4), squeeze=False)
    for ax, (title, y_true, y_pred) in zip(axes[0], results, strict=True):
        draw_confusion(ax, confusion(y_true, y_pred), title=title)
    fig.tight_layout()
    return _save(fig, out)
