"""Figures of Problem 4: retraining curves, confusion matrix, misclassified images, heatmaps, saliency."""

import matplotlib.pyplot as plt
import numpy as np


def curves_figure(curves: dict, title: str = "retraining"):
    """Training accuracy, validation accuracy and cross-entropy against the step (TensorBoard's scalars)."""
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.4))
    a.plot(curves["step"], curves["train_accuracy"], label="train (batch)")
    a.plot(curves["step"], curves["validation_accuracy"], label="validation")
    a.set_xlabel("step")
    a.set_ylabel("accuracy")
    a.set_ylim(0, 1.02)
    a.legend()
    b.plot(curves["step"], curves["cross_entropy"], color="tab:red")
    b.set_xlabel("step")
    b.set_ylabel("cross-entropy (train batch)")
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def confusion_figure(confusion, labels, title: str = "test confusion"):
    confusion = np.asarray(confusion)
    fig, ax = plt.subplots(figsize=(4.2, 3.8))
    ax.imshow(confusion, cmap="Blues")
    for (i, j), v in np.ndenumerate(confusion):
        ax.text(j, i, str(v), ha="center", va="center", color="white" if v > confusion.max() / 2 else "black")
    ax.set_xticks(range(len(labels)), labels, rotation=30)
    ax.set_yticks(range(len(labels)), labels)
    ax.set_xlabel("predicted")
    ax.set_ylabel("true")
    ax.set_title(title)
    fig.tight_layout()
    return fig


def images_figure(images, titles, columns: int = 6, size: float = 2.0):
    """A grid of images with titles (e.g. the misclassified test images, "true -> predicted"): at most
    `columns` per row, and no more columns than images, so no panel is left empty on a single row."""
    n = max(len(images), 1)
    columns = min(columns, n)
    rows = int(np.ceil(n / columns))
    fig, axes = plt.subplots(rows, columns, figsize=(columns * size, rows * size * 1.1), squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for ax, image, title in zip(axes.ravel(), images, titles, strict=False):
        ax.imshow(image)
        ax.set_title(title, fontsize=8)
    fig.tight_layout()
    return fig


def heatmaps_figure(image, probs, labels, title: str = "", boxes: dict | None = None):
    """One panel per class: the image with that class's (nH, nW) probability grid overlaid (alpha 0.5)."""
    H, W = image.shape[:2]
    fig, axes = plt.subplots(1, len(labels), figsize=(3.4 * len(labels), 3.6), squeeze=False)
    for k, (ax, label) in enumerate(zip(axes[0], labels, strict=True)):
        ax.imshow(image)
        shown = ax.imshow(probs[..., k], extent=(-0.5, W - 0.5, H - 0.5, -0.5), cmap="jet", alpha=0.45, vmin=0,
                          vmax=1, interpolation="nearest")
        i, j = np.unravel_index(np.argmax(probs[..., k]), probs.shape[:2])
        ch, cw = H / probs.shape[0], W / probs.shape[1]
        ax.add_patch(plt.Rectangle((j * cw - 0.5, i * ch - 0.5), cw, ch, fill=False, ec="white", lw=2))
        if boxes and label in boxes:
            x0, y0, x1, y1 = boxes[label]
            ax.add_patch(plt.Rectangle((x0 - 0.5, y0 - 0.5), x1 - x0, y1 - y0, fill=False, ec="lime", lw=1.5, ls="--"))
        ax.set_title(f"{label} (max {probs[i, j, k]:.2f})", fontsize=9)
        ax.axis("off")
    fig.colorbar(shown, ax=axes[0].tolist(), fraction=0.02, pad=0.01)
    if title:
        fig.suptitle(title)
    return fig


def saliency_figure(image, saliency, label: str, title: str = ""):
    """The image and its saliency map M (Simonyan et al. 2013, Sec. 3.1) side by side."""
    import cv2

    fig, (a, b) = plt.subplots(1, 2, figsize=(7, 3.5))
    a.imshow(image)
    a.set_title(title or f"top class: {label}", fontsize=9)
    b.imshow(cv2.resize(saliency, (image.shape[1], image.shape[0])), cmap="hot")
    b.set_title("saliency max_c |dS/dI|", fontsize=9)
    for ax in (a, b):
        ax.axis("off")
    fig.tight_layout()
    return fig


def smoothgrad_figure(image, raw, smooth, box=None, title: str = "", ratios=None):
    """One row: the image (with the object's box), the raw saliency, its SmoothGrad, and SmoothGrad over the image.

    Each map is resized to the image and scaled to its own 99th percentile (a few large gradients would
    otherwise leave the rest black); `ratios` (raw, smooth) in-box ratios go into the panel titles."""
    import cv2

    H, W = image.shape[:2]

    def scaled(saliency):
        resized = cv2.resize(np.asarray(saliency, np.float32), (W, H), interpolation=cv2.INTER_LINEAR)
        return np.clip(resized / max(float(np.percentile(resized, 99)), 1e-12), 0, 1)

    raw_title, smooth_title = "raw gradient max_c |dS/dI|", "SmoothGrad"
    if ratios is not None:
        raw_title += f"\nin box / box share = {ratios[0]:.1f}"
        smooth_title += f"\nin box / box share = {ratios[1]:.1f}"
    fig, axes = plt.subplots(1, 4, figsize=(12, 3.4))
    axes[0].imshow(image)
    axes[0].set_title(title, fontsize=9)
    axes[1].imshow(scaled(raw), cmap="inferno", vmin=0, vmax=1)
    axes[1].set_title(raw_title, fontsize=9)
    axes[2].imshow(scaled(smooth), cmap="inferno", vmin=0, vmax=1)
    axes[2].set_title(smooth_title, fontsize=9)
    axes[3].imshow((0.35 * image).astype(np.uint8))
    axes[3].imshow(scaled(smooth), cmap="inferno", alpha=0.65, vmin=0, vmax=1)
    axes[3].set_title("SmoothGrad over the image", fontsize=9)
    for ax in axes:
        if box is not None:
            x0, y0, x1, y1 = box
            ax.add_patch(plt.Rectangle((x0 - 0.5, y0 - 0.5), x1 - x0, y1 - y0, fill=False, ec="lime", lw=1.2, ls="--"))
        ax.axis("off")
    fig.tight_layout()
    return fig


def strata_figure(rows: list[dict], title: str = "test accuracy by what the image shows"):
    """Horizontal bars of `evaluate.accuracy_by_stratum` rows, one colour per class; beside each bar the count
    right and what the wrong ones were called."""
    fig, ax = plt.subplots(figsize=(9, 0.3 * len(rows) + 1.2))
    colours = {"neg": "tab:grey", "pedestrian": "tab:blue", "stop_sign": "tab:red"}
    y = np.arange(len(rows))[::-1]
    ax.barh(y, [r["accuracy"] for r in rows], color=[colours.get(r["label"], "tab:green") for r in rows])
    for yi, r in zip(y, rows, strict=True):
        called = ", ".join(f"{n} -> {label}" for label, n in sorted(r["called"].items()))
        ax.text(1.015, yi, f"{r['correct']}/{r['n']}" + (f"  ({called})" if called else ""), va="center", fontsize=8)
    ax.set_yticks(y, [f"{r['label']}: {r['stratum']}" for r in rows], fontsize=8)
    ax.set_xlim(0, 1.45)
    ax.set_xticks(np.linspace(0, 1, 6))
    ax.axvline(0.95, color="k", lw=0.8, ls="--")
    ax.set_xlabel("accuracy (dashed: 0.95)")
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    return fig
